"""Every robot description in config/robots/ loads; the Unitree G1 stands, balances and solves."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial import ConvexHull

from tablis_teleop.core.kinematics.robot_model import (
    FEET,
    FRAME_KEYS,
    ROBOT_CONFIG_DIR,
    RobotModel,
    load_robot,
)
from tablis_teleop.core.kinematics.whole_body_ik import (
    FrameTarget,
    IkResult,
    IkTargets,
    WholeBodyIK,
    targets_from_posture,
)

ROBOT_YAMLS = sorted(ROBOT_CONFIG_DIR.glob("*.yaml"))


def test_the_robot_directory_holds_the_known_robots() -> None:
    # Guards the parametrization below against an empty or moved directory.
    assert {"talos", "romeo", "g1"} <= {p.stem for p in ROBOT_YAMLS}


@pytest.mark.parametrize("yaml_path", ROBOT_YAMLS, ids=lambda p: p.stem)
def test_every_robot_description_loads_and_stands(yaml_path: Path) -> None:
    robot = load_robot(yaml_path)
    assert robot.config.name == yaml_path.stem
    assert set(robot.frame_ids) == set(FRAME_KEYS)
    q0 = robot.q_initial
    assert np.all(q0[7:] >= robot.joint_lower_rad) and np.all(q0[7:] <= robot.joint_upper_rad)
    assert np.all(np.isfinite(robot.v_avg_tangent)) and np.all(robot.v_avg_tangent > 0.0)
    assert robot.mass_kg > 0.0
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q0)
    soles = [data.oMf[robot.frame_ids[f]].translation for f in FEET]
    np.testing.assert_allclose(0.5 * (soles[0] + soles[1]), 0.0, atol=1e-12)
    for foot in FEET:
        assert robot.sole_polygons_m[foot].shape[1] == 2


# ----------------------------------------------------------------------- Unitree G1


@pytest.fixture(scope="module")
def g1() -> RobotModel:
    return load_robot("g1")


@pytest.fixture(scope="module")
def g1_ik(g1: RobotModel) -> WholeBodyIK:
    return WholeBodyIK(g1)


def _placements(robot: RobotModel, q: np.ndarray) -> dict[str, pin.SE3]:
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return {key: data.oMf[robot.frame_ids[key]].copy() for key in FRAME_KEYS}


def _within_limits(robot: RobotModel, q: np.ndarray) -> bool:
    return bool(np.all(q[7:] >= robot.joint_lower_rad) and np.all(q[7:] <= robot.joint_upper_rad))


def test_g1_is_the_29_dof_model_of_30_to_40_kg(g1: RobotModel) -> None:
    assert g1.urdf_path.name == "g1_29dof_rev_1_0.urdf"
    assert g1.n_joints == 29 and not g1.locked_joint_values_rad
    full = pin.buildModelFromUrdf(str(g1.urdf_path), pin.JointModelFreeFlyer())
    assert g1.mass_kg == pytest.approx(pin.computeTotalMass(full))
    assert 30.0 < g1.mass_kg < 40.0


def test_g1_soles_are_level_on_the_floor_and_apart(g1: RobotModel) -> None:
    poses = _placements(g1, g1.q_initial)
    left, right = poses["left_foot"], poses["right_foot"]
    for sole in (left, right):
        assert sole.translation[2] == pytest.approx(0.0, abs=1e-12)
        np.testing.assert_allclose(sole.rotation, np.eye(3), atol=1e-9)
    assert left.translation[1] - right.translation[1] > 0.2  # ankles 0.237 m apart
    assert left.translation[0] == pytest.approx(right.translation[0], abs=1e-12)
    # The sole frames are the extra frames 0.035 m below the ankle-roll links.
    model = g1.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, g1.q_initial)
    ankle = data.oMf[model.getFrameId("left_ankle_roll_link")]
    np.testing.assert_allclose(ankle.translation - left.translation, [0.0, 0.0, 0.035], atol=1e-12)


def test_g1_stands_with_bent_knees_and_the_base_above_the_feet(g1: RobotModel) -> None:
    for knee in ("left_knee_joint", "right_knee_joint"):
        i = g1.joint_index(knee)
        assert g1.q_initial[7 + i] >= 0.5
        assert g1.joint_lower_rad[i] == pytest.approx(0.1)
    base = _placements(g1, g1.q_initial)["base"].translation
    assert 0.7 < base[2] < 0.8  # pelvis height of a 1.32 m robot


def test_g1_com_is_above_the_support_polygon(g1: RobotModel) -> None:
    poses = _placements(g1, g1.q_initial)
    corners = [
        (poses[foot].act(np.array([x, y, 0.0])))[:2]
        for foot in FEET
        for x, y in g1.sole_polygons_m[foot]
    ]
    hull = ConvexHull(np.asarray(corners))
    com = pin.centerOfMass(g1.model, g1.model.createData(), g1.q_initial)
    # Signed distance to each edge (hull.equations: outward normal, offset): > 5 cm inside.
    distances = hull.equations[:, :2] @ com[:2] + hull.equations[:, 2]
    assert np.max(distances) < -0.05
    assert com[2] > 0.6


def _solve(
    ik: WholeBodyIK, q: np.ndarray, targets: IkTargets, n: int
) -> tuple[IkResult, list[IkResult]]:
    history = [ik.solve(q, targets, 0)]
    for _ in range(n):
        history.append(ik.solve(history[-1].q, targets, 1))
        if history[-1].converged:
            break
    return history[-1], history


@pytest.mark.parametrize(
    ("hand_offset_m", "com_offset_m"),
    [
        ((0.05, 0.0, 0.0), (0.0, 0.0, 0.0)),
        ((0.0, 0.0, 0.0), (0.0, 0.0, -0.02)),
        ((0.05, 0.0, 0.0), (0.0, 0.0, -0.02)),
    ],
    ids=["hand_5cm_forward", "com_2cm_down", "both"],
)
def test_g1_ik_reaches_hand_and_com_targets_without_moving_the_feet(
    g1: RobotModel,
    g1_ik: WholeBodyIK,
    hand_offset_m: tuple[float, ...],
    com_offset_m: tuple[float, ...],
) -> None:
    initial = targets_from_posture(g1, g1.q_initial)
    hand = FrameTarget(
        initial.right_hand.position_m + np.asarray(hand_offset_m), initial.right_hand.rotation
    )
    com = initial.com_position_m + np.asarray(com_offset_m)
    targets = dataclasses.replace(initial, right_hand=hand, com_position_m=com)
    result, history = _solve(g1_ik, g1.q_initial, targets, 40)
    assert result.converged and len(history) <= 21
    tolerance = g1_ik.config.position_tolerance_m
    assert result.residuals["right_hand"].position_m < tolerance
    assert result.residuals["com"].position_m < tolerance
    start, end = _placements(g1, g1.q_initial), _placements(g1, result.q)
    for foot in FEET:
        moved = np.linalg.norm(end[foot].translation - start[foot].translation)
        assert moved < tolerance
        turned = np.linalg.norm(pin.log3(end[foot].rotation @ start[foot].rotation.T))
        assert turned < g1_ik.config.rotation_tolerance_rad
    assert all(_within_limits(g1, r.q) for r in history)


def test_g1_joint_limits_hold_for_unreachable_targets(g1: RobotModel, g1_ik: WholeBodyIK) -> None:
    initial = targets_from_posture(g1, g1.q_initial)
    far = {
        key: FrameTarget(getattr(initial, key).position_m + shift, pin.exp3(np.array(spin)))
        for key, shift, spin in (
            ("left_hand", np.array([0.6, 0.4, 0.5]), (1.5, 0.0, 0.0)),
            ("right_hand", np.array([-0.3, -0.6, -0.6]), (0.0, -1.5, 1.0)),
        )
    }
    targets = dataclasses.replace(
        initial,
        com_position_m=initial.com_position_m + np.array([0.0, 0.0, 0.3]),  # beyond leg length
        head=FrameTarget(None, pin.exp3(np.array([0.0, 1.2, 2.0]))),
        **far,
    )
    # Damped near the limits, and without that damping (only the clip and the
    # re-solve hold the limits): the COM target stretches the knees onto 0.1 rad.
    undamped = WholeBodyIK(g1, dataclasses.replace(g1_ik.config, joint_limit_weighting=False))
    knees = 7 + np.array([g1.joint_index(n) for n in ("left_knee_joint", "right_knee_joint")])
    for ik in (g1_ik, undamped):
        q, hit = g1.q_initial.copy(), 0
        for _ in range(60):
            result = ik.solve(q, targets, 1)
            q = result.q
            assert np.all(np.isfinite(q)) and _within_limits(g1, q)
            hit = max(hit, result.joints_at_limit)
        assert np.all(q[knees] >= 0.1)  # never stretched
    assert hit > 0 and np.allclose(q[knees], 0.1)
