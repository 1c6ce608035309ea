"""tablis_controller node: joint states in, limited torques + haptic/master state out, bad input."""

import math

import numpy as np
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from tablis_interfaces.msg import DelayProbe, HapticState, LimbWrenches, MasterState, TeleopMode

from sim.tablis.model import load_tablis
from tablis_teleop.conversions import from_msg, header, ns_from_time, to_msg
from tablis_teleop.core.types import LimbWrench
from tablis_teleop.core.types import LimbWrenches as LimbWrenchesData
from tablis_teleop.nodes.base import STREAM_QOS
from tablis_teleop.nodes.probe_reflector import PROBE_QOS, probe_topics
from tablis_teleop.nodes.tablis_controller import (
    COMMAND_TOPIC,
    HAPTIC_TOPIC,
    JOINT_STATE_TOPIC,
    STATE_TOPIC,
    WRENCHES_TOPIC,
    TablisControllerNode,
)
from tablis_teleop.nodes.teleop_mode import MODE_QOS, MODE_TOPIC

TABLIS = load_tablis()
NAMES = list(TABLIS.joint_names)


@pytest.fixture
def controller(ros):
    node = ros.add(TablisControllerNode, parameter_overrides=[
        Parameter("haptic_every", value=1), Parameter("state_every", value=1),
        Parameter("controller.slave.timeout_s", value=0.05),
    ])  # fmt: skip
    pubs = {
        "state": ros.publisher(JointState, JOINT_STATE_TOPIC, STREAM_QOS),
        "wrench": ros.publisher(LimbWrenches, WRENCHES_TOPIC, STREAM_QOS),
    }
    out = {
        "cmd": ros.collect(JointState, COMMAND_TOPIC, STREAM_QOS),
        "haptic": ros.collect(HapticState, HAPTIC_TOPIC, STREAM_QOS),
        "master": ros.collect(MasterState, STATE_TOPIC, STREAM_QOS),
    }
    ros.spin_for(0.3)
    return node, pubs, out


def _joint_state(stamp_ns, q=None, names=NAMES):
    q = TABLIS.master.q_home_rad if q is None else q
    msg = JointState(header=header(stamp_ns), name=list(names))
    msg.position = [float(x) for x in q]
    msg.velocity = [0.0] * len(q)
    return msg


def _send(ros, pubs, out, msg):
    before = len(out["cmd"])
    pubs["state"].publish(msg)
    assert ros.spin_until(lambda: len(out["cmd"]) > before, timeout_s=5.0)
    return out["cmd"][-1]


def test_joint_state_in_torque_command_out_with_its_stamp(ros, controller):
    _node, pubs, out = controller
    cmd = None
    q = TABLIS.master.q_home_rad.copy()
    for side in ("left", "right"):  # feet resting 1-2 mm into the virtual floor
        q[NAMES.index(f"{side}_knee_pitch")] -= 0.005
    for k in range(5):
        cmd = _send(ros, pubs, out, _joint_state(10**9 + k * 10**6, q))
    assert ns_from_time(cmd.header.stamp) == 10**9 + 4 * 10**6
    assert list(cmd.name) == NAMES
    tau = np.array(cmd.effort)
    assert np.all(np.abs(tau) <= TABLIS.master.tau_limit_nm)
    hip = NAMES.index("left_hip_pitch")
    assert tau[hip] < -10.0  # holds the leg against gravity
    assert ros.spin_until(lambda: len(out["master"]) >= 4 and len(out["haptic"]) >= 4, 5.0)
    master = from_msg(out["master"][-1])
    assert master.foot_contact == (True, True)
    assert np.allclose(master.poses_master[2].position_m, [0.05, 0.17, 0.0], atol=5e-3)
    assert master.floor_force_n[0] > 1.0
    haptic = from_msg(out["haptic"][-1])
    assert haptic.trace[-1].stage == "tablis_controller"
    assert np.allclose(haptic.tau_total_nm, tau)


def test_a_repeated_stamp_gets_the_same_command_again(ros, controller):
    node, pubs, out = controller
    first = _send(ros, pubs, out, _joint_state(10**9))
    again = _send(ros, pubs, out, _joint_state(10**9))
    assert list(again.effort) == list(first.effort) and node.cycles == 1


