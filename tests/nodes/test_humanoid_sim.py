"""humanoid_sim node: the lockstep protocol (/clock, step on the command of t, bounded timeout)."""

from __future__ import annotations

import numpy as np
import pytest
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from tablis_interfaces.msg import LimbWrenches, SlaveGroundTruth, SlaveSensors, WholeBodyCommand

from sim.nodes.humanoid_sim import CLOCK_QOS, HumanoidSimNode
from tablis_teleop.conversions import from_msg, ns_from_time, to_msg
from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.kinematics.robot_model import load_robot
from tablis_teleop.core.types import LIMBS, Pose
from tablis_teleop.core.types import WholeBodyCommand as CommandData
from tablis_teleop.nodes.base import STREAM_QOS

MS = 1_000_000


@pytest.fixture(scope="module")
def robot():
    return load_robot("talos")


def joint_command(robot, stamp_ns: int, names=None, positions=None) -> WholeBodyCommand:
    q = np.array(robot.q_initial)
    data = CommandData(
        stamp_ns=stamp_ns, seq=1, joint_names=tuple(names or robot.joint_names),
        positions_rad=q[7:] if positions is None else np.asarray(positions),
        velocities_radps=np.zeros(0), base_pose=Pose.of(q[:3], q[3:7]), com_ref_m=np.zeros(3),
        zmp_ref_m=np.zeros(3),
    )  # fmt: skip
    return to_msg(data)


def setup(ros, **params):
    node = ros.add(
        HumanoidSimNode, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()]
    )
    io = {
        "sensors": ros.collect(SlaveSensors, "/slave/sensors", STREAM_QOS),
        "truth": ros.collect(SlaveGroundTruth, "/slave/ground_truth", STREAM_QOS),
        "clock": ros.collect(Clock, "/clock", CLOCK_QOS),
        "wrenches": ros.collect(LimbWrenches, "/slave/limb_wrenches", STREAM_QOS),
        "command": ros.publisher(WholeBodyCommand, "/slave/joint_command", STREAM_QOS),
    }
    return node, io


def stamps(messages):
    return [ns_from_time(m.header.stamp) for m in messages]


def test_lockstep_steps_exactly_when_the_command_of_t_arrives(ros, robot):
    node, io = setup(ros, command_timeout_s=5.0)
    assert ros.spin_until(lambda: io["sensors"] and io["clock"], timeout_s=10.0)
    for _ in range(5):
        t = node.world.t_ns
        io["command"].publish(joint_command(robot, t))
        assert ros.spin_until(lambda t=t: node.world.t_ns > t, timeout_s=3.0)
        assert node.world.t_ns == t + 2 * MS  # one control period: 2 physics steps
    assert ros.spin_until(lambda: stamps(io["sensors"])[-1] == node.world.t_ns, timeout_s=2.0)
    assert ros.spin_until(
        lambda: ns_from_time(io["clock"][-1].clock) == node.world.t_ns, timeout_s=2.0
    )
    assert node.timeouts == 0
    last = io["sensors"][-1]
    assert last.left_foot.in_contact and last.right_foot.in_contact
    assert [s.stage for s in last.trace][-1] == "humanoid_sim"
    assert io["truth"] and not io["truth"][-1].fallen


def test_an_old_command_is_applied_but_does_not_step(ros, robot):
    node, io = setup(ros, command_timeout_s=5.0)
    assert ros.spin_until(lambda: io["sensors"], timeout_s=10.0)
    io["command"].publish(joint_command(robot, 0))
    assert ros.spin_until(lambda: node.world.t_ns == 2 * MS, timeout_s=3.0)
    io["command"].publish(joint_command(robot, 0))  # late duplicate for t = 0
    ros.spin_for(0.2)
    assert node.world.t_ns == 2 * MS


