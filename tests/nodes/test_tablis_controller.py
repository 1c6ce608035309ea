"""tablis_controller node: joint states in, limited torques + haptic/master state out, bad input.

Lockstep: MasterState/HapticState on a stamp grid, the slave's streams over the sim-time link.
"""

import math

import numpy as np
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from tablis_interfaces.msg import (
    DelayProbe,
    FloorHeights,
    HapticState,
    LimbWrenches,
    MasterState,
    TeleopMode,
)

from sim.tablis.model import load_tablis
from tablis_teleop.conversions import from_msg, header, ns_from_time, to_msg
from tablis_teleop.core.lockstep import Waiting
from tablis_teleop.core.types import FloorHeights as FloorHeightsData
from tablis_teleop.core.types import LimbWrench
from tablis_teleop.core.types import LimbWrenches as LimbWrenchesData
from tablis_teleop.nodes.base import STREAM_QOS
from tablis_teleop.nodes.lockstep import LINK_QOS, LOCKSTEP_QOS
from tablis_teleop.nodes.probe_reflector import PROBE_QOS, probe_topics
from tablis_teleop.nodes.tablis_controller import (
    COMMAND_TOPIC,
    FLOOR_TOPIC,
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
    pubs["wrench"].publish(to_msg(LimbWrenchesData(t0 - 10**6, nan, empty, empty, empty)))
    # Received between cycles, the sample is taken (and rejected) by the next cycle.
    assert ros.spin_until(lambda: node.pump.inbox.latest("wrenches") is not None, 5.0)
    assert node.feedback_rejections.count == 0
    _send(ros, pubs, out, _joint_state(t0 - 10**6))
    assert node.feedback_rejections.count == 1
    assert node.feedback_rejections.by_field == {"left_hand.world": 1}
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
    # Stale by arrival: 50 ms (controller.slave.timeout_s) of cycles after the last sample
    # came (best effort: the cycle that took it may be later than its stamp).
    pushed_ns = round(node.controller.feedback._arrival_s * 1e9)
    stale_ns = [ns_from_time(h.header.stamp) for h in out["haptic"]
                if h.feedback_stale and ns_from_time(h.header.stamp) > pushed_ns]  # fmt: skip
    assert stale_ns[0] - pushed_ns in (50 * 10**6, 51 * 10**6)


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
    assert ros.spin_until(lambda: node._dual_arm, 5.0)
    assert not node.controller._dual_arm_on  # taken by the next cycle, not between cycles
    _send(ros, pubs, out, _joint_state(t0 + 10**6))  # the grips' relative pose is frozen here
    assert node.controller._dual_arm_on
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


def test_estop_makes_the_master_limp_but_damped_from_the_next_cycle(ros, controller):
    node, pubs, out = controller
    mode_pub = ros.publisher(TeleopMode, MODE_TOPIC, MODE_QOS)
    q = TABLIS.master.q_home_rad.copy()
    for side in ("left", "right"):  # feet 1-2 mm into the virtual floor: it pushes back
        q[NAMES.index(f"{side}_knee_pitch")] -= 0.005
    v = np.zeros(len(NAMES))
    v[NAMES.index("left_elbow_pitch")] = 0.5  # the operator moves an arm

    def send(k):
        msg = _joint_state(10**9 + k * 10**6, q)
        msg.velocity = [float(x) for x in v]
        _send(ros, pubs, out, msg)
        assert ros.spin_until(lambda: len(out["haptic"]) > k, 5.0)
        return from_msg(out["haptic"][-1])

    before = send(0)
    assert np.abs(before.tau_feedback_nm).max() > 1.0  # the floor pushes the feet
    mode_pub.publish(TeleopMode(state=TeleopMode.ESTOP))
    assert ros.spin_until(lambda: node.estop, 5.0)
    stopped = send(1)
    assert np.abs(stopped.tau_feedback_nm).max() == 0.0  # no force term reaches the operator
    elbow = NAMES.index("left_elbow_pitch")
    assert stopped.tau_refpos_nm[elbow] < 0.0  # damping against the arm's motion
    kd = node.controller.config.estop.damping_ratio_s * TABLIS.master.tau_continuous_nm
    np.testing.assert_allclose(stopped.tau_refpos_nm, -kd * v)
    np.testing.assert_allclose(stopped.tau_gcomp_nm, before.tau_gcomp_nm)  # weight still carried
    expected = np.clip(
        stopped.tau_gcomp_nm + stopped.tau_jlimit_nm + stopped.tau_refpos_nm,
        -TABLIS.master.tau_limit_nm,
        TABLIS.master.tau_limit_nm,
    )
    np.testing.assert_allclose(stopped.tau_total_nm, expected)
    mode_pub.publish(TeleopMode(state=TeleopMode.HOLD))  # released by an explicit request
    assert ros.spin_until(lambda: not node.estop, 5.0)
    released = send(2)
    assert np.abs(released.tau_feedback_nm).max() > 1.0


# --- lockstep (use_sim_time): the stamp grid and the sim-time link ------------------


def _lockstep(ros, **values):
    params = {"use_sim_time": True, **values}
    node = ros.add(TablisControllerNode,
                   parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])  # fmt: skip
    pubs = {
        "state": ros.publisher(JointState, JOINT_STATE_TOPIC, LOCKSTEP_QOS),
        "wrench": ros.publisher(LimbWrenches, WRENCHES_TOPIC, LINK_QOS),
        "floor": ros.publisher(FloorHeights, FLOOR_TOPIC, LINK_QOS),
    }
    out = {
        "cmd": ros.collect(JointState, COMMAND_TOPIC, LOCKSTEP_QOS),
        "haptic": ros.collect(HapticState, HAPTIC_TOPIC, STREAM_QOS),
        "master": ros.collect(MasterState, STATE_TOPIC, LINK_QOS),
    }
    for pub in pubs.values():
        assert ros.spin_until(lambda p=pub: p.get_subscription_count() >= 1, 5.0)
    assert node.lockstep
    return node, pubs, out