def test_bad_joint_states_get_the_gravity_fallback(ros, controller):
    node, pubs, out = controller
    good = _send(ros, pubs, out, _joint_state(10**9))
    q = TABLIS.master.q_home_rad.copy()
    q[5] = math.nan
    bad = _send(ros, pubs, out, _joint_state(10**9 + 10**6, q))
    assert np.all(np.isfinite(bad.effort))
    hip = NAMES.index("left_hip_pitch")
    assert bad.effort[hip] == pytest.approx(node.controller.fallback_torque()[hip])
    missing = _send(ros, pubs, out, _joint_state(10**9 + 2 * 10**6, q[:26], NAMES[:26]))
    assert len(missing.effort) == 27
    assert node.state_rejections.count == 2
    assert abs(good.effort[hip]) > 0.0


def test_nan_wrenches_rejected_and_stale_feedback_fades(ros, controller):
    node, pubs, out = controller
    empty = LimbWrench()
    push = LimbWrench(force_world_n=np.array([0.0, 0.0, 200.0]))
    t0 = 10**9
    nan = LimbWrench(force_world_n=np.array([math.nan, 0.0, 0.0]))
    pubs["wrench"].publish(to_msg(LimbWrenchesData(t0, nan, empty, empty, empty)))
    assert ros.spin_until(lambda: node.feedback_rejections.count == 1, 5.0)
    for k in range(60):  # fresh feedback for 60 ms, then it stops
        stamp = t0 + k * 10**6
        pubs["wrench"].publish(to_msg(LimbWrenchesData(stamp, push, empty, empty, empty)))
        ros.spin_for(0.002)
        _send(ros, pubs, out, _joint_state(stamp))
    assert ros.spin_until(lambda: out["haptic"] and not out["haptic"][-1].feedback_stale, 2.0)
    fresh = np.abs(np.array(out["haptic"][-1].tau_feedback_nm)).max()
    assert fresh > 0.1
    for k in range(60, 400):  # no more feedback: stale after 50 ms, faded after 100 ms more
        _send(ros, pubs, out, _joint_state(t0 + k * 10**6))
    assert ros.spin_until(lambda: len(out["haptic"]) > 300, 5.0)
    last = out["haptic"][-1]
    assert last.feedback_stale and np.abs(np.array(last.tau_feedback_nm)).max() == 0.0


def test_embeds_the_master_probe_reflector(ros, controller):
    out_topic, back_topic = probe_topics("master")
    pub = ros.publisher(DelayProbe, out_topic, PROBE_QOS)
    back = ros.collect(DelayProbe, back_topic, PROBE_QOS)
    ros.spin_for(0.3)
    pub.publish(DelayProbe(seq=7, segment="master", sent_wall_ns=1))
    assert ros.spin_until(lambda: len(back) == 1, 5.0)
    assert back[0].reflected_by.endswith("tablis_controller")


def test_dual_arm_mode_from_teleop_mode_couples_the_grips(ros, controller):
    node, pubs, out = controller
    mode_pub = ros.publisher(TeleopMode, MODE_TOPIC, MODE_QOS)
    t0 = 10**9
    _send(ros, pubs, out, _joint_state(t0))
    mode_pub.publish(TeleopMode(state=1, dual_arm=True))
    assert ros.spin_until(lambda: node.controller._dual_arm_on, 5.0)
    _send(ros, pubs, out, _joint_state(t0 + 10**6))  # the grips' relative pose is frozen here
    q = TABLIS.master.q_home_rad.copy()
    q[NAMES.index("left_elbow_pitch")] += 0.2
    _send(ros, pubs, out, _joint_state(t0 + 2 * 10**6, q))
    assert ros.spin_until(lambda: len(out["haptic"]) >= 3, 5.0)
    limbs = {lh.limb: lh for lh in out["haptic"][-1].limbs}
    f_left = np.array([limbs["left_hand"].f_friction.force.x, limbs["left_hand"].f_friction.force.y,
                       limbs["left_hand"].f_friction.force.z])  # fmt: skip
    f_right = np.array([limbs["right_hand"].f_friction.force.x,
                        limbs["right_hand"].f_friction.force.y,
                        limbs["right_hand"].f_friction.force.z])  # fmt: skip
    assert np.linalg.norm(f_left) > 1.0
    assert np.allclose(f_left, -f_right, atol=1e-6)