def test_without_the_command_the_sim_steps_after_the_timeout_and_counts_it(ros, robot):
    node, io = setup(ros, command_timeout_s=0.05)
    assert ros.spin_until(lambda: io["sensors"], timeout_s=10.0)
    io["command"].publish(joint_command(robot, node.world.t_ns))
    assert ros.spin_until(lambda: node.timeouts >= 2, timeout_s=3.0)
    assert ros.spin_until(lambda: io["sensors"][-1].command_timeouts >= 2, timeout_s=2.0)


def test_bad_joint_commands_are_rejected_and_counted(ros, robot):
    node, io = setup(ros, command_timeout_s=5.0)
    assert ros.spin_until(lambda: io["sensors"], timeout_s=10.0)
    before, t0 = node.world.q_ref.copy(), node.world.t_ns
    io["command"].publish(joint_command(robot, t0, names=("nope",) * robot.n_joints))
    nan = np.full(robot.n_joints, np.nan)
    io["command"].publish(joint_command(robot, t0, positions=nan))
    assert ros.spin_until(lambda: node.rejections.count == 2, timeout_s=3.0)
    np.testing.assert_array_equal(node.world.q_ref, before)
    assert node.world.t_ns == t0  # rejected commands do not step the lockstep


def test_realtime_mode_steps_on_its_own(ros):
    node, io = setup(ros, mode="realtime")
    assert ros.spin_until(lambda: node.world.t_ns >= 100 * MS, timeout_s=10.0)
    assert not io["clock"]  # wall-clock run: no /clock
    stamp = stamps(io["sensors"])
    assert stamp == sorted(stamp)


def test_a_bad_scene_fails_at_start(ros):
    with pytest.raises(ConfigError) as info:
        ros.add(HumanoidSimNode, parameter_overrides=[Parameter("scene", value="nope")])
    assert "no such scene" in str(info.value)


def step_lockstep(ros, node, io, robot, n_steps):
    for _ in range(n_steps):
        t = node.world.t_ns
        io["command"].publish(joint_command(robot, t))
        assert ros.spin_until(lambda t=t: node.world.t_ns > t, timeout_s=3.0)


def test_limb_wrenches_stream_matches_the_sensor_samples(ros, robot):
    node, io = setup(ros, command_timeout_s=5.0)
    assert ros.spin_until(lambda: io["sensors"] and io["wrenches"], timeout_s=10.0)
    step_lockstep(ros, node, io, robot, 20)
    final = node.world.t_ns
    assert ros.spin_until(lambda: stamps(io["wrenches"])[-1] == final, timeout_s=2.0)
    sensors = {ns_from_time(m.header.stamp): from_msg(m) for m in io["sensors"]}
    matched = 0
    for msg in io["wrenches"]:
        data = from_msg(msg)
        sample = sensors.get(data.stamp_ns)
        if sample is None:
            continue  # best effort: this sample's sensors message was not kept
        matched += 1
        for limb in LIMBS:
            ours, theirs = getattr(data, limb), getattr(sample, limb)
            for name in ("force_local_n", "torque_local_nm", "force_world_n", "torque_world_nm"):
                assert np.all(np.isfinite(getattr(ours, name)))
                np.testing.assert_array_equal(getattr(ours, name), getattr(theirs, name))
            assert ours.in_contact == theirs.in_contact
        assert data.trace == sample.trace
        assert data.trace[-1].stage == "humanoid_sim"
    assert matched >= 15
    last = from_msg(io["wrenches"][-1])
    standing = last.left_foot.force_world_n[2] + last.right_foot.force_world_n[2]
    assert standing > 0.5 * robot.mass_kg * 9.81  # the feet carry the robot


def test_limb_wrenches_decimation(ros, robot):
    node, io = setup(ros, command_timeout_s=5.0, limb_wrenches_decimation=5)
    assert ros.spin_until(lambda: io["sensors"], timeout_s=10.0)
    step_lockstep(ros, node, io, robot, 12)
    assert ros.spin_until(lambda: stamps(io["wrenches"])[-1] == 10 * 2 * MS, timeout_s=2.0)
    assert set(stamps(io["wrenches"])) == {0, 5 * 2 * MS, 10 * 2 * MS}
