"""floor_height_detector node: one output per sensor sample, detections, bad input, lockstep."""

from __future__ import annotations

import numpy as np
import pytest
from rclpy.parameter import Parameter
from tablis_interfaces.msg import FloorHeights, SlaveSensors, TeleopMode, WholeBodyCommand

from tablis_teleop.conversions import ns_from_time, to_msg
from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.kinematics.robot_model import load_robot
from tablis_teleop.core.stabilizer.types import ImuSample
from tablis_teleop.core.stabilizer.types import SlaveSensors as SensorsData
from tablis_teleop.core.types import LimbWrench, StageStamp
from tablis_teleop.nodes.base import STREAM_QOS
from tablis_teleop.nodes.floor_height_detector import FloorHeightDetectorNode
from tablis_teleop.nodes.lockstep import LOCKSTEP_QOS
from tablis_teleop.nodes.teleop_mode import MODE_QOS

MS = 1_000_000


@pytest.fixture(scope="module")
def robot():
    return load_robot("talos")


def foot(fz_n: float) -> LimbWrench:
    force = np.array([0.0, 0.0, fz_n])
    return LimbWrench(force, np.zeros(3), force, np.zeros(3), fz_n > 20.0)


def sensors(robot, stamp_ns, fz=(400.0, 400.0), knee_rad=0.0, nan_joint=False) -> SlaveSensors:
    q = np.array(robot.q_initial[7:])
    for name, factor in (("leg_left_3_joint", -1), ("leg_left_4_joint", 2),
                         ("leg_left_5_joint", -1)):  # fmt: skip
        q[robot.joint_index(name)] += factor * knee_rad
    if nan_joint:
        q[0] = np.nan
    n = robot.n_joints
    data = SensorsData(
        stamp_ns=stamp_ns, joint_names=robot.joint_names, positions_rad=q,
        velocities_radps=np.zeros(n), efforts_nm=np.zeros(n), imu=ImuSample(),
        left_hand=foot(0.0), right_hand=foot(0.0), left_foot=foot(fz[0]), right_foot=foot(fz[1]),
        zmp_measured_m=np.zeros(3), zmp_measured_valid=True,
        trace=(StageStamp("humanoid_sim", 1, 2, stamp_ns),),
    )  # fmt: skip
    return to_msg(data)


def setup(ros, **params):
    node = ros.add(
        FloorHeightDetectorNode,
        parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
    )
    pub = ros.publisher(SlaveSensors, "/slave/sensors", STREAM_QOS)
    out = ros.collect(FloorHeights, "/slave/floor_heights", STREAM_QOS)
    ros.spin_for(0.3)  # discovery
    return node, pub, out


def exchange(ros, pub, out, msg) -> FloorHeights:
    """Publish one sample (again, if best effort lost it) and return the answer of its stamp."""
    stamp = ns_from_time(msg.header.stamp)

    def answered():
        return any(ns_from_time(m.header.stamp) == stamp for m in out)

    for _ in range(5):
        pub.publish(msg)
        if ros.spin_until(answered, timeout_s=1.0):
            break
    assert answered()
    return [m for m in out if ns_from_time(m.header.stamp) == stamp][-1]


def test_each_sample_is_answered_with_its_stamp_and_a_latched_step(ros, robot):
    # A 20 ms period lets samples 100 ms apart count fully (dt is clamped to 5 periods).
    node, pub, out = setup(ros, control_period_s=0.02)
    first = exchange(ros, pub, out, sensors(robot, 0))
    assert (first.left_floor_height_m, first.right_floor_height_m) == (0.0, 0.0)
    assert not first.left_detected and not first.right_detected
    assert [s.stage for s in first.trace] == ["humanoid_sim", "floor_height_detector"]
    # Left foot lifted (bent knee, no load), then loaded on something at the lifted height.
    exchange(ros, pub, out, sensors(robot, 2 * MS, fz=(0.0, 800.0), knee_rad=0.3))
    landed = exchange(ros, pub, out, sensors(robot, 4 * MS, fz=(60.0, 740.0), knee_rad=0.3))
    assert landed.left_detected and not landed.right_detected
    expected = node.detector.last.sole_z_m[0]
    assert landed.left_floor_height_m == pytest.approx(expected)
    assert landed.left_floor_height_m > 0.02
    assert landed.right_floor_height_m == 0.0
    # Unloaded: the step height is kept for 2 s of sample time, then the default floor.
    lifted = [
        exchange(ros, pub, out, sensors(robot, 4 * MS + k * 100 * MS, fz=(0.0, 800.0),
                                        knee_rad=0.3))
        for k in range(1, 22)
    ]  # fmt: skip
    assert all(m.left_detected for m in lifted[:19])  # unloaded at 0.1 s, 1.9 s below 30 N
    assert lifted[19].left_floor_height_m == landed.left_floor_height_m
    assert not lifted[20].left_detected and lifted[20].left_floor_height_m == 0.0


def test_bad_samples_are_counted_and_the_last_heights_republished(ros, robot):
    node, pub, out = setup(ros)
    exchange(ros, pub, out, sensors(robot, 0))
    exchange(ros, pub, out, sensors(robot, 2 * MS, fz=(0.0, 800.0), knee_rad=0.3))
    good = exchange(ros, pub, out, sensors(robot, 4 * MS, fz=(60.0, 740.0), knee_rad=0.3))
    bad = exchange(ros, pub, out, sensors(robot, 6 * MS, nan_joint=True))
    assert node.rejections.count == 1 and node.detector.rejected_inputs == 1
    assert bad.left_floor_height_m == good.left_floor_height_m and bad.left_detected
    nan_force = exchange(ros, pub, out, sensors(robot, 8 * MS, fz=(np.nan, 400.0)))
    assert node.rejections.count == 2
    assert np.isfinite(nan_force.left_floor_height_m)
    assert np.isfinite(nan_force.right_floor_height_m)
    # An older stamp is rejected and not answered.
    before = len(out)
    pub.publish(sensors(robot, 2 * MS))
    assert ros.spin_until(lambda: node.rejections.count == 3, timeout_s=2.0)
    ros.spin_for(0.1)
    assert len(out) == before


