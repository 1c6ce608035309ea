"""humanoid_sim node: the lockstep protocol (/clock, step only on the command of t, deadlock guard)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from tablis_interfaces.msg import LimbWrenches, SlaveGroundTruth, SlaveSensors, WholeBodyCommand

from sim.nodes import humanoid_sim
from sim.nodes.humanoid_sim import HumanoidSimNode
from tablis_teleop.conversions import from_msg, ns_from_time, to_msg
from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.kinematics.robot_model import load_robot
from tablis_teleop.core.types import LIMBS, Pose
from tablis_teleop.core.types import WholeBodyCommand as CommandData
from tablis_teleop.nodes.base import STREAM_QOS, pace_report
from tablis_teleop.nodes.lockstep import LOCKSTEP_QOS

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
    """The sim and the probe's ends of its topics (the QoS of its mode)."""
    node = ros.add(
        HumanoidSimNode, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()]
    )
    qos = STREAM_QOS if params.get("mode") == "realtime" else LOCKSTEP_QOS
    io = {
        "sensors": ros.collect(SlaveSensors, "/slave/sensors", qos),
        "truth": ros.collect(SlaveGroundTruth, "/slave/ground_truth", STREAM_QOS),
        "clock": ros.collect(Clock, "/clock", qos),
        "wrenches": ros.collect(LimbWrenches, "/slave/limb_wrenches", qos),
        "command": ros.publisher(WholeBodyCommand, "/slave/joint_command", qos),
    }
    return node, io


def stamps(messages):
    return [ns_from_time(m.header.stamp) for m in messages]


def wait_for_start(ros, node, io) -> None:
    """The t = 0 samples are out (transient local: the probe gets them though it joined late).

    Every stream is awaited: a reader matched later than the first steps would
    miss samples beyond its history and its stream could lag the steps.
    """
    assert ros.spin_until(lambda: io["sensors"] and io["clock"] and io["wrenches"], timeout_s=10.0)
    assert io["command"].get_subscription_count() >= 1
    assert node.world.t_ns == 0


def step_lockstep(ros, node, io, robot, n_steps):
    """Answer ``n_steps`` sensor samples with the command of their stamp."""
    for _ in range(n_steps):
        t = node.world.t_ns
        io["command"].publish(joint_command(robot, t))
        assert ros.spin_until(lambda t=t: node.world.t_ns > t, timeout_s=10.0)
        assert node.world.t_ns == t + 2 * MS  # one control period: 2 physics steps


def test_lockstep_steps_exactly_when_the_command_of_t_arrives(ros, robot):
    node, io = setup(ros)
    wait_for_start(ros, node, io)
    step_lockstep(ros, node, io, robot, 5)
    final = node.world.t_ns
    assert ros.spin_until(lambda: stamps(io["sensors"])[-1] == final, timeout_s=5.0)
    assert ros.spin_until(lambda: ns_from_time(io["clock"][-1].clock) == final, timeout_s=5.0)
    # Reliable: every step's sample once, in order, and the clock with it.
    assert stamps(io["sensors"]) == [k * 2 * MS for k in range(6)]
    assert [ns_from_time(c.clock) for c in io["clock"]] == [k * 2 * MS for k in range(6)]
    assert node.steps == 5 and node.stale_commands == 0 and node.rejections.count == 0
    last = io["sensors"][-1]
    assert last.command_timeouts == 0  # realtime overruns only: none in lockstep
    assert last.left_foot.in_contact and last.right_foot.in_contact
    assert [s.stage for s in last.trace][-1] == "humanoid_sim"
    assert io["truth"] and not io["truth"][-1].fallen


