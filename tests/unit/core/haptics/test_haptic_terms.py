"""Each Eq 5.1 term on its own: PD law, clipping, direction, zero where it should be zero."""

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tablis_teleop.core.haptics import terms


def test_gravity_compensation_scales_and_clips():
    g = np.array([10.0, -50.0, 200.0])
    limit = np.array([100.0, 100.0, 100.0])
    assert np.allclose(terms.gravity_compensation_torque(g, 0.9, limit), [9.0, -45.0, 100.0])


def test_joint_limit_torque_only_inside_the_margin_and_pushing_away():
    lower, upper = np.array([-1.0]), np.array([1.0])
    k, d, cap = np.array([100.0]), np.array([5.0]), np.array([8.0])

    def tau(q, v=0.0):
        q, v = np.array([q]), np.array([v])
        return terms.joint_limit_torque(q, v, lower, upper, 0.1, k, d, cap)[0]

    assert tau(0.0) == 0.0 and tau(0.89) == 0.0
    assert tau(0.95) == pytest.approx(-5.0)  # 100 N m/rad x 0.05 rad, pushing down
    assert tau(-0.95) == pytest.approx(5.0)
    assert tau(0.95, v=+0.4) == pytest.approx(-7.0)  # damping against motion into the limit
    assert tau(0.95, v=-0.4) == pytest.approx(-5.0)  # ... but not against leaving it
    assert tau(1.5) == pytest.approx(-8.0)  # clipped


def test_reference_pose_torque_is_a_clipped_pd():
    out = terms.reference_pose_torque(np.array([0.0, 0.0]), np.array([0.0, 1.0]),
                                      np.array([0.5, 0.0]), np.array([2.0, 2.0]),
                                      np.array([0.5, 0.5]), np.array([0.8, 10.0]))  # fmt: skip
    assert np.allclose(out, [0.8, -0.5])


def test_floor_is_a_unilateral_pd():
    f = terms.floor_reaction_force
    assert f(0.01, -0.5, 5000.0, 100.0, 800.0) == 0.0  # above the floor
    assert f(-0.01, 0.0, 5000.0, 100.0, 800.0) == pytest.approx(50.0)
    assert f(-0.01, -0.1, 5000.0, 100.0, 800.0) == pytest.approx(60.0)  # sinking: damped
    assert f(-0.001, 1.0, 5000.0, 100.0, 800.0) == 0.0  # leaving fast: never pulls
    assert f(-1.0, 0.0, 5000.0, 100.0, 800.0) == 800.0


def test_feet_avoidance_equal_opposite_and_capped():
    left, right = terms.foot_avoidance_forces(np.array([0.0, 0.1, 0.0]), np.array([0.0, -0.1, 0.0]),
                                              0.3, 1000.0, 50.0)  # fmt: skip
    assert np.allclose(left, [0.0, 50.0, 0.0])  # 1000 N/m x 0.1 m = 100 N, capped at 50
    assert np.allclose(left, -right)
    l2, r2 = terms.foot_avoidance_forces(np.array([0.0, 0.16, 0.0]), np.array([0.0, -0.16, 0.0]),
                                         0.3, 1000.0, 50.0)  # fmt: skip
    assert np.allclose(l2, 0.0) and np.allclose(r2, 0.0)
    l3, _ = terms.foot_avoidance_forces(np.array([0.02, 0.0, 0.3]), np.array([0.0, 0.0, 0.0]),
                                        0.3, 1000.0, 50.0)  # fmt: skip
    assert l3[0] > 0.0 and l3[2] == 0.0  # horizontal only, along the line between the soles


def test_foot_horizontal_torque_levels_the_sole_and_leaves_yaw_free():
    tilted = pin.exp3(np.array([0.0, 0.1, 0.0]))  # pitched 0.1 rad
    tau = terms.foot_horizontal_torque(tilted, np.zeros(3), 300.0, 30.0, 100.0)
    assert np.allclose(tau, [0.0, -30.0, 0.0], atol=1e-9)
    yawed = pin.exp3(np.array([0.0, 0.0, 0.7]))
    assert np.allclose(terms.foot_horizontal_torque(yawed, np.array([0, 0, 3.0]), 300, 30, 100), 0)
    damped = terms.foot_horizontal_torque(np.eye(3), np.array([1.0, 0.0, 0.0]), 300.0, 30.0, 100.0)
    assert np.allclose(damped, [-30.0, 0.0, 0.0])
    assert np.linalg.norm(terms.foot_horizontal_torque(pin.exp3(np.array([1.0, 0, 0])), np.zeros(3),
                                                       300.0, 30.0, 20.0)) == pytest.approx(20.0)  # fmt: skip


