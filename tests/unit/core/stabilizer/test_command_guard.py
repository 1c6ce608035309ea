"""Command validation, the stale-command hold posture and the smooth resume."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.kinematics.robot_model import load_robot
from tablis_teleop.core.kinematics.whole_body_ik import (
    FrameTarget,
    IkConfig,
    WholeBodyIK,
    targets_from_posture,
)
from tablis_teleop.core.stabilizer.command_guard import CommandGuard, CommandGuardConfig
from tablis_teleop.core.stabilizer.types import StabilizerMode
from tablis_teleop.core.types import Pose, WholeBodyCommand

DT = 0.002
MS = 1_000_000


@pytest.fixture(scope="module")
def robot():
    return load_robot("talos")


def make_command(robot, stamp_ns=0, q=None, **changes) -> WholeBodyCommand:
    q = np.array(robot.q_initial if q is None else q)
    data = robot.model.createData()
    com = np.array(pin.centerOfMass(robot.model, data, q, False))
    command = WholeBodyCommand(
        stamp_ns=stamp_ns, seq=1, joint_names=robot.joint_names, positions_rad=q[7:].copy(),
        velocities_radps=np.zeros(robot.n_joints), base_pose=Pose.of(q[:3], q[3:7]),
        com_ref_m=com, zmp_ref_m=np.array([com[0], com[1], 0.0]),
    )  # fmt: skip
    return dataclasses.replace(command, **changes)


def lifted_posture(robot) -> np.ndarray:
    """Left sole 5 cm up, COM over the right sole (what a command holds mid-step)."""
    ik = WholeBodyIK(robot, IkConfig(iterations_per_cycle=60))
    start = targets_from_posture(robot, robot.q_initial)
    com = start.com_position_m.copy()
    com[1] = start.right_foot.position_m[1]
    left = FrameTarget(
        start.left_foot.position_m + np.array([0.0, 0.0, 0.05]), start.left_foot.rotation
    )
    targets = dataclasses.replace(start, com_position_m=com, left_foot=left, head=None)
    return ik.solve(robot.q_initial, targets).q


def test_a_valid_command_is_accepted_in_model_order(robot):
    guard = CommandGuard(robot)
    names = tuple(reversed(robot.joint_names))
    positions = np.array(robot.q_initial[7:])[::-1].copy()
    command = make_command(robot, joint_names=names, positions_rad=positions,
                           velocities_radps=np.zeros(len(names)))  # fmt: skip
    valid = guard.accept(command)
    np.testing.assert_allclose(valid.q, robot.q_initial)


def test_locked_joints_may_be_listed(robot):
    guard = CommandGuard(robot)
    locked = tuple(robot.locked_joint_values_rad)
    command = make_command(robot)
    command = dataclasses.replace(
        command, joint_names=(*command.joint_names, *locked),
        positions_rad=np.concatenate([command.positions_rad, np.zeros(len(locked))]),
        velocities_radps=np.zeros(robot.n_joints + len(locked)),
    )  # fmt: skip
    valid = guard.accept(command)
    # The locked joints' zeros are ignored: the model's joints are the command's.
    np.testing.assert_allclose(valid.q, robot.q_initial)


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda r, c: {"positions_rad": np.where(np.arange(r.n_joints) == 3, np.nan,
                                                 c.positions_rad)}, "positions_rad"),
        (lambda r, c: {"positions_rad": c.positions_rad[:-1]}, "positions_rad"),
        (lambda r, c: {"velocities_radps": np.zeros(3)}, "velocities_radps"),
        (lambda r, c: {"joint_names": ("no_such_joint", *c.joint_names[1:])}, "joint_names"),
        (lambda r, c: {"joint_names": (*c.joint_names[:-1], c.joint_names[0])}, "joint_names"),
        (lambda r, c: {"positions_rad": c.positions_rad + np.where(
            np.arange(r.n_joints) == 3, 1.0, 0.0) * 5.0}, "positions_rad[leg_left_4_joint]"),
        (lambda r, c: {"base_pose": Pose.of([0, 0, 1], [0, 0, 0, 2.0])}, "base_pose.orientation"),
        (lambda r, c: {"com_ref_m": np.array([0.0, np.inf, 1.0])}, "com_ref_m"),
    ],
)  # fmt: skip
def test_bad_commands_are_rejected_and_the_last_valid_one_kept(robot, change, field):
    guard = CommandGuard(robot)
    good = guard.accept(make_command(robot, stamp_ns=1 * MS))
    base = make_command(robot, stamp_ns=2 * MS)
    with pytest.raises(InputRejected) as info:
        guard.accept(dataclasses.replace(base, **change(robot, base)))
    assert info.value.field == field
    assert guard.latest is good


def test_a_small_excess_over_the_limits_is_clipped_not_rejected(robot):
    guard = CommandGuard(robot, CommandGuardConfig(joint_limit_tolerance_rad=0.02))
    q = np.array(robot.q_initial)
    i = robot.joint_index("leg_left_4_joint")
    q[7 + i] = robot.joint_lower_rad[i] - 0.01
    valid = guard.accept(make_command(robot, q=q))
    assert valid.q[7 + i] == pytest.approx(robot.joint_lower_rad[i])


def test_old_stamps_are_rejected(robot):
    guard = CommandGuard(robot)
    guard.accept(make_command(robot, stamp_ns=10 * MS))
    with pytest.raises(InputRejected, match="not newer"):
        guard.accept(make_command(robot, stamp_ns=10 * MS))


def test_fresh_commands_pass_through(robot):
    guard = CommandGuard(robot)
    command = make_command(robot, stamp_ns=0)
    guard.accept(command)
    effective = guard.effective(50 * MS, DT)
    assert effective.mode == StabilizerMode.RESUMING  # from the start-up hold
    guard.reset()
    guard.config = CommandGuardConfig(resume_time_s=0.0)
    guard.accept(command)
    effective = guard.effective(50 * MS, DT)
    assert effective.mode == StabilizerMode.ACTIVE
    np.testing.assert_array_equal(effective.q[7:], command.positions_rad)


def test_stale_command_holds_a_flat_double_support_posture(robot):
    guard = CommandGuard(robot, CommandGuardConfig(resume_time_s=0.0, command_timeout_s=0.1))
    q_lifted = lifted_posture(robot)
    guard.accept(make_command(robot, stamp_ns=0, q=q_lifted))
    assert guard.effective(0, DT).mode == StabilizerMode.ACTIVE
    t = 0
    for _ in range(3000):  # 6 s: the hold moves slowly
        t += 2 * MS
        effective = guard.effective(t, DT, contacts=(False, True))
    assert effective.mode == StabilizerMode.HOLDING
    assert guard.stale_holds == 1
    posture = targets_from_posture(robot, effective.q)
    left, right = posture.left_foot, posture.right_foot
    assert left.position_m[2] == pytest.approx(right.position_m[2], abs=2e-3)  # lowered
    for sole in (left, right):
        assert abs(sole.rotation[2, 2] - 1.0) < 1e-3  # flat
    mid = 0.5 * (left.position_m + right.position_m)
    standing = targets_from_posture(robot, robot.q_initial)
    offset = standing.com_position_m - 0.5 * (
        standing.left_foot.position_m + standing.right_foot.position_m
    )
    np.testing.assert_allclose(posture.com_position_m[:2] - mid[:2], offset[:2], atol=3e-3)
    assert np.all(effective.q[7:] >= robot.joint_lower_rad - 1e-9)
    assert np.all(effective.q[7:] <= robot.joint_upper_rad + 1e-9)


def test_hold_moves_slowly_and_resume_is_smooth(robot):
    config = CommandGuardConfig(command_timeout_s=0.1, resume_time_s=1.0)
    guard = CommandGuard(robot, config)
    q_lifted = lifted_posture(robot)
    guard.reset(q_lifted)
    guard.accept(make_command(robot, stamp_ns=0, q=q_lifted))
    previous = guard.effective(0, DT).q
    t, biggest = 0, 0.0
    for _ in range(500):
        t += 2 * MS
        q = guard.effective(t, DT, (False, True)).q
        biggest = max(biggest, float(np.abs(q[7:] - previous[7:]).max()))
        previous = q
    held = previous
    assert biggest < 0.01  # rad per 2 ms: no jump into the hold
    guard.accept(make_command(robot, stamp_ns=t + 2 * MS, q=q_lifted))
    first = guard.effective(t + 2 * MS, DT)
    assert first.mode == StabilizerMode.RESUMING
    assert np.abs(first.q[7:] - held[7:]).max() < 0.01
    stamp = t + 2 * MS
    for _ in range(600):
        stamp += 2 * MS
        guard.accept(make_command(robot, stamp_ns=stamp, q=q_lifted))
        last = guard.effective(stamp, DT)
    assert last.mode == StabilizerMode.ACTIVE
    np.testing.assert_allclose(last.q, q_lifted)


def test_before_any_command_the_initial_posture_is_held(robot):
    guard = CommandGuard(robot)
    for k in range(50):
        effective = guard.effective(k * 2 * MS, DT)
    assert effective.mode == StabilizerMode.HOLDING
    assert guard.stale_holds == 0
    assert np.abs(effective.q[7:] - robot.q_initial[7:]).max() < 1e-3


def test_estop_holds_whatever_the_command_and_is_not_a_stale_hold(robot):
    guard = CommandGuard(robot, CommandGuardConfig(resume_time_s=0.0, command_timeout_s=0.1))
    q_lifted = lifted_posture(robot)
    guard.accept(make_command(robot, stamp_ns=0, q=q_lifted))
    assert guard.effective(0, DT).mode == StabilizerMode.ACTIVE
    t = 0
    for _ in range(3000):  # fresh commands every cycle, the stop on
        t += 2 * MS
        guard.accept(make_command(robot, stamp_ns=t, q=q_lifted))
        effective = guard.effective(t, DT, contacts=(False, True), estop=True)
        assert effective.mode == StabilizerMode.HOLDING and effective.source is None
    assert (guard.estop_holds, guard.stale_holds) == (1, 0)
    posture = targets_from_posture(robot, effective.q)  # the same safe posture as a stale hold
    assert posture.left_foot.position_m[2] == pytest.approx(
        posture.right_foot.position_m[2], abs=2e-3
    )
    t += 2 * MS
    guard.accept(make_command(robot, stamp_ns=t, q=q_lifted))
    assert guard.effective(t, DT).mode == StabilizerMode.ACTIVE  # released: the command again