def test_ground_truth_starts_after_the_first_step_with_the_feet_measured(ros, robot, monkeypatch):
    """No ground truth for t = 0: it has no contact forces (no physics step yet).

    What the node publishes is read at its publisher: a reader on the best-effort stream may
    or may not have matched before the sample of t = 0 (the race this rule removes).
    """
    sent: list[int] = []
    make_publisher = humanoid_sim.publisher

    def recording(node, msg_type, topic, qos):
        pub = make_publisher(node, msg_type, topic, qos)
        if msg_type is SlaveGroundTruth:
            publish = pub.publish
            pub.publish = lambda msg: (sent.append(ns_from_time(msg.header.stamp)), publish(msg))
        return pub

    monkeypatch.setattr(humanoid_sim, "publisher", recording)
    node, io = setup(ros, ground_truth_period_s=0.004)
    wait_for_start(ros, node, io)
    assert sent == []  # the sensors of t = 0 are out, its ground truth is not
    step_lockstep(ros, node, io, robot, 4)
    assert sent == [4 * MS, 8 * MS]  # then on the period's grid, as before
    assert ros.spin_until(lambda: len(io["truth"]) == 2, timeout_s=5.0)
    for truth in io["truth"]:  # both feet measured: a support polygon, a finite margin
        assert len(truth.support_polygon.points) >= 3 and math.isfinite(truth.zmp_margin_m)


def test_lockstep_waits_for_the_first_command_without_offering_t0_again(ros, robot):
    node, io = setup(ros, **{"lockstep.deadlock_guard_s": 1.0})
    wait_for_start(ros, node, io)
    # Start-up waits are not guarded (the chain may take long to come up) and the
    # t = 0 sample is not re-offered: the reliable stream already delivered it.
    ros.spin_for(2.0)
    assert node.world.t_ns == 0 and node.steps == 0
    assert stamps(io["sensors"]) == [0]
    step_lockstep(ros, node, io, robot, 1)


@pytest.mark.timeout(60)
def test_without_the_command_of_t_the_sim_does_not_step_and_stalls(ros, robot):
    node, io = setup(ros, **{"lockstep.deadlock_guard_s": 1.0})
    wait_for_start(ros, node, io)
    step_lockstep(ros, node, io, robot, 2)
    stall = ros.spin_until_stall(timeout_s=15.0)
    assert stall.stage == "humanoid_sim" and stall.topic == "/slave/joint_command"
    assert stall.stamp_ns == 4 * MS and stall.waited_s > 1.0
    assert "/slave/joint_command stamped 0.004 s" in str(stall)
    assert node.world.t_ns == 4 * MS and node.steps == 2  # never stepped without it
    assert max(stamps(io["sensors"])) == 4 * MS


def test_a_stale_command_is_ignored(ros, robot):
    node, io = setup(ros)
    wait_for_start(ros, node, io)
    step_lockstep(ros, node, io, robot, 1)
    before = node.world.q_ref.copy()
    moved = np.array(robot.q_initial[7:]) + 0.1
    io["command"].publish(joint_command(robot, 0, positions=moved))  # a late copy for t = 0
    assert ros.spin_until(lambda: node.stale_commands == 1, timeout_s=5.0)
    assert node.world.t_ns == 2 * MS and node.steps == 1  # no step ...
    np.testing.assert_array_equal(node.world.q_ref, before)  # ... and not applied
    assert node.rejections.count == 0
    step_lockstep(ros, node, io, robot, 1)  # the command of t still steps


def test_a_command_ahead_of_the_sim_is_rejected_and_does_not_step(ros, robot):
    node, io = setup(ros)
    wait_for_start(ros, node, io)
    before = node.world.q_ref.copy()
    moved = np.array(robot.q_initial[7:]) + 0.1
    io["command"].publish(joint_command(robot, 2 * MS, positions=moved))
    assert ros.spin_until(lambda: node.rejections.count == 1, timeout_s=5.0)
    assert node.rejections.by_field == {"header.stamp": 1}
    assert node.world.t_ns == 0 and node.steps == 0 and node.stale_commands == 0
    np.testing.assert_array_equal(node.world.q_ref, before)
    step_lockstep(ros, node, io, robot, 1)


def test_bad_joint_commands_are_rejected_and_counted(ros, robot):
    node, io = setup(ros)
    wait_for_start(ros, node, io)
    before = node.world.q_ref.copy()
    # The command of t came, if unusable: the servos keep their references and the
    # sim steps (the chain's next cycle is not held up by a bad command).
    io["command"].publish(joint_command(robot, 0, names=("nope",) * robot.n_joints))
    assert ros.spin_until(lambda: node.world.t_ns == 2 * MS, timeout_s=10.0)
    nan = np.full(robot.n_joints, np.nan)
    io["command"].publish(joint_command(robot, 2 * MS, positions=nan))
    assert ros.spin_until(lambda: node.world.t_ns == 4 * MS, timeout_s=10.0)
    assert node.rejections.count == 2
    assert node.rejections.by_field == {"joint_names": 1, "positions_rad": 1}
    np.testing.assert_array_equal(node.world.q_ref, before)
    assert ros.spin_until(lambda: stamps(io["sensors"])[-1] == 4 * MS, timeout_s=5.0)
    assert io["sensors"][-1].rejected_commands == 2
    assert np.all(np.isfinite(io["sensors"][-1].positions_rad))