LOCK_OFFSET = np.array([0.1, 0.34])
LOCK_GAINS = (2000.0, 100.0, 150.0)  # stiffness (N/m), damping (N s/m), largest force (N)
point = st.tuples(st.floats(-2.0, 2.0), st.floats(-2.0, 2.0), st.floats(-2.0, 2.0)).map(np.array)
speed = st.tuples(st.floats(-5.0, 5.0), st.floats(-5.0, 5.0), st.floats(-5.0, 5.0)).map(np.array)


def _lock(left_m, right_m, left_mps, right_mps, offset_m=LOCK_OFFSET):
    return terms.foot_lock_forces(left_m, right_m, left_mps, right_mps, offset_m, *LOCK_GAINS)


@given(point, point, speed, speed, point, speed)
def test_foot_lock_force_is_the_clipped_pd_of_the_feet_relative_motion(
    pl, pr, vl, vr, shift, drift
):
    """Two different feet (positions, heights, velocities): the lock acts on their difference."""
    left, right = _lock(pl, pr, vl, vr)
    # Thesis 5.5 item 8, by hand: a PD on the horizontal offset left - right and its rate,
    # clipped in norm to the largest force; the left foot gets it, the right the reaction.
    stiffness, damping, max_force = LOCK_GAINS
    pd = -stiffness * ((pl[:2] - pr[:2]) - LOCK_OFFSET) - damping * (vl[:2] - vr[:2])
    norm = float(np.linalg.norm(pd))
    expected = pd if norm <= max_force else pd * (max_force / norm)
    assert np.allclose(left, [*expected, 0.0], rtol=1e-9, atol=1e-9)
    assert np.allclose(right, [*-expected, 0.0], rtol=1e-9, atol=1e-9)
    # Both feet sliding together over the virtual floor (the same shift and velocity, any
    # height) change nothing: the lock holds their relative position, not where they are.
    moved = _lock(pl + shift, pr + shift, vl + drift, vr + drift)
    assert np.allclose(moved, (left, right), rtol=1e-9, atol=1e-6)
    # The feet named the other way round (offset right - left): the forces swap.
    swapped_right, swapped_left = _lock(pr, pl, vr, vl, -LOCK_OFFSET)
    assert np.allclose(swapped_left, left, atol=1e-9)
    assert np.allclose(swapped_right, right, atol=1e-9)


def test_foot_lock_holds_the_offset():
    left, _ = terms.foot_lock_forces(np.array([0.12, 0.17, 0]), np.array([0.0, -0.17, 0]),
                                     np.zeros(3), np.zeros(3), np.array([0.1, 0.34]), 2000.0,
                                     100.0, 150.0)  # fmt: skip
    assert np.allclose(left, [-40.0, 0.0, 0.0])


def test_workspace_wall_zero_inside_push_back_outside_capped():
    lo, hi = np.array([-0.5, -0.5, 0.0]), np.array([0.5, 0.5, 1.0])
    wall = terms.workspace_wall_force
    assert np.allclose(wall(np.array([0.1, 0.2, 0.5]), np.ones(3), lo, hi, 1000.0, 50.0, 100.0), 0)
    f = wall(np.array([0.55, 0.0, 0.5]), np.array([0.2, 0.0, 0.0]), lo, hi, 1000.0, 50.0, 100.0)
    assert np.allclose(f, [-60.0, 0.0, 0.0])
    f = wall(np.array([0.55, 0.0, 0.5]), np.array([-0.2, 0.0, 0.0]), lo, hi, 1000.0, 50.0, 100.0)
    assert np.allclose(f, [-50.0, 0.0, 0.0])  # moving back in: no damping
    far = wall(np.array([2.0, -2.0, -1.0]), np.zeros(3), lo, hi, 1000.0, 50.0, 100.0)
    assert np.linalg.norm(far) == pytest.approx(100.0)
    assert far[0] < 0 and far[1] > 0 and far[2] > 0


def test_clip_torque_never_passes_non_finite_values():
    limit = np.array([1.0, 2.0, 3.0, 4.0])
    out = terms.clip_torque(np.array([np.nan, np.inf, -np.inf, -9.0]), limit)
    assert np.array_equal(out, [0.0, 0.0, 0.0, -4.0])