def _stamps(messages):
    return [ns_from_time(m.header.stamp) for m in messages]


def test_lockstep_master_and_haptic_state_are_published_on_a_stamp_grid(ros):
    node, pubs, out = _lockstep(ros, state_every=2, haptic_every=5)
    q = TABLIS.master.q_home_rad.copy()
    q[5] = math.nan
    for k in range(1, 22):  # 1 ... 21 ms; the joint state of 12 ms is unusable
        _send(ros, pubs, out, _joint_state(k * 10**6, q if k == 12 else None))
    assert _stamps(out["cmd"]) == [k * 10**6 for k in range(1, 22)]  # one per joint state
    assert node.cycles == 20 and node.state_rejections.count == 1
    # The grid is one of sim time (whole multiples of the periods), not of cycle counts:
    # the consumers (tablis_sim, the tracker) wait for the MasterState of their cycle.
    assert ros.spin_until(lambda: len(out["master"]) == 10 and len(out["haptic"]) == 4, 5.0)
    assert _stamps(out["master"]) == [k * 10**6 for k in range(2, 22, 2)]
    assert _stamps(out["haptic"]) == [k * 10**6 for k in (5, 10, 15, 20)]
    # The fallback cycle of 12 ms still gives the grid its sample: the last one, restamped.
    held, before = out["master"][5], out["master"][4]
    assert ns_from_time(held.header.stamp) == 12 * 10**6
    assert ns_from_time(before.header.stamp) == 10 * 10**6
    before.header.stamp = held.header.stamp
    assert held == before  # poses, odometry, contacts, floors: all of 10 ms


