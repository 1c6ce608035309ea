"""Foot wrench distribution, polygon helpers and the damping-control step."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tablis_teleop.core.stabilizer.compliance import (
    clamp_to_polygon,
    damping_step,
    desired_ankle_moment,
    distribute_zmp,
    inset_polygon,
)

SQUARE = np.array([[-0.1, -0.05], [0.1, -0.05], [0.1, 0.05], [-0.1, 0.05]])


def test_inset_moves_every_edge_inward():
    inner = inset_polygon(SQUARE, 0.01)
    np.testing.assert_allclose(inner, [[-0.09, -0.04], [0.09, -0.04], [0.09, 0.04], [-0.09, 0.04]])


def test_inset_beyond_the_inradius_collapses_to_the_centroid():
    np.testing.assert_allclose(inset_polygon(SQUARE, 0.2), [[0.0, 0.0]])


@pytest.mark.parametrize(
    ("point", "expected"),
    [
        ((0.0, 0.0), (0.0, 0.0)),
        ((0.3, 0.0), (0.1, 0.0)),
        ((0.3, 0.3), (0.1, 0.05)),
        ((-0.05, -0.2), (-0.05, -0.05)),
    ],
)
def test_clamp_to_polygon(point, expected):
    np.testing.assert_allclose(clamp_to_polygon(np.array(point), SQUARE), expected, atol=1e-12)


def test_clamp_to_a_segment_and_a_point():
    segment = np.array([[0.0, 0.0], [1.0, 0.0]])
    np.testing.assert_allclose(clamp_to_polygon(np.array([0.5, 2.0]), segment), [0.5, 0.0])
    np.testing.assert_allclose(
        clamp_to_polygon(np.array([3.0, 3.0]), np.array([[1.0, 2.0]])), [1.0, 2.0]
    )


def test_distribution_splits_load_along_the_feet_and_keeps_the_total():
    left, right = np.array([0.0, 0.1]), np.array([0.0, -0.1])
    left_poly, right_poly = SQUARE + left, SQUARE + right
    lt, rt, alpha = distribute_zmp(
        np.array([0.02, 0.05]), 800.0, left, right, left_poly, right_poly
    )
    assert alpha == pytest.approx(0.75)
    assert lt.normal_force_n + rt.normal_force_n == pytest.approx(800.0)
    # The weighted centres of pressure reproduce the desired ZMP.
    zmp = (lt.normal_force_n * lt.cop_world_m + rt.normal_force_n * rt.cop_world_m) / 800.0
    np.testing.assert_allclose(zmp, [0.02, 0.05], atol=1e-12)


def test_single_support_carries_everything_inside_its_sole():
    left = np.array([0.0, 0.1])
    lt, rt, alpha = distribute_zmp(np.array([0.5, 0.1]), 800.0, left, None, SQUARE + left, None)
    assert rt is None and alpha == 1.0 and lt.normal_force_n == 800.0
    np.testing.assert_allclose(lt.cop_world_m, [0.1, 0.1])


def test_desired_moment_signs():
    # A centre of pressure forward (+x) and left (+y) of the sole origin.
    np.testing.assert_allclose(desired_ankle_moment([0.05, 0.02], 400.0), [8.0, -20.0])


def test_damping_step_yields_relaxes_and_saturates():
    dt = 0.002
    up = damping_step(0.0, 10.0, 50.0, math.inf, 1.0, dt)
    assert up == pytest.approx(10.0 / 50.0 * dt)
    relaxed = damping_step(0.1, 0.0, 50.0, 0.5, 1.0, dt)
    assert relaxed == pytest.approx(0.1 * math.exp(-dt / 0.5))
    assert damping_step(0.0, 1e9, 1.0, 1.0, 0.05, dt) == pytest.approx(0.05)
    np.testing.assert_allclose(
        damping_step(np.zeros(2), [-1e9, 1e9], 1.0, 1.0, 0.05, dt), [-0.05, 0.05]
    )