def test_detections_reported_only_in_unknown_terrain_mode_when_asked(ros, robot):
    node, pub, out = setup(ros, only_in_unknown_terrain=True)
    mode = ros.publisher(TeleopMode, "/teleop/mode", MODE_QOS)
    mode.publish(TeleopMode(state=TeleopMode.SYNC, unknown_terrain=False))
    ros.spin_for(0.2)
    exchange(ros, pub, out, sensors(robot, 0))
    exchange(ros, pub, out, sensors(robot, 2 * MS, fz=(0.0, 800.0), knee_rad=0.3))
    hidden = exchange(ros, pub, out, sensors(robot, 4 * MS, fz=(60.0, 740.0), knee_rad=0.3))
    assert node.detector.last.detected[0]  # latched inside ...
    assert not hidden.left_detected and hidden.left_floor_height_m == 0.0  # ... not reported
    mode.publish(TeleopMode(state=TeleopMode.SYNC, unknown_terrain=True))
    assert ros.spin_until(lambda: node._reporting, timeout_s=3.0)
    shown = exchange(ros, pub, out, sensors(robot, 6 * MS, fz=(400.0, 400.0), knee_rad=0.3))
    assert shown.left_detected
    assert shown.left_floor_height_m == pytest.approx(node.detector.last.floor_height_m[0])
    assert shown.left_floor_height_m > 0.02


def test_a_bad_threshold_pair_fails_at_start(ros):
    with pytest.raises(ConfigError) as info:
        ros.add(FloorHeightDetectorNode, parameter_overrides=[
            Parameter("floor.release_force_n", value=60.0)])  # fmt: skip
    assert "release_force_n" in str(info.value)


def test_lockstep_answers_every_sample_once_in_order_and_a_repeat_alike(ros, robot):
    node = ros.add(
        FloorHeightDetectorNode, parameter_overrides=[Parameter("use_sim_time", value=True)]
    )
    assert node.lockstep
    pub = ros.publisher(SlaveSensors, "/slave/sensors", LOCKSTEP_QOS)
    out = ros.collect(FloorHeights, "/slave/floor_heights", LOCKSTEP_QOS)
    assert ros.spin_until(lambda: pub.get_subscription_count() >= 1, timeout_s=5.0)
    ros.spin_for(0.3)
    steps = [
        ((400.0, 400.0), 0.0),
        ((0.0, 800.0), 0.3),
        ((60.0, 740.0), 0.3),
        ((60.0, 740.0), 0.3),
        ((60.0, 740.0), 0.3),
    ]
    for k, (fz, knee_rad) in enumerate(steps):  # a burst: reliable, nothing is lost
        pub.publish(sensors(robot, k * 2 * MS, fz=fz, knee_rad=knee_rad))
    assert ros.spin_until(lambda: len(out) == 5, timeout_s=10.0)
    assert [ns_from_time(m.header.stamp) for m in out] == [k * 2 * MS for k in range(5)]
    assert [m.left_detected for m in out] == [False, False, True, True, True]
    # The sample of the last stamp again (its producer asks again): the same answer.
    pub.publish(sensors(robot, 4 * 2 * MS, fz=(0.0, 800.0)))
    assert ros.spin_until(lambda: len(out) == 6, timeout_s=10.0)
    assert out[-1] == out[-2]
    assert node.rejections.count == 0


def test_with_the_sim_the_standing_robot_is_on_the_default_floor(ros, robot):
    from test_humanoid_sim import joint_command

    from sim.nodes.humanoid_sim import HumanoidSimNode

    sim = ros.add(HumanoidSimNode)
    command = ros.publisher(WholeBodyCommand, "/slave/joint_command", LOCKSTEP_QOS)
    node = ros.add(
        FloorHeightDetectorNode, parameter_overrides=[Parameter("use_sim_time", value=True)]
    )
    out = ros.collect(FloorHeights, "/slave/floor_heights", LOCKSTEP_QOS)
    # The sim published its t = 0 sample before the detector existed: transient local.
    assert ros.spin_until(lambda: len(out) == 1, timeout_s=15.0)
    for _ in range(10):
        t = sim.world.t_ns
        command.publish(joint_command(robot, t))
        assert ros.spin_until(lambda t=t: sim.world.t_ns > t, timeout_s=10.0)
    assert ros.spin_until(lambda: len(out) == 11, timeout_s=10.0)
    assert [ns_from_time(m.header.stamp) for m in out] == [k * 2 * MS for k in range(11)]
    first = out[0]
    assert (first.left_floor_height_m, first.right_floor_height_m) == (0.0, 0.0)
    # The sim's first samples carry no sole force yet; when the feet load, the latch
    # takes the floor they stand on: the flat floor, within a millimetre.
    for msg in out:
        assert abs(msg.left_floor_height_m) < 1e-3 and abs(msg.right_floor_height_m) < 1e-3
        assert [s.stage for s in msg.trace][-2:] == ["humanoid_sim", "floor_height_detector"]
    assert node.rejections.count == 0
    assert np.all(np.abs(node.detector.last.sole_z_m) < 1e-3)