@pytest.mark.timeout(120)
def test_lockstep_sim_link_feels_the_profile_delay_and_waits_for_the_slave(ros, tmp_path):
    """link_mode sim: cycle t uses the newest wrenches the link delivered by t."""
    profile = tmp_path / "fixed_60ms.yaml"
    profile.write_text(
        "name: fixed_60ms\ndelay_ms: {forward: 60.0, reverse: 60.0}\njitter_ms: 0.0\n"
        "distribution: none\nloss_pct: 0.0\nbandwidth_mbit: 0.0\n"
    )
    node, pubs, out = _lockstep(ros, haptic_every=2, **{
        "lockstep.link_mode": "sim", "lockstep.link_profile": str(profile),
        "lockstep.deadlock_guard_s": 1.0, "controller.slave.timeout_s": 0.05,
    })  # fmt: skip
    empty = LimbWrench()
    push = LimbWrench(force_world_n=np.array([0.0, 0.0, 200.0]))
    # The slave (2 ms period) ran ahead: its samples of 0 ... 38 ms are all here at once,
    # the floor heights only up to 18 ms. Arrival time must not matter, only the link's.
    for k in range(20):
        stamp = k * 2 * 10**6
        pubs["wrench"].publish(to_msg(LimbWrenchesData(stamp, push, empty, empty, empty)))
        if k < 10:
            pubs["floor"].publish(to_msg(FloorHeightsData(stamp, 0.0, 0.0, False, False)))
    wrenches, floors = node.pump.inbox.link("wrenches"), node.pump.inbox.link("floors")
    assert ros.spin_until(lambda: wrenches.received == 20 and floors.received == 10, 5.0)
    for k in range(80):  # to 79 ms: the floor heights sent by 18 ms suffice
        _send(ros, pubs, out, _joint_state(k * 10**6))
    # At 80 ms the floor heights of 20 ms (not received) could be due: the cycle waits.
    pubs["state"].publish(_joint_state(80 * 10**6))
    wanted = Waiting("floors", 20 * 10**6)
    assert ros.spin_until(lambda: node.pump.inbox.waiting == wanted, 5.0)
    ros.spin_for(0.3)
    assert len(out["cmd"]) == 80
    for k in range(10, 20):
        stamp = k * 2 * 10**6
        pubs["floor"].publish(to_msg(FloorHeightsData(stamp, 0.0, 0.0, False, False)))
    assert ros.spin_until(lambda: len(out["cmd"]) == 81, 5.0)
    for k in range(81, 100):
        _send(ros, pubs, out, _joint_state(k * 10**6))
    assert _stamps(out["cmd"]) == [k * 10**6 for k in range(100)]
    assert ros.spin_until(lambda: len(out["haptic"]) == 50, 5.0)
    haptic = {ns_from_time(h.header.stamp): h for h in out["haptic"]}
    assert sorted(haptic) == [k * 2 * 10**6 for k in range(50)]
    for stamp, h in haptic.items():
        if stamp < 60 * 10**6:  # nothing delivered yet
            assert h.feedback_age_s == -1.0 and h.feedback_stale, stamp
            assert np.abs(np.array(h.tau_feedback_nm)).max() == 0.0
        else:  # the sample of t - 60 ms, exactly; fresh (they keep arriving) though 60 ms old
            assert h.feedback_age_s == pytest.approx(0.060, abs=1e-9), stamp
            assert not h.feedback_stale, stamp
    assert np.abs(np.array(haptic[98 * 10**6].tau_feedback_nm)).max() > 0.1  # fading in
    # The slave's stream stops for good: the master does not run on without it.
    pubs["state"].publish(_joint_state(100 * 10**6))
    stall = ros.spin_until_stall(timeout_s=20.0)
    assert stall.stage == "tablis_controller" and stall.topic == WRENCHES_TOPIC
    assert stall.stamp_ns == 40 * 10**6 and stall.waited_s > 1.0
    assert len(out["cmd"]) == 100
    assert wrenches.counters()["gaps"] == 0 and wrenches.counters()["dropped"] == 0


def test_the_controller_declares_the_lockstep_group_and_no_reanchoring(ros):
    node = ros.add(TablisControllerNode)
    assert not node.lockstep
    assert node.get_parameter("lockstep.link_mode").value == "none"
    assert node.get_parameter("lockstep.deadlock_guard_s").value == 60.0
    assert not node.has_parameter("controller.slave.reanchor_settle_s")
    assert "no new sample" in node.describe_parameter("controller.slave.timeout_s").description


def test_link_mode_sim_needs_a_profile(ros):
    from tablis_teleop.core.errors import ConfigError

    with pytest.raises(ConfigError) as err:
        ros.add(TablisControllerNode, parameter_overrides=[
            Parameter("use_sim_time", value=True), Parameter("lockstep.link_mode", value="sim"),
        ])  # fmt: skip
    assert err.value.key == "lockstep.link_profile"
    with pytest.raises(ConfigError) as err:
        ros.add(TablisControllerNode, parameter_overrides=[
            Parameter("lockstep.link_mode", value="udp"),
        ])  # fmt: skip
    assert err.value.key == "lockstep.link_mode"
