"""Master grip coupling: equal and opposite, restoring, clipped, blind to common motion."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tablis_teleop.core.errors import ConfigError, InputRejected
from tablis_teleop.core.haptics.dual_arm_coupling import (
    DualArmCouplingConfig,
    dual_arm_coupling_wrenches,
)
from tablis_teleop.core.kinematics.dual_arm import relative_pose, transform

CONFIG = DualArmCouplingConfig()
R_L = pin.exp3(np.array([0.1, 0.2, -0.3]))
R_R = pin.exp3(np.array([-0.1, 0.1, 0.4]))
P_L, P_R = np.array([0.3, 0.25, 1.1]), np.array([0.3, -0.25, 1.1])
FROZEN = relative_pose(transform(P_L, R_L), transform(P_R, R_R))
ZERO = np.zeros(6)


def _wrenches(p_r=P_R, r_r=R_R, t_l=ZERO, t_r=ZERO, p_l=P_L, r_l=R_L, config=CONFIG):
    return dual_arm_coupling_wrenches(p_l, r_l, t_l, p_r, r_r, t_r, FROZEN, config)


def test_no_wrench_at_the_frozen_pose_at_rest():
    left, right = _wrenches()
    assert np.allclose(left, 0.0, atol=1e-9) and np.allclose(right, 0.0, atol=1e-9)


@settings(max_examples=50, deadline=None)
@given(st.tuples(*[st.floats(-0.2, 0.2)] * 12), st.tuples(*[st.floats(-1.0, 1.0)] * 12))
def test_pair_is_equal_and_opposite_and_restoring(offset, twists):
    p_r = P_R + np.array(offset[:3])
    r_r = R_R @ pin.exp3(np.array(offset[3:6]))
    left, right = _wrenches(p_r, r_r, np.array(twists[:6]), np.array(twists[6:]))
    assert np.allclose(left, -right, atol=1e-12)
    assert np.linalg.norm(right[:3]) <= CONFIG.max_force_n + 1e-9
    assert np.linalg.norm(right[3:]) <= CONFIG.max_torque_nm + 1e-9
    # At rest the spring pulls the right grip back toward its frozen position.
    at_rest, _ = _wrenches(p_r, R_R)
    displacement = np.array(offset[:3])
    if np.linalg.norm(displacement) > 1e-6:
        assert float(-at_rest[:3] @ displacement) < 0.0


def test_spring_and_damper_values_and_clip():
    _left, right = _wrenches(P_R + np.array([0.01, 0.0, 0.0]))
    assert np.allclose(right[:3], [-CONFIG.stiffness_npm * 0.01, 0.0, 0.0], atol=1e-9)
    _left, right = _wrenches(t_r=np.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.0]))
    assert np.allclose(right[:3], [0.0, -CONFIG.damping_nspm * 0.1, 0.0], atol=1e-9)
    _left, right = _wrenches(P_R + np.array([0.5, 0.0, 0.0]))
    assert np.isclose(np.linalg.norm(right[:3]), CONFIG.max_force_n)
    _left, right = _wrenches(r_r=R_R @ pin.exp3(np.array([0.0, 0.0, 0.05])))
    world_axis = R_R @ np.array([0.0, 0.0, 1.0])
    assert np.isclose(right[3:] @ world_axis, -CONFIG.rotational_stiffness_nmprad * 0.05)


def test_common_rigid_motion_gives_no_wrench():
    """Both grips translating and turning together (a rigid-body twist): nothing to correct."""
    omega = np.array([0.0, 0.0, 0.8])
    v_l = np.array([0.2, -0.1, 0.05])
    v_r = v_l + np.cross(omega, P_R - P_L)
    left, right = _wrenches(t_l=np.r_[v_l, omega], t_r=np.r_[v_r, omega])
    assert np.allclose(right, 0.0, atol=1e-9) and np.allclose(left, 0.0, atol=1e-9)


def test_coupled_point_grips_settle_to_the_frozen_offset():
    """Two 1 kg grips pushed apart by the operator: the coupling brings them back."""
    p_l, p_r = P_L.copy(), P_R + np.array([0.05, -0.03, 0.02])
    v_l, v_r = np.zeros(3), np.zeros(3)
    dt = 0.001
    for _ in range(3000):
        left, right = _wrenches(p_r, R_R, np.r_[v_l, 0, 0, 0], np.r_[v_r, 0, 0, 0], p_l)
        v_l, v_r = v_l + dt * left[:3], v_r + dt * right[:3]
        p_l, p_r = p_l + dt * v_l, p_r + dt * v_r
    assert np.linalg.norm((p_r - p_l) - (P_R - P_L)) < 1e-3
    assert np.allclose(
        0.5 * (p_l + p_r), 0.5 * (P_L + P_R + np.array([0.05, -0.03, 0.02])), atol=1e-9
    )


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_input_is_rejected(bad):
    with pytest.raises(InputRejected, match="right_position_m"):
        _wrenches(P_R + np.array([bad, 0.0, 0.0]))
    with pytest.raises(InputRejected, match="left_twist"):
        _wrenches(t_l=np.array([bad, 0, 0, 0, 0, 0]))


def test_negative_gain_is_a_config_error():
    with pytest.raises(ConfigError):
        DualArmCouplingConfig(stiffness_npm=-1.0)
