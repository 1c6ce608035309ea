"""slave_stabilizer node: exact lockstep (the command of t), deadlock guard, bad input, hold, floors."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from rclpy.parameter import Parameter
from tablis_interfaces.msg import (
    DelayProbe,
    FloorHeights,
    SlaveSensors,
    StabilizerState,
    TeleopMode,
    WholeBodyCommand,
)

from sim.world import HumanoidWorld, WorldConfig
from tablis_teleop.conversions import header, ns_from_time, to_msg
from tablis_teleop.core.kinematics.robot_model import load_robot
from tablis_teleop.core.lockstep import Waiting
from tablis_teleop.core.stabilizer.types import StabilizerMode
from tablis_teleop.core.types import Pose, StageStamp
from tablis_teleop.core.types import WholeBodyCommand as CommandData
from tablis_teleop.nodes.base import STREAM_QOS
from tablis_teleop.nodes.lockstep import LOCKSTEP_QOS
from tablis_teleop.nodes.probe_reflector import PROBE_QOS
from tablis_teleop.nodes.slave_stabilizer import (
    FLOOR_TOPIC,
    JOINT_COMMAND_TOPIC,
    SENSORS_TOPIC,
    STATE_TOPIC,
    WHOLE_BODY_TOPIC,
    SlaveStabilizerNode,
)
from tablis_teleop.nodes.teleop_mode import MODE_QOS, MODE_TOPIC

MS = 1_000_000
P = 2 * MS
TOPICS = (SENSORS_TOPIC, WHOLE_BODY_TOPIC, JOINT_COMMAND_TOPIC, STATE_TOPIC, FLOOR_TOPIC)


@pytest.fixture(scope="module")
def robot():
    return load_robot("talos")


@pytest.fixture(scope="module")
def samples(robot):
    """Sensor samples of the standing robot, one per control period (stamps set per test)."""
    world = HumanoidWorld(WorldConfig(), robot)
    world.step(300)
    out = []
    for _ in range(10):
        world.step(2)
        out.append(world.sensors())
    world.close()
    return out


def standing_command(robot, stamp_ns: int, arm_offset_rad: float = 0.0) -> WholeBodyCommand:
    """The initial posture (an arm joint offset by ``arm_offset_rad``), traced as the IK's of t."""
    q = np.array(robot.q_initial)
    q[7 + robot.joint_index("arm_left_1_joint")] += arm_offset_rad
    com = np.array(pin.centerOfMass(robot.model, robot.model.createData(), q, False))
    data = CommandData(
        stamp_ns=stamp_ns, seq=1, joint_names=robot.joint_names, positions_rad=q[7:],
        velocities_radps=np.zeros(robot.n_joints), base_pose=Pose.of(q[:3], q[3:7]),
        com_ref_m=com, zmp_ref_m=np.array([com[0], com[1], 0.0]),
        trace=(StageStamp("ik_smoother", 1, 2, stamp_ns),),
    )  # fmt: skip
    return to_msg(data)


