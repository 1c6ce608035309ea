"""slave_stabilizer node: lockstep matching, bounded wait, bad input, stale hold, floors, probe echo."""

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
    WholeBodyCommand,
)

from sim.world import HumanoidWorld, WorldConfig
from tablis_teleop.conversions import ns_from_time, to_msg
from tablis_teleop.core.kinematics.robot_model import load_robot
from tablis_teleop.core.stabilizer.types import StabilizerMode
from tablis_teleop.core.types import Pose
from tablis_teleop.core.types import WholeBodyCommand as CommandData
from tablis_teleop.nodes.base import STREAM_QOS
from tablis_teleop.nodes.probe_reflector import PROBE_QOS
from tablis_teleop.nodes.slave_stabilizer import SlaveStabilizerNode

MS = 1_000_000


@pytest.fixture(scope="module")
def robot():
    return load_robot("talos")


@pytest.fixture(scope="module")
def world(robot):
    w = HumanoidWorld(WorldConfig(), robot)
    w.step(300)
    yield w
    w.close()


def standing_command(robot, stamp_ns: int) -> WholeBodyCommand:
    q = np.array(robot.q_initial)
    com = np.array(pin.centerOfMass(robot.model, robot.model.createData(), q, False))
    data = CommandData(
        stamp_ns=stamp_ns, seq=1, joint_names=robot.joint_names, positions_rad=q[7:],
        velocities_radps=np.zeros(robot.n_joints), base_pose=Pose.of(q[:3], q[3:7]),
        com_ref_m=com, zmp_ref_m=np.array([com[0], com[1], 0.0]),
    )  # fmt: skip
    return to_msg(data)


def sensors_msg(world, stamp_ns: int) -> SlaveSensors:
    return to_msg(dataclasses.replace(world.sensors(), stamp_ns=stamp_ns))


def setup(ros, **params):
    node = ros.add(
        SlaveStabilizerNode,
        parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
    )
    io = {
        "sensors": ros.publisher(SlaveSensors, "/slave/sensors", STREAM_QOS),
        "command": ros.publisher(WholeBodyCommand, "/slave/whole_body_command", STREAM_QOS),
        "joint": ros.collect(WholeBodyCommand, "/slave/joint_command", STREAM_QOS),
        "state": ros.collect(StabilizerState, "/slave/stabilizer_state", STREAM_QOS),
    }
    ros.spin_for(0.3)  # discovery
    return node, io


def test_lockstep_answers_each_sample_with_the_command_of_its_time(ros, robot, world):
    node, io = setup(ros)
    for k in range(5):
        stamp = k * 2 * MS
        io["command"].publish(standing_command(robot, stamp))
        io["sensors"].publish(sensors_msg(world, stamp))
        assert ros.spin_until(lambda n=k: len(io["joint"]) > n, timeout_s=3.0)
    stamps = [ns_from_time(m.header.stamp) for m in io["joint"]]
    assert stamps == [k * 2 * MS for k in range(5)]
    assert node.command_misses == 0
    last = io["joint"][-1]
    assert tuple(last.joint_names) == robot.joint_names
    assert np.all(np.isfinite(last.positions_rad))
    assert [s.stage for s in last.trace][-1] == "slave_stabilizer"
    assert ros.spin_until(lambda: len(io["state"]) >= 5, timeout_s=2.0)


def test_a_missing_command_is_waited_for_then_the_newest_is_used(ros, robot, world):
    node, io = setup(ros, command_wait_s=0.05)
    io["command"].publish(standing_command(robot, 0))
    io["sensors"].publish(sensors_msg(world, 0))
    assert ros.spin_until(lambda: len(io["joint"]) == 1, timeout_s=3.0)
    io["sensors"].publish(sensors_msg(world, 2 * MS))  # no command stamped 2 ms
    ros.spin_for(0.02)
    assert len(io["joint"]) == 1  # still waiting (bounded)
    assert ros.spin_until(lambda: len(io["joint"]) == 2, timeout_s=3.0)
    assert ns_from_time(io["joint"][1].header.stamp) == 2 * MS
    assert node.command_misses == 1


def test_bad_commands_are_counted_and_the_output_stays_valid(ros, robot, world):
    node, io = setup(ros, mode="realtime")
    io["command"].publish(standing_command(robot, 0))
    bad = standing_command(robot, 2 * MS)
    bad.positions_rad[0] = float("nan")
    io["command"].publish(bad)
    unknown = standing_command(robot, 4 * MS)
    unknown.joint_names[0] = "bogus_joint"
    io["command"].publish(unknown)
    assert ros.spin_until(lambda: node.rejections.count == 2, timeout_s=3.0)
    io["sensors"].publish(sensors_msg(world, 6 * MS))
    assert ros.spin_until(lambda: io["joint"] and io["state"], timeout_s=3.0)
    assert np.all(np.isfinite(io["joint"][-1].positions_rad))
    assert io["state"][-1].rejected_commands == 2
    assert node.rejections.by_field == {"positions_rad": 1, "joint_names": 1}


def test_a_stale_command_makes_the_robot_hold(ros, robot, world):
    _, io = setup(ros, mode="realtime")
    io["command"].publish(standing_command(robot, 0))
    ros.spin_for(0.1)
    for k in range(80):  # 160 ms of sensor time, no new command
        io["sensors"].publish(sensors_msg(world, k * 2 * MS))
        ros.spin_until(lambda n=k: len(io["state"]) > n, timeout_s=2.0)
    modes = [s.mode for s in io["state"]]
    assert modes[-1] == StabilizerMode.HOLDING
    assert StabilizerMode.RESUMING in modes[:40]  # fresh at first (blending in from start-up)
    assert io["state"][-1].stale_holds == 1


def test_floor_heights_reach_the_stabilizer_and_bad_ones_are_refused(ros, robot, world):
    node, _ = setup(ros, mode="realtime")
    floors = ros.publisher(FloorHeights, "/slave/floor_heights", STREAM_QOS)
    ros.spin_for(0.3)
    floors.publish(FloorHeights(left_floor_height_m=0.07, right_floor_height_m=0.0))
    assert ros.spin_until(lambda: node._floors_m == (0.07, 0.0), timeout_s=3.0)
    floors.publish(FloorHeights(left_floor_height_m=float("nan"), right_floor_height_m=0.0))
    floors.publish(FloorHeights(left_floor_height_m=0.0, right_floor_height_m=5.0))
    assert ros.spin_until(lambda: node.floor_rejections.count == 2, timeout_s=3.0)
    assert node.floor_rejections.by_field == {"left_floor_height_m": 1, "right_floor_height_m": 1}
    assert node._floors_m == (0.07, 0.0)  # the last valid ones are kept


def test_the_embedded_reflector_echoes_slave_probes(ros, robot):
    setup(ros)
    out = ros.publisher(DelayProbe, "/delay/probe/slave/out", PROBE_QOS)
    back = ros.collect(DelayProbe, "/delay/probe/slave/back", PROBE_QOS)
    ros.spin_for(0.3)
    out.publish(DelayProbe(seq=7, segment="slave", sent_wall_ns=1))
    assert ros.spin_until(lambda: back, timeout_s=3.0)
    assert back[0].seq == 7 and back[0].reflected_by == "/slave_stabilizer"
