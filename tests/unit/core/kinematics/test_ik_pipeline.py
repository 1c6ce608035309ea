"""One cycle of IK → smoother → COM/ZMP reference, and the command it publishes."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from tablis_teleop.core.kinematics.pipeline import IkSmootherPipeline
from tablis_teleop.core.kinematics.robot_model import RobotModel
from tablis_teleop.core.kinematics.whole_body_ik import FrameTarget
from tablis_teleop.core.types import StageStamp

DT = 0.002


def test_a_period_must_be_positive(talos: RobotModel) -> None:
    pipeline = IkSmootherPipeline(talos)
    targets = pipeline.ik.targets_at(talos.q_initial)
    with pytest.raises(ValueError, match=r"^dt must be > 0, got 0\.0$"):
        pipeline.step(targets, 0.0)


def test_standing_targets_keep_the_robot_at_rest(talos: RobotModel) -> None:
    pipeline = IkSmootherPipeline(talos)
    targets = pipeline.ik.targets_at(talos.q_initial)
    out = pipeline.step(targets, DT, floor_height_m=0.05)
    np.testing.assert_allclose(out.q, talos.q_initial, atol=1e-6)
    np.testing.assert_allclose(out.v, 0.0, atol=1e-3)
    data = talos.model.createData()
    com = pin.centerOfMass(talos.model, data, out.q, False)
    np.testing.assert_allclose(out.reference.com_position_m, com, atol=1e-12)
    # The ZMP reference lies on the floor given; at rest it is under the COM.
    assert out.reference.zmp_position_m[2] == pytest.approx(0.05)
    np.testing.assert_allclose(out.reference.zmp_position_m[:2], com[:2], atol=1e-4)


def test_state_advances_to_the_outputs(talos: RobotModel) -> None:
    pipeline = IkSmootherPipeline(talos)
    targets = pipeline.ik.targets_at(talos.q_initial)
    hand = targets.left_hand
    moved = dataclasses.replace(
        targets,
        left_hand=FrameTarget(hand.position_m + np.array([0.05, 0.0, 0.05]), hand.rotation),
    )
    first = pipeline.step(moved, DT)
    np.testing.assert_array_equal(pipeline.q_ik, first.ik.q)
    np.testing.assert_array_equal(pipeline.q, first.q)
    np.testing.assert_array_equal(pipeline.v, first.v)
    assert not np.allclose(first.ik.q, talos.q_initial)
    # The smoother moves only part of the way in one period, at a finite speed.
    assert (
        0.0 < np.abs(first.q - talos.q_initial).max() < np.abs(first.ik.q - talos.q_initial).max()
    )
    assert first.spline_duration_s > DT
    second = pipeline.step(moved, DT)
    assert np.abs(second.q - talos.q_initial).max() > np.abs(first.q - talos.q_initial).max()
    pipeline.reset()
    np.testing.assert_array_equal(pipeline.q, talos.q_initial)
    np.testing.assert_array_equal(pipeline.v, 0.0)


def test_command_carries_the_smoothed_state_and_references(talos: RobotModel) -> None:
    pipeline = IkSmootherPipeline(talos)
    targets = pipeline.ik.targets_at(talos.q_initial)
    out = pipeline.step(targets, DT)
    trace = (StageStamp("ik_smoother", 1, 2, 3),)
    command = out.command(talos.joint_names, stamp_ns=123, seq=4, trace=trace)
    assert (command.stamp_ns, command.seq, command.trace) == (123, 4, trace)
    assert command.joint_names == talos.joint_names
    np.testing.assert_array_equal(command.positions_rad, out.q[7:])
    np.testing.assert_array_equal(command.velocities_radps, out.v[6:])
    np.testing.assert_array_equal(command.base_pose.position_m, out.q[:3])
    np.testing.assert_array_equal(command.base_pose.quaternion_xyzw, out.q[3:7])
    np.testing.assert_array_equal(command.com_ref_m, out.reference.com_position_m)
    np.testing.assert_array_equal(command.zmp_ref_m, out.reference.zmp_position_m)
