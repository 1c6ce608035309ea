"""Operator → robot retargeting: scaled displacements and relative rotations from both initial poses."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest

from tablis_teleop.core.errors import ConfigError, InputRejected
from tablis_teleop.core.kinematics.retarget import RetargetConfig, Retargeter
from tablis_teleop.core.kinematics.robot_model import FRAME_KEYS, RobotModel
from tablis_teleop.core.kinematics.whole_body_ik import (
    FrameTarget,
    IkTargets,
    WholeBodyIK,
    targets_from_posture,
)


def _operator_initial() -> IkTargets:
    """A human standing somewhere else in its room, hands turned differently from the robot's."""
    turn = pin.exp3(np.array([0.0, 0.0, 0.3]))
    return IkTargets(
        com_position_m=np.array([1.0, 2.0, 1.1]),
        left_foot=FrameTarget(np.array([1.0, 2.1, 0.0]), np.eye(3)),
        right_foot=FrameTarget(np.array([1.0, 1.9, 0.0]), np.eye(3)),
        left_hand=FrameTarget(np.array([1.3, 2.3, 1.0]), turn),
        right_hand=FrameTarget(np.array([1.3, 1.7, 1.0]), turn.T),
        head=FrameTarget(np.array([1.0, 2.0, 1.7]), np.eye(3)),
        base=FrameTarget(None, np.eye(3)),
    )


def test_operator_at_its_initial_pose_gives_the_robot_initial_pose(talos: RobotModel) -> None:
    robot0 = targets_from_posture(talos, talos.q_initial)
    retargeter = Retargeter(robot0, _operator_initial())
    out = retargeter.retarget(_operator_initial())
    np.testing.assert_allclose(out.com_position_m, robot0.com_position_m)
    for key in FRAME_KEYS:
        np.testing.assert_allclose(out.frame(key).rotation, robot0.frame(key).rotation, atol=1e-12)
    np.testing.assert_allclose(out.left_hand.position_m, robot0.left_hand.position_m)
    assert out.base.position_m is None  # operator gave no base position


def test_displacements_are_scaled_human_to_robot(talos: RobotModel) -> None:
    robot0 = targets_from_posture(talos, talos.q_initial)
    op0 = _operator_initial()
    retargeter = Retargeter(robot0, op0)
    assert retargeter.config.scale == 0.96
    moved = dataclasses.replace(
        op0,
        com_position_m=op0.com_position_m + np.array([0.0, 0.1, -0.05]),
        right_hand=FrameTarget(
            op0.right_hand.position_m + np.array([0.2, 0.0, 0.1]), op0.right_hand.rotation
        ),
    )
    out = retargeter.retarget(moved)
    np.testing.assert_allclose(out.com_position_m - robot0.com_position_m, [0.0, 0.096, -0.048])
    np.testing.assert_allclose(
        out.right_hand.position_m - robot0.right_hand.position_m, [0.192, 0.0, 0.096]
    )
    np.testing.assert_allclose(out.left_foot.position_m, robot0.left_foot.position_m)


def test_rotations_are_relative_in_world_axes(talos: RobotModel) -> None:
    robot0 = targets_from_posture(talos, talos.q_initial)
    op0 = _operator_initial()
    # An initial hand rotation that does not commute with the yaw (a pure yaw would make
    # the world-axes and body-axes formulas agree).
    rolled = pin.exp3(np.array([0.4, 0.0, 0.0]))
    op0 = dataclasses.replace(op0, left_hand=FrameTarget(op0.left_hand.position_m, rolled))
    yaw30 = pin.exp3(np.array([0.0, 0.0, math.radians(30.0)]))
    moved = dataclasses.replace(
        op0, left_hand=FrameTarget(op0.left_hand.position_m, yaw30 @ op0.left_hand.rotation)
    )
    out = Retargeter(robot0, op0, RetargetConfig(scale=1.0)).retarget(moved)
    np.testing.assert_allclose(
        out.left_hand.rotation, yaw30 @ robot0.left_hand.rotation, atol=1e-12
    )


def test_missing_operator_fields_switch_constraints_off(talos: RobotModel) -> None:
    robot0 = targets_from_posture(talos, talos.q_initial)
    op0 = _operator_initial()
    out = Retargeter(robot0, op0).retarget(dataclasses.replace(op0, head=None, com_position_m=None))
    assert out.head is None and out.com_position_m is None and out.left_hand is not None


def test_retargeted_operator_motion_solves(talos: RobotModel) -> None:
    robot0 = targets_from_posture(talos, talos.q_initial)
    op0 = _operator_initial()
    moved = dataclasses.replace(
        op0,
        com_position_m=op0.com_position_m + np.array([0.0, 0.03, -0.05]),
        left_hand=FrameTarget(
            op0.left_hand.position_m + np.array([0.15, 0.05, 0.1]), op0.left_hand.rotation
        ),
    )
    targets = Retargeter(robot0, op0).retarget(moved)
    ik = WholeBodyIK(talos)
    q = talos.q_initial
    for _ in range(30):
        result = ik.solve(q, targets, 1)
        q = result.q
    assert result.converged


def test_bad_operator_input_and_config_are_rejected(talos: RobotModel) -> None:
    robot0 = targets_from_posture(talos, talos.q_initial)
    op0 = _operator_initial()
    bad = dataclasses.replace(
        op0, right_hand=FrameTarget(np.array([math.nan, 0.0, 1.0]), np.eye(3))
    )
    with pytest.raises(InputRejected) as info:
        Retargeter(robot0, op0).retarget(bad)
    assert info.value.field == "right_hand.position"
    with pytest.raises(ConfigError):
        RetargetConfig(scale=0.0)


def test_a_lateral_scale_scales_world_y_alone(talos: RobotModel) -> None:
    robot0 = targets_from_posture(talos, talos.q_initial)
    op0 = _operator_initial()
    retargeter = Retargeter(robot0, op0, RetargetConfig(scale=0.72, lateral_scale=1.25))
    step = np.array([0.2, 0.08, 0.1])
    moved = dataclasses.replace(
        op0,
        com_position_m=op0.com_position_m + step,
        left_foot=FrameTarget(op0.left_foot.position_m + step, op0.left_foot.rotation),
    )
    out = retargeter.retarget(moved)
    expected = [0.2 * 0.72, 0.08 * 1.25, 0.1 * 0.72]
    np.testing.assert_allclose(out.com_position_m - robot0.com_position_m, expected)
    np.testing.assert_allclose(out.left_foot.position_m - robot0.left_foot.position_m, expected)
    with pytest.raises(ConfigError) as info:
        RetargetConfig(scale=0.72, lateral_scale=0.0)
    assert info.value.key == "lateral_scale"
