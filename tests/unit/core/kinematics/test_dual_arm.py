"""Dual-arm coupler: frozen relative pose, continuity at activation and release, bad input."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tablis_teleop.core.errors import ConfigError, InputRejected
from tablis_teleop.core.kinematics.dual_arm import (
    DualArmConfig,
    DualArmCoupler,
    inverse,
    relative_pose,
    transform,
)
from tablis_teleop.core.kinematics.whole_body_ik import FrameTarget, IkTargets

DT = 0.002


def _pose(x: float, y: float, z: float, rx: float, ry: float, rz: float) -> np.ndarray:
    return transform([x, y, z], pin.exp3(np.array([rx, ry, rz])))


LEFT0 = _pose(0.4, 0.25, 1.0, 0.1, -0.2, 0.3)
RIGHT0 = _pose(0.4, -0.25, 1.0, -0.1, 0.2, -0.3)
finite = st.floats(-0.3, 0.3)
motion = st.lists(st.tuples(*[finite] * 12), min_size=1, max_size=20)


def _moved(base: np.ndarray, d: tuple[float, ...]) -> np.ndarray:
    return base @ _pose(*d)


def _pose_distance(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    rel = inverse(a) @ b
    return float(np.linalg.norm(rel[:3, 3])), float(np.linalg.norm(pin.log3(rel[:3, :3])))


@settings(max_examples=60, deadline=None)
@given(motion)
def test_relative_pose_is_preserved_under_independent_operator_motion(steps):
    coupler = DualArmCoupler()
    coupler.step(LEFT0, RIGHT0, active=True, dt=DT)
    frozen = relative_pose(LEFT0, RIGHT0)
    for d in steps:
        left, right = coupler.step(_moved(LEFT0, d[:6]), _moved(RIGHT0, d[6:]), True, DT)
        position_error, rotation_error = _pose_distance(relative_pose(left, right), frozen)
        assert position_error < 1e-9 and rotation_error < 1e-9
        assert np.allclose(left[:3, :3].T @ left[:3, :3], np.eye(3), atol=1e-9)


@settings(max_examples=30, deadline=None)
@given(st.tuples(*[finite] * 6))
def test_the_object_follows_the_operators_common_motion(d):
    """Both operator hands moved by the same world motion: the coupled pair moves with them."""
    coupler = DualArmCoupler()
    coupler.step(LEFT0, RIGHT0, True, DT)
    motion_world = _pose(*d)
    left, right = coupler.step(motion_world @ LEFT0, motion_world @ RIGHT0, True, DT)
    assert np.allclose(left, motion_world @ LEFT0, atol=1e-9)
    assert np.allclose(right, motion_world @ RIGHT0, atol=1e-9)


def test_off_passes_the_targets_through():
    coupler = DualArmCoupler()
    left, right = _moved(LEFT0, (0.1,) * 6), _moved(RIGHT0, (-0.1,) * 6)
    out = coupler.step(left, right, False, DT)
    assert np.array_equal(out[0], left) and np.array_equal(out[1], right)


def test_activation_is_continuous():
    coupler = DualArmCoupler()
    left, right = coupler.step(LEFT0, RIGHT0, True, DT)  # rising edge: no jump
    assert np.allclose(left, LEFT0, atol=1e-12) and np.allclose(right, RIGHT0, atol=1e-12)


def test_release_blends_smoothly_back_to_independent_targets():
    blend_s = 0.2
    coupler = DualArmCoupler(DualArmConfig(release_blend_s=blend_s))
    coupler.step(LEFT0, RIGHT0, True, DT)
    # The operator hands have drifted apart: coupled and independent pairs differ by ~5 cm.
    op_left = _moved(LEFT0, (0.0, 0.05, 0.0, 0.0, 0.0, 0.2))
    op_right = _moved(RIGHT0, (0.0, -0.05, 0.0, 0.0, 0.0, -0.2))
    coupled = coupler.step(op_left, op_right, True, DT)
    previous = coupled
    largest_jump_m = 0.0
    n_blend = round(blend_s / DT)
    for i in range(n_blend + 10):
        out = coupler.step(op_left, op_right, False, DT)
        largest_jump_m = max(largest_jump_m, _pose_distance(previous[0], out[0])[0],
                             _pose_distance(previous[1], out[1])[0])  # fmt: skip
        previous = out
        if i == n_blend // 2:
            assert coupler.blending
    separation_m = _pose_distance(coupled[0], op_left)[0]
    assert separation_m > 0.04
    # A smoothstep over n cycles moves at most 1.5/n of the gap per cycle.
    assert largest_jump_m < 1.6 * separation_m / n_blend
    assert not coupler.blending
    assert np.allclose(out[0], op_left, atol=1e-12) and np.allclose(out[1], op_right, atol=1e-12)


def test_reactivation_during_a_blend_freezes_the_blended_pair():
    coupler = DualArmCoupler(DualArmConfig(release_blend_s=0.2))
    coupler.step(LEFT0, RIGHT0, True, DT)
    op_left, op_right = _moved(LEFT0, (0.0, 0.06, 0, 0, 0, 0)), RIGHT0
    for _ in range(30):
        blended = coupler.step(op_left, op_right, False, DT)
    again = coupler.step(op_left, op_right, True, DT)
    assert _pose_distance(blended[0], again[0])[0] < 1e-9
    assert _pose_distance(blended[1], again[1])[0] < 1e-9
    assert np.allclose(coupler.left_T_right, relative_pose(*blended), atol=1e-9)


def test_freeze_from_measured_hands():
    coupler = DualArmCoupler()
    measured_left, measured_right = _moved(LEFT0, (0.01,) * 6), _moved(RIGHT0, (0.02,) * 6)
    coupler.activate(measured_left, measured_right, LEFT0, RIGHT0)
    left, right = coupler.step(LEFT0, RIGHT0, True, DT)
    assert np.allclose(left, measured_left, atol=1e-9) and np.allclose(right, measured_right)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_targets_are_rejected_and_leave_the_state(bad):
    coupler = DualArmCoupler()
    coupler.step(LEFT0, RIGHT0, True, DT)
    frozen = coupler.left_T_right.copy()
    broken = LEFT0.copy()
    broken[0, 3] = bad
    with pytest.raises(InputRejected, match="left_hand"):
        coupler.step(broken, RIGHT0, True, DT)
    skewed = RIGHT0.copy()
    skewed[:3, :3] *= 1.1
    with pytest.raises(InputRejected, match="right_hand"):
        coupler.step(LEFT0, skewed, False, DT)
    assert coupler.active and np.array_equal(coupler.left_T_right, frozen)
    with pytest.raises(ValueError, match="dt"):
        coupler.step(LEFT0, RIGHT0, True, bad)


def test_bad_config_is_a_config_error():
    with pytest.raises(ConfigError):
        DualArmConfig(release_blend_s=-1.0)


def test_apply_rewrites_only_the_hands():
    coupler = DualArmCoupler()

    def targets(left: np.ndarray, right: np.ndarray) -> IkTargets:
        return IkTargets(
            com_position_m=np.array([0.0, 0.0, 0.8]), left_foot=None, right_foot=None,
            left_hand=FrameTarget(left[:3, 3], left[:3, :3]),
            right_hand=FrameTarget(right[:3, 3], right[:3, :3]),
        )  # fmt: skip

    coupler.apply(targets(LEFT0, RIGHT0), True, DT)
    out = coupler.apply(targets(_moved(LEFT0, (0.05, 0, 0, 0, 0, 0)), RIGHT0), True, DT)
    left = transform(out.left_hand.position_m, out.left_hand.rotation)
    right = transform(out.right_hand.position_m, out.right_hand.rotation)
    assert _pose_distance(relative_pose(left, right), relative_pose(LEFT0, RIGHT0))[0] < 1e-9
    assert np.array_equal(out.com_position_m, [0.0, 0.0, 0.8])