def test_realtime_mode_steps_on_its_own(ros):
    node, io = setup(ros, mode="realtime")
    assert ros.spin_until(lambda: node.world.t_ns >= 100 * MS, timeout_s=30.0)
    assert not io["clock"]  # wall-clock run: no /clock
    assert ros.spin_until(lambda: len(io["sensors"]) >= 2, timeout_s=10.0)
    stamp = stamps(io["sensors"])
    assert stamp == sorted(stamp)


def test_a_realtime_run_says_at_the_end_whether_it_kept_its_pace(ros, capsys):
    node, _io = setup(ros, mode="realtime")
    assert ros.spin_until(lambda: node.steps >= 20, timeout_s=30.0)
    node.overruns = 0
    ros.executor.remove_node(node)
    ros._nodes.remove(node)
    node.destroy_node()
    assert f"humanoid_sim: kept real time: 0 of {node.steps} steps late" in capsys.readouterr().out
    assert pace_report("tablis_sim", 1000, 123) == (
        "[WARN] tablis_sim: could not keep real time: 12.3 % of steps late (123 of 1000)"
    )
    assert "0 of 0 steps" in pace_report("x", 0, 0)  # no division by zero


def test_a_bad_scene_fails_at_start(ros):
    with pytest.raises(ConfigError) as info:
        ros.add(HumanoidSimNode, parameter_overrides=[Parameter("scene", value="nope")])
    assert "no such scene" in str(info.value)


def test_limb_wrenches_stream_matches_the_sensor_samples(ros, robot):
    node, io = setup(ros)
    wait_for_start(ros, node, io)
    step_lockstep(ros, node, io, robot, 20)
    final = node.world.t_ns
    assert ros.spin_until(lambda: stamps(io["wrenches"])[-1:] == [final], timeout_s=5.0)
    assert ros.spin_until(lambda: stamps(io["sensors"])[-1:] == [final], timeout_s=5.0)
    # Reliable streams: one wrenches message per sensor sample, same stamps.
    assert stamps(io["wrenches"]) == stamps(io["sensors"]) == [k * 2 * MS for k in range(21)]
    for msg, sample_msg in zip(io["wrenches"], io["sensors"], strict=True):
        data, sample = from_msg(msg), from_msg(sample_msg)
        for limb in LIMBS:
            ours, theirs = getattr(data, limb), getattr(sample, limb)
            for name in ("force_local_n", "torque_local_nm", "force_world_n", "torque_world_nm"):
                assert np.all(np.isfinite(getattr(ours, name)))
                np.testing.assert_array_equal(getattr(ours, name), getattr(theirs, name))
            assert ours.in_contact == theirs.in_contact
        assert data.trace == sample.trace
        assert data.trace[-1].stage == "humanoid_sim"
    last = from_msg(io["wrenches"][-1])
    standing = last.left_foot.force_world_n[2] + last.right_foot.force_world_n[2]
    assert standing > 0.5 * robot.mass_kg * 9.81  # the feet carry the robot


def test_limb_wrenches_decimation(ros, robot):
    node, io = setup(ros, limb_wrenches_decimation=5)
    wait_for_start(ros, node, io)
    step_lockstep(ros, node, io, robot, 12)
    assert ros.spin_until(lambda: stamps(io["sensors"])[-1] == 12 * 2 * MS, timeout_s=5.0)
    # The wrenches are another stream (own reader): wait for its last sample
    # too, then for anything that should not be there.
    assert ros.spin_until(lambda: stamps(io["wrenches"])[-1:] == [10 * 2 * MS], timeout_s=5.0)
    ros.spin_for(0.2)
    assert stamps(io["wrenches"]) == [0, 5 * 2 * MS, 10 * 2 * MS]