def sensors_msg(samples, stamp_ns: int) -> SlaveSensors:
    return to_msg(dataclasses.replace(samples[stamp_ns // P % len(samples)], stamp_ns=stamp_ns))


def floors_msg(stamp_ns: int, left_m: float, right_m: float) -> FloorHeights:
    msg = FloorHeights(left_floor_height_m=left_m, right_floor_height_m=right_m)
    msg.header = header(stamp_ns)
    return msg


def setup(ros, lockstep=True, prefix="", **params):
    """The node (lockstep: ``use_sim_time``) and the probe's ends of its topics.

    ``prefix`` remaps every topic under it (a second node in the same test).
    """
    overrides = [Parameter("use_sim_time", value=lockstep)]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    cli_args = None
    if prefix:
        cli_args = ["--ros-args", "-r", f"__node:=slave_stabilizer_{prefix.strip('/')}"]
        for topic in TOPICS:
            cli_args += ["-r", f"{topic}:={prefix}{topic}"]
    node = ros.add(SlaveStabilizerNode, parameter_overrides=overrides, cli_args=cli_args)
    qos = LOCKSTEP_QOS if lockstep else STREAM_QOS
    io = {
        "sensors": ros.publisher(SlaveSensors, prefix + SENSORS_TOPIC, qos),
        "command": ros.publisher(WholeBodyCommand, prefix + WHOLE_BODY_TOPIC, qos),
        "floors": ros.publisher(FloorHeights, prefix + FLOOR_TOPIC, qos),
        "joint": ros.collect(WholeBodyCommand, prefix + JOINT_COMMAND_TOPIC, qos),
        "state": ros.collect(StabilizerState, prefix + STATE_TOPIC, qos),
    }
    assert ros.spin_until(lambda: io["sensors"].get_subscription_count() >= 1, 5.0)
    assert ros.spin_until(lambda: io["command"].get_subscription_count() >= 1, 5.0)
    ros.spin_for(0.3)  # discovery of the probe's subscriptions
    return node, io


def stamps(messages) -> list[int]:
    return [ns_from_time(m.header.stamp) for m in messages]


def test_lockstep_answers_each_sample_with_the_command_of_its_time(ros, robot, samples):
    node, io = setup(ros)
    assert node.lockstep
    for k in range(5):
        stamp = k * P
        first, second = ("command", "sensors") if k % 2 else ("sensors", "command")
        msgs = {"command": standing_command(robot, stamp), "sensors": sensors_msg(samples, stamp)}
        io[first].publish(msgs[first])
        io[second].publish(msgs[second])
        assert ros.spin_until(lambda n=k: len(io["joint"]) > n, timeout_s=10.0)
    assert stamps(io["joint"]) == [k * P for k in range(5)]
    assert node.command_misses == 0 and node.cycles == 5
    for k, msg in enumerate(io["joint"]):
        # The IK's command stamped t is the one followed (its trace is carried on).
        assert [(s.stage, ns_from_time(s.sim_stamp)) for s in msg.trace][-2:] == [
            ("ik_smoother", k * P),
            ("slave_stabilizer", k * P),
        ]
    last = io["joint"][-1]
    assert tuple(last.joint_names) == robot.joint_names
    assert np.all(np.isfinite(last.positions_rad))
    assert ros.spin_until(lambda: len(io["state"]) >= 5, timeout_s=5.0)
    assert stamps(io["state"]) == [k * P for k in range(5)]
    assert io["state"][-1].command_misses == 0


def test_lockstep_does_not_run_sensors_of_t_until_the_command_of_t_arrives(ros, robot, samples):
    node, io = setup(ros)
    io["command"].publish(standing_command(robot, 0))
    io["sensors"].publish(sensors_msg(samples, 0))
    assert ros.spin_until(lambda: len(io["joint"]) == 1, timeout_s=10.0)
    io["sensors"].publish(sensors_msg(samples, P))  # no command stamped 2 ms yet
    assert ros.spin_until(lambda: node.inbox.waiting == Waiting("command", P), timeout_s=5.0)
    ros.spin_for(0.5)
    assert len(io["joint"]) == 1  # the command of 0 never stands in for the one of 2 ms
    io["command"].publish(standing_command(robot, P))
    assert ros.spin_until(lambda: len(io["joint"]) == 2, timeout_s=10.0)
    assert ns_from_time(io["joint"][1].header.stamp) == P
    assert ns_from_time(io["joint"][1].trace[-2].sim_stamp) == P  # with the command of 2 ms
    assert node.command_misses == 0


@pytest.mark.timeout(60)
def test_a_command_that_never_comes_stops_the_run_after_the_deadlock_guard(ros, robot, samples):
    node, io = setup(ros, **{"lockstep.deadlock_guard_s": 1.0})
    # Before the first cycle nothing is guarded (start-up belongs to the orchestrator).
    io["sensors"].publish(sensors_msg(samples, 0))
    ros.spin_for(2.0)
    assert not io["joint"] and node.inbox.waiting == Waiting("command", 0)
    io["command"].publish(standing_command(robot, 0))
    assert ros.spin_until(lambda: len(io["joint"]) == 1, timeout_s=10.0)
    io["sensors"].publish(sensors_msg(samples, P))
    stall = ros.spin_until_stall(timeout_s=15.0)
    assert stall.stage == "slave_stabilizer" and stall.topic == WHOLE_BODY_TOPIC
    assert stall.stamp_ns == P and stall.waited_s > 1.0
    assert f"{WHOLE_BODY_TOPIC} stamped 0.002 s" in str(stall)
    assert stamps(io["joint"]) == [0]  # no cycle of 2 ms without its command


def _run_in_order(ros, robot, samples, prefix, order):
    node, io = setup(ros, prefix=prefix)
    commands = [standing_command(robot, k * P, 0.002 * k) for k in range(5)]
    sensors = [sensors_msg(samples, k * P) for k in range(5)]
    if order == "paired":
        for k in range(5):
            io["command"].publish(commands[k])
            io["sensors"].publish(sensors[k])
            assert ros.spin_until(lambda n=k: len(io["joint"]) > n, timeout_s=10.0)
    else:  # every sample first, then the commands newest first
        for msg in sensors:
            io["sensors"].publish(msg)
        for msg in reversed(commands[1:]):
            io["command"].publish(msg)
        assert ros.spin_until(lambda: node.inbox.waiting == Waiting("command", 0), 5.0)
        ros.spin_for(0.3)
        assert not io["joint"]  # nothing runs before the command of the first sample
        io["command"].publish(commands[0])
    assert ros.spin_until(lambda: len(io["joint"]) == 5 and len(io["state"]) == 5, 10.0)
    assert stamps(io["joint"]) == stamps(io["state"]) == [k * P for k in range(5)]
    return io["joint"], io["state"]


def test_arrival_order_of_the_inputs_does_not_change_the_outputs(ros, robot, samples):
    joint_a, state_a = _run_in_order(ros, robot, samples, "/a", "paired")
    joint_b, state_b = _run_in_order(ros, robot, samples, "/b", "late_commands")
    for a, b in zip(joint_a, joint_b, strict=True):
        np.testing.assert_array_equal(a.positions_rad, b.positions_rad)
        np.testing.assert_array_equal(a.velocities_radps, b.velocities_radps)
        assert (a.com_ref, a.zmp_ref, a.base_pose) == (b.com_ref, b.zmp_ref, b.base_pose)
    for a, b in zip(state_a, state_b, strict=True):
        assert (a.zmp_desired, a.com_offset, a.dcm_error) == (
            b.zmp_desired,
            b.com_offset,
            b.dcm_error,
        )
    # The per-stamp commands differ, so a cycle paired with another stamp's would show.
    assert not np.array_equal(joint_a[0].positions_rad, joint_a[4].positions_rad)


def test_bad_commands_are_counted_and_the_output_stays_valid(ros, robot, samples):
    node, io = setup(ros)
    bad = standing_command(robot, P)
    bad.positions_rad[0] = float("nan")
    unknown = standing_command(robot, 2 * P)
    unknown.joint_names[0] = "bogus_joint"
    for k, command in enumerate((standing_command(robot, 0), bad, unknown)):
        io["command"].publish(command)
        io["sensors"].publish(sensors_msg(samples, k * P))
        # A rejected command of t still completes the cycle of t (the last valid one held).
        assert ros.spin_until(lambda n=k: len(io["joint"]) > n and len(io["state"]) > n, 10.0)
    assert stamps(io["joint"]) == stamps(io["state"]) == [0, P, 2 * P]
    assert all(np.all(np.isfinite(m.positions_rad)) for m in io["joint"])
    assert [s.rejected_commands for s in io["state"]] == [0, 1, 2]
    assert node.rejections.by_field == {"positions_rad": 1, "joint_names": 1}
    assert node.command_misses == 0


def test_realtime_runs_each_sample_at_once_with_the_newest_command(ros, robot, samples):
    node, io = setup(ros, lockstep=False)
    assert not node.lockstep
    io["command"].publish(standing_command(robot, 0))
    ros.spin_for(0.1)
    io["sensors"].publish(sensors_msg(samples, 0))
    assert ros.spin_until(lambda: io["joint"], timeout_s=10.0)
    assert node.command_misses == 0
    io["sensors"].publish(sensors_msg(samples, P))  # no command stamped 2 ms: no wait
    assert ros.spin_until(lambda: stamps(io["joint"])[-1] == P, timeout_s=10.0)
    assert node.command_misses == 1
    assert ros.spin_until(lambda: stamps(io["state"])[-1] == P, timeout_s=5.0)
    assert io["state"][-1].command_misses == 1


def test_a_stale_command_makes_the_robot_hold(ros, robot, samples):
    node, io = setup(ros, lockstep=False)
    io["command"].publish(standing_command(robot, 0))
    ros.spin_for(0.1)
    for k in range(80):  # 160 ms of sensor time, no new command
        io["sensors"].publish(sensors_msg(samples, k * P))
        ros.spin_until(lambda n=k: len(io["state"]) > n, timeout_s=2.0)
    modes = [s.mode for s in io["state"]]
    assert modes[-1] == StabilizerMode.HOLDING
    assert StabilizerMode.RESUMING in modes[:40]  # fresh at first (blending in from start-up)
    assert io["state"][-1].stale_holds == 1
    assert node.command_misses >= node.cycles - 1  # only the sample of 0 had its command


def test_estop_holds_from_the_next_cycle_until_released(ros, robot, samples):
    node, io = setup(ros)
    mode = ros.publisher(TeleopMode, MODE_TOPIC, MODE_QOS)
    arm = 7 + robot.joint_index("arm_left_1_joint")

    def cycle(k, arm_offset_rad=0.0):
        io["command"].publish(standing_command(robot, k * P, arm_offset_rad))
        io["sensors"].publish(sensors_msg(samples, k * P))
        assert ros.spin_until(lambda: len(io["state"]) > k, timeout_s=10.0)

    for k in range(5):
        cycle(k)
    assert io["state"][-1].mode != StabilizerMode.HOLDING
    mode.publish(TeleopMode(state=TeleopMode.ESTOP))
    assert ros.spin_until(lambda: node.estop, timeout_s=5.0)
    for k in range(5, 30):  # the operator keeps asking for a raised arm
        cycle(k, arm_offset_rad=0.3)
    held = [s.mode for s in io["state"][5:30]]
    assert held == [StabilizerMode.HOLDING] * 25  # from the first cycle after the request
    arm_rad = [m.positions_rad[arm - 7] for m in io["joint"][5:30]]
    assert max(abs(a - arm_rad[0]) for a in arm_rad) < 0.01  # the command is not followed
    mode.publish(TeleopMode(state=TeleopMode.HOLD))  # leaving ESTOP is an explicit request
    assert ros.spin_until(lambda: not node.estop, timeout_s=5.0)
    for k in range(30, 35):
        cycle(k, arm_offset_rad=0.3)
    assert [s.mode for s in io["state"][30:35]] == [StabilizerMode.RESUMING] * 5
    assert node.stage.guard.estop_holds == 1
    assert io["state"][-1].stale_holds == 0  # an emergency stop is not a stale command


def test_floor_heights_of_t_reach_the_stabilizer_and_bad_ones_are_refused(ros, robot, samples):
    node, io = setup(ros, use_floor_heights=True)
    io["command"].publish(standing_command(robot, 0))
    io["sensors"].publish(sensors_msg(samples, 0))
    # With use_floor_heights the cycle of t also waits for the floor heights of t.
    assert ros.spin_until(lambda: node.inbox.waiting == Waiting("floors", 0), timeout_s=5.0)
    ros.spin_for(0.3)
    assert not io["joint"]
    io["floors"].publish(floors_msg(0, 0.07, 0.0))
    assert ros.spin_until(lambda: len(io["joint"]) == 1, timeout_s=10.0)
    assert node.stage.floors_m == (0.07, 0.0)
    for k, (left, right) in enumerate(((float("nan"), 0.0), (0.0, 5.0)), start=1):
        io["command"].publish(standing_command(robot, k * P))
        io["sensors"].publish(sensors_msg(samples, k * P))
        io["floors"].publish(floors_msg(k * P, left, right))
        assert ros.spin_until(lambda n=k: len(io["joint"]) > n, timeout_s=10.0)
    assert node.floor_rejections.count == 2
    assert node.floor_rejections.by_field == {"left_floor_height_m": 1, "right_floor_height_m": 1}
    assert node.stage.floors_m == (0.07, 0.0)  # the last valid ones are kept
    assert stamps(io["joint"]) == [0, P, 2 * P]


def test_the_embedded_reflector_echoes_slave_probes(ros, robot):
    setup(ros)
    out = ros.publisher(DelayProbe, "/delay/probe/slave/out", PROBE_QOS)
    back = ros.collect(DelayProbe, "/delay/probe/slave/back", PROBE_QOS)
    ros.spin_for(0.3)
    out.publish(DelayProbe(seq=7, segment="slave", sent_wall_ns=1))
    assert ros.spin_until(lambda: back, timeout_s=3.0)
    assert back[0].seq == 7 and back[0].reflected_by == "/slave_stabilizer"
