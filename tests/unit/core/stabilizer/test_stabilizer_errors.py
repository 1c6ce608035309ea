"""The command guard's rejections say exactly which field, which value and why; its timeout edge.

The node logs ``str(exc)`` of each rejected command; an operator reading it
must see the joint, the value and the limit (``field=value: reason``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest

from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.kinematics.robot_model import RobotModel, load_robot
from tablis_teleop.core.stabilizer.command_guard import CommandGuard, CommandGuardConfig
from tablis_teleop.core.stabilizer.types import ImuSample, SlaveSensors, StabilizerMode
from tablis_teleop.core.types import LimbWrench, Pose, StageStamp, WholeBodyCommand


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return load_robot("talos")


@pytest.fixture(scope="module")
def guard(robot: RobotModel) -> CommandGuard:
    return CommandGuard(robot)


def _command(robot: RobotModel, **changes: object) -> WholeBodyCommand:
    q = np.array(robot.q_initial)
    com = np.array(pin.centerOfMass(robot.model, robot.model.createData(), q, False))
    command = WholeBodyCommand(
        stamp_ns=5,
        seq=1,
        joint_names=robot.joint_names,
        positions_rad=q[7:].copy(),
        velocities_radps=np.zeros(robot.n_joints),
        base_pose=Pose.of(q[:3], q[3:7]),
        com_ref_m=com,
        zmp_ref_m=np.array([com[0], com[1], 0.0]),
    )
    return dataclasses.replace(command, **changes)


def _text(guard: CommandGuard, command: WholeBodyCommand) -> str:
    with pytest.raises(InputRejected) as info:
        guard.validate(command)
    return str(info.value)


def test_wrong_lengths_name_the_expected_count(robot: RobotModel, guard: CommandGuard) -> None:
    n = robot.n_joints
    text = _text(guard, _command(robot, positions_rad=np.zeros(n - 1)))
    assert text == f"positions_rad={(n - 1,)}: expected {n} values"
    text = _text(guard, _command(robot, velocities_radps=np.zeros(2)))
    assert text == f"velocities_radps=(2,): expected {n} values (or none)"


def test_joint_name_errors_list_the_culprits(robot: RobotModel, guard: CommandGuard) -> None:
    names = list(robot.joint_names)
    bad = list(names)
    bad[0], bad[5] = "elbow_x", "knee_y"
    text = _text(guard, _command(robot, joint_names=tuple(bad)))
    assert text == "joint_names=['elbow_x', 'knee_y']: unknown joints"
    duplicated = (*names[:-1], names[0])
    text = _text(guard, _command(robot, joint_names=duplicated))
    assert text == f"joint_names={names[:5]}: duplicate joint names"
    locked = tuple(robot.locked_joint_values_rad)
    without_two = (*names[2:], *locked)
    positions = np.zeros(len(without_two))
    text = _text(
        guard,
        _command(
            robot,
            joint_names=without_two,
            positions_rad=positions,
            velocities_radps=np.zeros(0),
        ),
    )
    assert text == f"joint_names={names[:2]}: IK joints missing from the command"


def test_non_finite_values_are_named(robot: RobotModel, guard: CommandGuard) -> None:
    q = np.array(robot.q_initial[7:])
    q[1] = math.nan
    text = _text(guard, _command(robot, positions_rad=q))
    assert text == f"positions_rad={q.tolist()[:8]}: non-finite"
    v = np.zeros(robot.n_joints)
    v[0] = math.inf
    text = _text(guard, _command(robot, velocities_radps=v))
    assert text == f"velocities_radps={v.tolist()[:8]}: non-finite"
    text = _text(guard, _command(robot, zmp_ref_m=np.array([0.0, 0.0])))
    assert text == "zmp_ref_m=[0.0, 0.0]: expected 3 finite values"


def test_a_joint_outside_its_limits_shows_the_range(robot: RobotModel) -> None:
    config = CommandGuardConfig()
    guard = CommandGuard(robot, config)
    tol = config.joint_limit_tolerance_rad
    i = robot.joint_index("leg_left_4_joint")
    lower = robot.joint_lower_rad[i] - tol
    upper = robot.joint_upper_rad[i] + tol
    q = np.array(robot.q_initial[7:])
    q[i] = lower - 0.01
    text = _text(guard, _command(robot, positions_rad=q))
    assert text == (
        f"positions_rad[leg_left_4_joint]={float(q[i])!r}: "
        f"outside [{lower:.4f}, {upper:.4f}] (limits + tolerance)"
    )
    # Inside the tolerance band the command is clipped to the limit, not rejected.
    q[i] = lower + 0.5 * tol
    valid = guard.validate(_command(robot, positions_rad=q))
    assert valid.q[7 + i] == pytest.approx(robot.joint_lower_rad[i])


def test_an_old_stamp_names_the_last_accepted_one(robot: RobotModel) -> None:
    guard = CommandGuard(robot)
    guard.accept(_command(robot, stamp_ns=7))
    with pytest.raises(InputRejected) as info:
        guard.accept(_command(robot, stamp_ns=7))
    assert str(info.value) == "header.stamp=7: not newer than the last accepted 7"
    assert guard.accept(_command(robot, stamp_ns=8)).stamp_ns == 8


def test_a_command_exactly_command_timeout_s_old_is_still_followed(robot: RobotModel) -> None:
    guard = CommandGuard(robot, CommandGuardConfig(command_timeout_s=0.1, resume_time_s=0.0))
    valid = guard.accept(_command(robot, stamp_ns=10**9))
    out = guard.effective(10**9 + 100_000_000, 0.002)
    assert out.mode == StabilizerMode.ACTIVE and out.source is valid
    assert out.age_s == pytest.approx(0.1)
    np.testing.assert_array_equal(out.q, valid.q)
    out = guard.effective(10**9 + 100_000_001, 0.002)
    assert out.mode == StabilizerMode.HOLDING and out.source is None
    assert guard.stale_holds == 1


def test_sensor_wrenches_keep_the_stamp_and_trace() -> None:
    trace = (StageStamp("slave_sim", 1, 2, 3),)
    wrench = LimbWrench(force_world_n=np.array([0.0, 0.0, 400.0]), in_contact=True)
    sensors = SlaveSensors(
        stamp_ns=42,
        joint_names=("a",),
        positions_rad=np.zeros(1),
        velocities_radps=np.zeros(1),
        efforts_nm=np.zeros(1),
        imu=ImuSample(),
        left_hand=LimbWrench(),
        right_hand=LimbWrench(),
        left_foot=wrench,
        right_foot=LimbWrench(),
        zmp_measured_m=np.zeros(3),
        zmp_measured_valid=True,
        trace=trace,
    )
    wrenches = sensors.limb_wrenches()
    assert (wrenches.stamp_ns, wrenches.trace) == (42, trace)
    assert wrenches.left_foot is wrench and wrenches.right_hand is sensors.right_hand


def test_resume_blends_com_and_zmp_references_from_the_held_posture(robot: RobotModel) -> None:
    # Written after the held-out seed-1 sample showed these references unchecked.
    guard = CommandGuard(robot, CommandGuardConfig(resume_time_s=0.1))
    held = guard.effective(0, 0.002)  # no command yet: hold the initial posture
    com_hold = np.array(pin.centerOfMass(robot.model, robot.model.createData(), held.q, False))
    command = _command(robot, stamp_ns=1_000_000)
    command = dataclasses.replace(
        command, com_ref_m=command.com_ref_m + np.array([0.02, 0.01, 0.0])
    )
    valid = guard.accept(command)
    first = guard.effective(2_000_000, 0.002)
    assert first.mode == StabilizerMode.RESUMING
    s = 0.02**2 * (3.0 - 2.0 * 0.02)  # smoothstep(0.002 / 0.1)
    np.testing.assert_allclose(first.com_ref_m, (1 - s) * com_hold + s * valid.com_ref_m, atol=1e-9)
    zmp_from = np.array([com_hold[0], com_hold[1], held.zmp_ref_m[2]])
    np.testing.assert_allclose(first.zmp_ref_m, (1 - s) * zmp_from + s * valid.zmp_ref_m, atol=1e-9)
    for k in range(2, 60):
        guard.accept(dataclasses.replace(command, stamp_ns=2_000_000 * k))
        out = guard.effective(2_000_000 * k, 0.002)
    assert out.mode == StabilizerMode.ACTIVE
    np.testing.assert_array_equal(out.com_ref_m, valid.com_ref_m)
