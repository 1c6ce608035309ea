"""Wrench arithmetic: point forces → sensor wrench, foot wrenches → ZMP, local CoP."""

from __future__ import annotations

import numpy as np
import pytest

from tablis_teleop.core.stabilizer.wrench import (
    cop_local,
    wrench_from_point_forces,
    zmp_from_wrenches,
)


def test_point_forces_sum_and_moment_about_the_origin():
    points = np.array([[0.1, 0.0, 0.0], [-0.1, 0.0, 0.0]])
    forces = np.array([[0.0, 0.0, 300.0], [0.0, 0.0, 100.0]])
    force, torque = wrench_from_point_forces(points, forces, np.zeros(3))
    np.testing.assert_allclose(force, [0.0, 0.0, 400.0])
    # τ_y = Σ (z f_x − x f_z) = −(0.1·300 − 0.1·100) = −20 N m
    np.testing.assert_allclose(torque, [0.0, -20.0, 0.0], atol=1e-12)


def test_no_points_is_a_zero_wrench():
    force, torque = wrench_from_point_forces(np.zeros((0, 3)), np.zeros((0, 3)), np.ones(3))
    assert not force.any() and not torque.any()


def test_zmp_of_point_loads_is_their_centre_of_pressure():
    rng = np.random.default_rng(0)
    points = np.column_stack([rng.uniform(-0.2, 0.2, (8, 2)), np.zeros(8)])
    normal = rng.uniform(10.0, 200.0, 8)
    forces = np.column_stack([rng.uniform(-5, 5, (8, 2)), normal])
    origins = np.array([[0.0, 0.1, 0.0], [0.0, -0.1, 0.0]])
    wrenches = [
        wrench_from_point_forces(points[:4], forces[:4], origins[0]),
        wrench_from_point_forces(points[4:], forces[4:], origins[1]),
    ]
    zmp, valid = zmp_from_wrenches(origins, [w[0] for w in wrenches], [w[1] for w in wrenches])
    assert valid
    expected = (points[:, :2] * normal[:, None]).sum(axis=0) / normal.sum()
    np.testing.assert_allclose(zmp[:2], expected, atol=1e-12)
    assert zmp[2] == pytest.approx(0.0)


def test_zmp_is_invalid_without_load():
    zmp, valid = zmp_from_wrenches(np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)), 20.0)
    assert not valid and not zmp.any()
    zmp, valid = zmp_from_wrenches(
        np.zeros((2, 3)), [[0, 0, 5.0], [0, 0, 5.0]], np.zeros((2, 3)), 20.0
    )
    assert not valid


def test_zmp_on_a_raised_floor_uses_the_sole_height():
    origin = np.array([[0.3, 0.0, 0.07]])
    force = np.array([[10.0, 0.0, 500.0]])
    zmp, valid = zmp_from_wrenches(origin, force, np.zeros((1, 3)))
    assert valid
    np.testing.assert_allclose(zmp, [0.3, 0.0, 0.07], atol=1e-12)


def test_local_cop_from_sole_moments():
    np.testing.assert_allclose(cop_local([0, 0, 400.0], [8.0, -20.0, 0.0]), [0.05, 0.02])
