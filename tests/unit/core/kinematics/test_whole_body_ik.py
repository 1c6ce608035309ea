"""Whole-body LM IK: Jacobians, convergence, unreachable and singular targets, limits, priorities."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import least_squares

from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.kinematics.robot_model import (
    RobotModel,
    RowsConfig,
    load_robot,
    replace_config,
)
from tablis_teleop.core.kinematics.whole_body_ik import (
    FrameTarget,
    IkConfig,
    IkResult,
    IkTargets,
    WholeBodyIK,
    ik_targets_from_whole_body_targets,
    quaternion_xyzw_from_rotation,
    targets_from_posture,
)
from tablis_teleop.core.types import Pose, WholeBodyTargets

MM = 1e-3
HALF_DEGREE = math.radians(0.5)


@pytest.fixture(scope="module")
def ik(talos: RobotModel) -> WholeBodyIK:
    return WholeBodyIK(talos)


def _perturbed_posture(
    robot: RobotModel, rng: np.random.Generator, spread_rad: float
) -> np.ndarray:
    """Random in-limit posture near the initial one, base moved a little."""
    q = robot.random_configuration(rng, spread_rad=spread_rad)
    base = np.concatenate([rng.uniform(-0.05, 0.05, 3), rng.uniform(-0.1, 0.1, 3)])
    return pin.integrate(robot.model, q, np.concatenate([base, np.zeros(robot.n_joints)]))


def _iterate(
    ik: WholeBodyIK, q: np.ndarray, targets: IkTargets, n: int
) -> tuple[IkResult, list[IkResult]]:
    history = []
    result = ik.solve(q, targets, 0)
    for _ in range(n):
        result = ik.solve(result.q, targets, 1)
        history.append(result)
        if result.converged:
            break
    return result, history


def _within_limits(robot: RobotModel, q: np.ndarray) -> bool:
    return bool(np.all(q[7:] >= robot.joint_lower_rad) and np.all(q[7:] <= robot.joint_upper_rad))


def _worst(result: IkResult) -> tuple[float, float]:
    tasks = [r for k, r in result.residuals.items() if k != "joint_reference"]
    return max(r.position_m for r in tasks), max(r.rotation_rad for r in tasks)


# ----------------------------------------------------------------------- Jacobians


@pytest.mark.parametrize("seed", [0, 1])
def test_stacked_jacobian_matches_finite_differences(
    talos: RobotModel, ik: WholeBodyIK, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    q = _perturbed_posture(talos, rng, 0.4)
    t = targets_from_posture(talos, q)
    t = dataclasses.replace(t, joint_reference_rad=q[7 + talos.joint_reference_indices])
    err, _, jac = ik.error_and_jacobian(q, t)
    np.testing.assert_allclose(err, 0.0, atol=1e-12)
    eps = 1e-6
    fd = np.empty_like(jac)
    for i in range(talos.nv):
        step = np.zeros(talos.nv)
        step[i] = eps
        plus, _, _ = ik.error_and_jacobian(pin.integrate(talos.model, q, step), t)
        minus, _, _ = ik.error_and_jacobian(pin.integrate(talos.model, q, -step), t)
        fd[:, i] = -(plus - minus) / (2.0 * eps)  # Δp = p_ref − p: its derivative is −J
    np.testing.assert_allclose(jac, fd, atol=1e-7)


def test_pinocchio_frame_and_com_jacobians_match_finite_differences(talos: RobotModel) -> None:
    model, data = talos.model, talos.model.createData()
    q = _perturbed_posture(talos, np.random.default_rng(3), 0.4)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    fid = talos.frame_ids["right_hand"]
    j_world = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED).copy()
    j_com = pin.jacobianCenterOfMass(model, data, False).copy()
    placement0 = data.oMf[fid].copy()
    eps = 1e-6
    for i in range(talos.nv):
        step = np.zeros(talos.nv)
        step[i] = eps
        qp = pin.integrate(model, q, step)
        pin.framesForwardKinematics(model, data, qp)
        placement = data.oMf[fid]
        dp = (placement.translation - placement0.translation) / eps
        dw = pin.log3(placement.rotation @ placement0.rotation.T) / eps  # world angular velocity
        dcom = (pin.centerOfMass(model, data, qp) - pin.centerOfMass(model, data, q)) / eps
        np.testing.assert_allclose(j_world[:3, i], dp, atol=1e-5)
        np.testing.assert_allclose(j_world[3:, i], dw, atol=1e-5)
        np.testing.assert_allclose(j_com[:, i], dcom, atol=1e-5)


# ----------------------------------------------------------------------- convergence


@pytest.mark.parametrize("seed", range(6))
def test_reachable_random_targets_converge(talos: RobotModel, ik: WholeBodyIK, seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    target_q = _perturbed_posture(talos, rng, 0.3)
    targets = targets_from_posture(talos, target_q)
    result, history = _iterate(ik, talos.q_initial, targets, 40)
    position, rotation = _worst(result)
    assert position < MM and rotation < HALF_DEGREE
    assert result.converged
    assert len(history) <= 20
    assert all(_within_limits(talos, r.q) for r in history)


def test_several_iterations_per_call_equal_repeated_single_iterations(
    talos: RobotModel, ik: WholeBodyIK
) -> None:
    targets = targets_from_posture(talos, _perturbed_posture(talos, np.random.default_rng(7), 0.2))
    once = ik.solve(talos.q_initial, targets, 3)
    q = talos.q_initial
    for _ in range(3):
        q = ik.solve(q, targets, 1).q
    np.testing.assert_allclose(once.q, q, atol=1e-12)
    assert once.iterations == 3


def test_zero_iterations_only_evaluates(talos: RobotModel, ik: WholeBodyIK) -> None:
    targets = targets_from_posture(talos, talos.q_initial)
    result = ik.solve(talos.q_initial, targets, 0)
    np.testing.assert_array_equal(result.q, talos.q_initial)
    assert result.iterations == 0 and result.converged
    assert set(result.residuals) == {*ik.constraint_names}


def test_converged_input_is_returned_without_a_step(talos: RobotModel) -> None:
    ik = WholeBodyIK(talos, IkConfig(stop_when_converged=True))
    targets = targets_from_posture(talos, talos.q_initial)
    result = ik.solve(talos.q_initial, targets, 5)
    assert result.iterations == 0
    np.testing.assert_allclose(result.q, talos.q_initial, atol=1e-15)


# ----------------------------------------------------------------------- robustness


def test_unreachable_target_gives_bounded_steps_and_the_weighted_nearest_posture(
    talos: RobotModel, ik: WholeBodyIK
) -> None:
    initial = targets_from_posture(talos, talos.q_initial)
    far = FrameTarget(
        initial.right_hand.position_m + np.array([1.5, -1.0, 0.5]), initial.right_hand.rotation
    )
    targets = dataclasses.replace(initial, right_hand=far)
    q = talos.q_initial.copy()
    errors = []
    for _ in range(300):
        previous = q
        result = ik.solve(q, targets, 1)
        q = result.q
        step = pin.difference(talos.model, previous, q)
        assert np.all(np.isfinite(q))
        assert np.max(np.abs(step[3:])) <= ik.config.max_joint_step_rad + 1e-12
        assert np.linalg.norm(step[:3]) <= ik.config.max_base_step_m + 1e-12
        assert _within_limits(talos, q)
        errors.append(result.weighted_error)
    assert not result.converged
    assert errors[-1] < errors[0]
    # Feet and COM (high weight) stay put while the hand reaches as far as it can.
    assert result.residuals["left_foot"].position_m < 2 * MM
    assert result.residuals["right_foot"].position_m < 2 * MM
    assert result.residuals["com"].position_m < 5 * MM

    # A bounded least-squares solver from the same start finds no better posture.
    err0, w, _ = ik.error_and_jacobian(q, targets)
    sqrt_w = np.sqrt(w)

    def residual(x: np.ndarray) -> np.ndarray:
        err, _, _ = ik.error_and_jacobian(pin.integrate(talos.model, q, x), targets)
        return sqrt_w * err

    lower = np.concatenate([np.full(6, -np.inf), talos.joint_lower_rad - q[7:]])
    upper = np.concatenate([np.full(6, np.inf), talos.joint_upper_rad - q[7:]])
    reference = least_squares(residual, np.zeros(talos.nv), bounds=(lower, upper), max_nfev=30)
    assert float(err0 @ (w * err0)) <= 1.02 * 2.0 * reference.cost


def test_stretched_leg_singularity_does_not_blow_up(talos: RobotModel) -> None:
    # Knee limits down to 0 so the legs can reach the stretched singularity.
    robot = replace_config(talos, joint_limits_rad={}, joint_limit_margin_rad=0.0)
    ik = WholeBodyIK(robot)
    initial = targets_from_posture(robot, robot.q_initial)
    high_com = initial.com_position_m + np.array([0.0, 0.0, 0.4])  # beyond leg length
    targets = dataclasses.replace(initial, com_position_m=high_com)
    q = robot.q_initial.copy()
    knees = [7 + robot.joint_index(n) for n in ("leg_left_4_joint", "leg_right_4_joint")]
    for _ in range(300):
        previous = q
        q = ik.solve(q, targets, 1).q
        step = pin.difference(robot.model, previous, q)
        assert np.all(np.isfinite(q))
        assert np.max(np.abs(step[6:])) <= ik.config.max_joint_step_rad + 1e-12
        assert _within_limits(robot, q)
    # The legs approach the stretched posture (slowly: the damping grows with the
    # unreachable error) and the COM rises as far as the legs allow.
    assert np.all(q[knees] < 0.1)
    com = pin.centerOfMass(robot.model, robot.model.createData(), q)
    assert com[2] > initial.com_position_m[2] + 0.05
    # Coming back down from (near) the singularity works.
    result, _ = _iterate(ik, q, initial, 200)
    assert _worst(result)[0] < MM


def test_stretched_arm_singularity_does_not_blow_up(talos: RobotModel) -> None:
    # Position-only hand rows so that the nearest posture is the straight arm.
    c = talos.config.constraints
    robot = replace_config(
        talos, constraints=dataclasses.replace(c, right_hand=RowsConfig(("x", "y", "z"), (1.0,)))
    )
    ik = WholeBodyIK(robot)
    initial = targets_from_posture(robot, robot.q_initial)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q_initial)
    shoulder = data.oMf[robot.model.getFrameId("arm_right_1_link")].translation
    target = FrameTarget(shoulder + np.array([1.5, 0.0, 0.0]), initial.right_hand.rotation)
    targets = dataclasses.replace(initial, right_hand=target)
    q = robot.q_initial.copy()
    for _ in range(300):
        previous = q
        result = ik.solve(q, targets, 1)
        q = result.q
        step = pin.difference(robot.model, previous, q)
        assert np.all(np.isfinite(q)) and np.max(np.abs(step[3:])) <= 0.2 + 1e-12
        assert _within_limits(robot, q)
    elbow = robot.joint_index("arm_right_4_joint")
    assert q[7 + elbow] > -0.3  # (nearly) straight; the limit is -0.02 rad
    assert result.residuals["com"].position_m < 2 * MM  # balance kept while reaching


def test_joint_limits_are_never_exceeded(talos: RobotModel, ik: WholeBodyIK) -> None:
    rng = np.random.default_rng(11)
    initial = targets_from_posture(talos, talos.q_initial)
    for _ in range(3):
        shift = rng.uniform(-0.8, 0.8, (4, 3))
        spin = [pin.exp3(rng.uniform(-2.0, 2.0, 3)) for _ in range(4)]
        targets = IkTargets(
            com_position_m=initial.com_position_m + rng.uniform(-0.2, 0.2, 3),
            left_foot=FrameTarget(initial.left_foot.position_m + 0.3 * shift[0], spin[0]),
            right_foot=FrameTarget(initial.right_foot.position_m + 0.3 * shift[1], spin[1]),
            left_hand=FrameTarget(initial.left_hand.position_m + shift[2], spin[2]),
            right_hand=FrameTarget(initial.right_hand.position_m + shift[3], spin[3]),
            head=FrameTarget(None, pin.exp3(rng.uniform(-1.5, 1.5, 3))),
            base=FrameTarget(None, pin.exp3(rng.uniform(-1.0, 1.0, 3))),
        )
        q = talos.q_initial.copy()
        for _ in range(60):
            result = ik.solve(q, targets, 1)
            q = result.q
            assert _within_limits(talos, q) and np.all(np.isfinite(q))
    # Without the damping near the limits, the clip and the re-solve must hold them.
    undamped = WholeBodyIK(talos, dataclasses.replace(ik.config, joint_limit_weighting=False))
    q, hit = talos.q_initial.copy(), 0
    for _ in range(60):
        result = undamped.solve(q, targets, 1)
        q = result.q
        assert _within_limits(talos, q) and np.all(np.isfinite(q))
        hit = max(hit, result.joints_at_limit)
    assert hit > 0  # the last random targets drive joints onto their limits


def test_high_weight_constraints_win_over_low_weight_ones(
    talos: RobotModel, ik: WholeBodyIK
) -> None:
    initial = targets_from_posture(talos, talos.q_initial)
    # Both hands 0.7 m forward and the head turned: reachable only by moving the COM.
    hands = {
        key: FrameTarget(
            getattr(initial, key).position_m + np.array([0.7, 0.0, 0.0]),
            getattr(initial, key).rotation,
        )
        for key in ("left_hand", "right_hand")
    }
    targets = dataclasses.replace(initial, **hands)
    result, _ = _iterate(ik, talos.q_initial, targets, 300)
    assert result.residuals["com"].position_m < 3 * MM
    assert result.residuals["left_foot"].position_m < MM
    assert result.residuals["right_foot"].position_m < MM
    assert result.residuals["left_hand"].position_m > 0.1

    # Swap the priorities: the COM gives way to the hands.
    c = talos.config.constraints
    heavy_hands = dataclasses.replace(c.left_hand, weights=(1e5, 1e5, 1e5, 1e3, 1e3, 1e3))
    light_com = dataclasses.replace(c.com, weights=(1.0,))
    swapped = replace_config(
        talos,
        constraints=dataclasses.replace(
            c, left_hand=heavy_hands, right_hand=heavy_hands, com=light_com
        ),
    )
    result2, _ = _iterate(WholeBodyIK(swapped), swapped.q_initial, targets, 300)
    assert result2.residuals["com"].position_m > 0.05
    assert (
        result2.residuals["left_hand"].position_m < 0.5 * result.residuals["left_hand"].position_m
    )


def test_none_targets_switch_constraints_off(talos: RobotModel, ik: WholeBodyIK) -> None:
    initial = targets_from_posture(talos, talos.q_initial)
    targets = dataclasses.replace(initial, left_hand=None, head=None)
    moved = dataclasses.replace(
        targets, com_position_m=initial.com_position_m + np.array([0.0, 0.0, -0.05])
    )
    result, _ = _iterate(ik, talos.q_initial, moved, 50)
    assert "left_hand" not in result.residuals and "head" not in result.residuals
    assert result.converged


# ----------------------------------------------------------------------- bad input


def _pose_targets(talos: RobotModel) -> dict[str, object]:
    t = targets_from_posture(talos, talos.q_initial)
    return {
        "com_position_m": t.com_position_m,
        "left_foot": (t.left_foot.position_m, quaternion_xyzw_from_rotation(t.left_foot.rotation)),
        "right_foot": (t.right_foot.position_m, t.right_foot.rotation),
        "left_hand": (t.left_hand.position_m, t.left_hand.rotation),
        "right_hand": (t.right_hand.position_m, t.right_hand.rotation),
        "head_rotation": t.head.rotation,
        "base_rotation": (0.0, 0.0, 0.0, 1.0),
    }


def test_targets_from_quaternions_solve(talos: RobotModel, ik: WholeBodyIK) -> None:
    targets = IkTargets.of(**_pose_targets(talos))  # type: ignore[arg-type]
    assert ik.solve(talos.q_initial, targets, 1).converged


@pytest.mark.parametrize(
    ("key", "value", "field"),
    [
        ("com_position_m", [0.0, math.nan, 0.8], "com_position_m"),
        ("left_hand", ([0.1, 0.4, math.inf], (0.0, 0.0, 0.0, 1.0)), "left_hand.position"),
        ("left_foot", ([0.0, 0.1, 0.0], (0.0, 0.0, 0.0, 1.1)), "left_foot.orientation"),
        ("right_foot", ([0.0, -0.1, 0.0], (0.0, math.nan, 0.0, 1.0)), "right_foot.orientation"),
        ("right_hand", ([0.1, -0.4, 0.8], np.diag([1.0, 1.0, 1.01])), "right_hand.orientation"),
        ("head_rotation", np.diag([1.0, 1.0, -1.0]), "head.orientation"),
        ("base_rotation", (0.0, 0.0, 0.0), "base.orientation"),
    ],
)
def test_bad_targets_are_rejected_naming_the_field(
    talos: RobotModel, ik: WholeBodyIK, key: str, value: object, field: str
) -> None:
    kwargs = _pose_targets(talos)
    kwargs[key] = value
    with pytest.raises(InputRejected) as info:
        targets = IkTargets.of(**kwargs)  # type: ignore[arg-type]
        ik.solve(talos.q_initial, targets)
    assert info.value.field == field


def test_bad_configuration_and_missing_positions_are_rejected(
    talos: RobotModel, ik: WholeBodyIK
) -> None:
    targets = targets_from_posture(talos, talos.q_initial)
    q = talos.q_initial.copy()
    q[10] = math.nan
    with pytest.raises(InputRejected, match="q"):
        ik.solve(q, targets)
    rotation_only = dataclasses.replace(targets, left_hand=FrameTarget(None, np.eye(3)))
    with pytest.raises(InputRejected) as info:
        ik.solve(talos.q_initial, rotation_only)
    assert info.value.field == "left_hand.position"
    with pytest.raises(InputRejected) as info:
        ik.solve(talos.q_initial, dataclasses.replace(targets, joint_reference_rad=np.zeros(3)))
    assert info.value.field == "joint_reference_rad"


def test_message_targets_map_to_ik_targets(talos: RobotModel, ik: WholeBodyIK) -> None:
    t = targets_from_posture(talos, talos.q_initial)

    def pose(target: FrameTarget, position: np.ndarray | None = None) -> Pose:
        p = target.position_m if position is None else position
        return Pose.of(p, quaternion_xyzw_from_rotation(target.rotation))

    message = WholeBodyTargets(
        stamp_ns=0,
        seq=0,
        com=pose(t.base, t.com_position_m),
        head=pose(t.head),
        left_hand=pose(t.left_hand),
        right_hand=pose(t.right_hand),
        left_foot=pose(t.left_foot),
        right_foot=pose(t.right_foot),
    )
    targets = ik_targets_from_whole_body_targets(message)
    np.testing.assert_allclose(targets.base.rotation, t.base.rotation, atol=1e-12)
    assert ik.solve(talos.q_initial, targets, 1).converged


# ----------------------------------------------------------------------- second robot


def test_second_humanoid_solves_through_the_same_code() -> None:
    romeo = load_robot("romeo")
    ik = WholeBodyIK(romeo, IkConfig())
    rng = np.random.default_rng(5)
    for _ in range(3):
        targets = targets_from_posture(romeo, _perturbed_posture(romeo, rng, 0.25))
        result, history = _iterate(ik, romeo.q_initial, targets, 40)
        position, rotation = _worst(result)
        assert position < MM and rotation < HALF_DEGREE
        assert all(_within_limits(romeo, r.q) for r in history)
