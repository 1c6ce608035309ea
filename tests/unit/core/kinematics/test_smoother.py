"""Per-cycle cubic-spline smoother (Eq 3.28–3.34): both regimes of Fig 3.8 and its guarantees."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest

from tablis_teleop.core.config import config_from_mapping
from tablis_teleop.core.errors import ConfigError, InputRejected
from tablis_teleop.core.kinematics.robot_model import RobotModel
from tablis_teleop.core.kinematics.smoother import (
    SmootherConfig,
    SplineSmoother,
    spline_duration,
    spline_step,
    whole_body_smoother,
)
from tablis_teleop.core.kinematics.whole_body_ik import (
    FrameTarget,
    WholeBodyIK,
    targets_from_posture,
)

DT = 0.002  # 500 Hz, the thesis' control period on JAXON


def _run(
    smoother: SplineSmoother, q_ref: np.ndarray, steps: int
) -> tuple[np.ndarray, np.ndarray, list[float]]:
    qs, qds, durations = [], [], []
    for _ in range(steps):
        state = smoother.step(q_ref, DT)
        qs.append(state.q)
        qds.append(state.qd)
        durations.append(state.duration_s)
    return np.array(qs), np.array(qds), durations


def test_coefficients_satisfy_the_boundary_conditions() -> None:
    rng = np.random.default_rng(0)
    delta, qd = rng.normal(size=5), rng.normal(size=5)
    qd_ref = rng.normal(size=5)
    t = 0.7
    # Evaluated at t = T the cubic lands on (q_ref, q̇_ref) (Eq 3.20–3.21).
    end, end_velocity = spline_step(delta, qd, t, t, qd_ref)
    np.testing.assert_allclose(end, delta, atol=1e-12)
    np.testing.assert_allclose(end_velocity, qd_ref, atol=1e-12)
    start, start_velocity = spline_step(delta, qd, t, 0.0, qd_ref)
    np.testing.assert_allclose(start, 0.0, atol=1e-15)
    np.testing.assert_allclose(start_velocity, qd, atol=1e-15)


def test_duration_is_the_slowest_joint_floored_at_dt() -> None:
    v = np.array([1.0, 2.0, 0.5])
    assert spline_duration(np.array([0.5, 0.5, 0.5]), np.zeros(3), v, DT) == pytest.approx(1.0)
    assert spline_duration(np.array([1e-6, 0.0, 0.0]), np.zeros(3), v, DT) == DT
    assert spline_duration(np.zeros(3), np.zeros(3), v, DT, min_duration_s=0.1) == 0.1


def test_starts_from_the_current_state() -> None:
    smoother = SplineSmoother(np.array([1.0, 1.0]))
    smoother.reset(np.array([0.3, -0.2]), np.array([0.5, 0.0]))
    state = smoother.step(np.array([1.0, 1.0]), DT)
    # Position and velocity continue from (q, q̇): first step ≈ q̇ Δt, velocity ≈ q̇.
    np.testing.assert_allclose(state.q, [0.3 + 0.5 * DT, -0.2], atol=1e-4)
    np.testing.assert_allclose(state.qd, [0.5, 0.0], atol=0.05)


@pytest.mark.parametrize("rule", ["thesis", "peak_limited"])
def test_all_joints_arrive_together(rule: str) -> None:
    rng = np.random.default_rng(1)
    v_avg = rng.uniform(0.5, 3.0, 8)
    delta = rng.uniform(-1.0, 1.0, 8)
    smoother = SplineSmoother(v_avg, SmootherConfig(duration_rule=rule))
    smoother.reset(np.zeros(8))
    qs, _, _ = _run(smoother, delta, 1500)
    remaining = np.abs(qs - delta) / np.abs(delta)
    # Progress is the same fraction of each joint's distance at every cycle.
    np.testing.assert_allclose(remaining, remaining[:, :1].repeat(8, axis=1), atol=1e-9)
    arrival = [int(np.argmax(remaining[:, i] < 1e-12)) for i in range(8)]
    assert len(set(arrival)) == 1 and remaining[-1].max() < 1e-12


def test_every_plan_respects_the_average_speed_and_execution_is_quantified() -> None:
    v_avg = np.array([1.0, 2.0, 0.5])
    delta = np.array([1.0, -0.4, 0.3])
    smoother = SplineSmoother(v_avg)
    smoother.reset(np.zeros(3))
    q = np.zeros(3)
    qs, qds = [], []
    for _ in range(1000):
        state = smoother.step(delta, DT)
        # Eq 3.32–3.33: the plan's average speed |Δq_i| / T never exceeds V_avg,i.
        assert np.all(np.abs(delta - q) / state.duration_s <= v_avg * (1 + 1e-12))
        q = state.q
        qs.append(q)
        qds.append(state.qd)
    qs_arr, qds_arr = np.array(qs), np.array(qds)
    arrival_s = DT * (1 + int(np.argmax(np.all(np.abs(qs_arr - delta) < 1e-12, axis=1))))
    nominal_s = float(np.max(np.abs(delta) / v_avg))  # = 1.0 s, joint 0 limits
    # Re-planning every cycle: cruise near 1.5 V_avg, arrival ≈ 0.88 of the nominal time.
    assert 0.85 * nominal_s < arrival_s < 0.92 * nominal_s
    assert np.max(np.abs(qds_arr[:, 0])) < 1.5 * v_avg[0]


def test_peak_limited_rule_keeps_the_executed_average_speed_within_v_avg() -> None:
    v_avg = np.array([1.0, 2.0, 0.5])
    delta = np.array([1.0, -0.4, 0.3])
    smoother = SplineSmoother(v_avg, SmootherConfig(duration_rule="peak_limited"))
    smoother.reset(np.zeros(3))
    qs, qds, _ = _run(smoother, delta, 1000)
    arrival_s = DT * (1 + int(np.argmax(np.all(np.abs(qs - delta) < 1e-12, axis=1))))
    executed_average = np.abs(delta) / arrival_s
    assert np.all(executed_average <= v_avg)
    assert np.all(np.max(np.abs(qds), axis=0) <= v_avg * 1.001)


def test_sudden_jump_is_followed_at_near_maximum_speed() -> None:
    v_avg = np.array([1.0, 1.0])
    smoother = SplineSmoother(v_avg)
    smoother.reset(np.zeros(2))
    _, qds, _ = _run(smoother, np.array([1.0, 0.2]), 300)
    # After the first 0.3 s the leading joint runs at ≥ V_avg (≈ 1.4 V_avg by then).
    assert np.min(np.abs(qds[150:300, 0])) >= v_avg[0]


def test_slow_target_is_tracked_point_to_point() -> None:
    v_avg = np.array([1.0, 2.0])
    smoother = SplineSmoother(v_avg)
    smoother.reset(np.zeros(2))
    for k in range(1, 500):
        # Target speed 0.5 and 1.0 rad/s, below V_avg: each cycle lands on it exactly.
        target = np.array([0.5, -1.0]) * k * DT
        state = smoother.step(target, DT)
        np.testing.assert_allclose(state.q, target, atol=1e-15)
        # Each plan ends at rest (q̇_ref = 0); the published velocity is the step's.
        np.testing.assert_array_equal(state.qd, 0.0)
        np.testing.assert_allclose(state.qd_average, [0.5, -1.0], atol=1e-9)


def test_whole_body_slow_hand_motion_keeps_end_effector_error_below_a_millimetre(
    talos: RobotModel,
) -> None:
    ik = WholeBodyIK(talos)
    smoother = whole_body_smoother(talos)
    smoother.reset(talos.q_initial)
    initial = targets_from_posture(talos, talos.q_initial)
    data = talos.model.createData()
    fid = talos.frame_ids["right_hand"]
    q_ik = talos.q_initial.copy()
    worst = 0.0
    for k in range(500):  # 1 s, hand moving 0.1 m/s forward and up
        offset = 0.1 * k * DT * np.array([1.0, 0.0, 0.5])
        hand = FrameTarget(initial.right_hand.position_m + offset, initial.right_hand.rotation)
        targets = dataclasses.replace(initial, right_hand=hand)
        q_ik = ik.solve(q_ik, targets, 1).q
        state = smoother.step(q_ik, DT)
        pin.framesForwardKinematics(talos.model, data, q_ik)
        hand_ik = data.oMf[fid].translation.copy()
        pin.framesForwardKinematics(talos.model, data, state.q)
        worst = max(worst, float(np.linalg.norm(data.oMf[fid].translation - hand_ik)))
    assert worst < 1e-3


def test_whole_body_jump_is_followed_at_the_speed_limit(talos: RobotModel) -> None:
    smoother = whole_body_smoother(talos)
    smoother.reset(talos.q_initial)
    q_ref = talos.q_initial.copy()
    elbow = talos.joint_index("arm_right_4_joint")
    q_ref[7 + elbow] -= 1.0  # 1 rad elbow jump
    v = talos.v_avg_tangent[6 + elbow]
    speeds = []
    for _ in range(int(1.0 / v / DT) + 10):
        state = smoother.step(q_ref, DT)
        speeds.append(abs(state.qd[6 + elbow]))
        assert np.all(state.q[7:] >= talos.joint_lower_rad) and np.all(
            state.q[7:] <= talos.joint_upper_rad
        )
    assert max(speeds) > 1.3 * v  # the maximum average speed is used, and exceeded briefly
    np.testing.assert_allclose(state.q, q_ref, atol=1e-12)


def test_whole_body_smoother_interpolates_the_base_on_se3(talos: RobotModel) -> None:
    smoother = whole_body_smoother(talos)
    smoother.reset(talos.q_initial)
    q_ref = pin.integrate(
        talos.model,
        talos.q_initial,
        np.concatenate([[0.05, 0.0, -0.03, 0.0, 0.0, 0.2], np.zeros(talos.n_joints)]),
    )
    for _ in range(400):
        state = smoother.step(q_ref, DT)
        assert abs(np.linalg.norm(state.q[3:7]) - 1.0) < 1e-9
    np.testing.assert_allclose(pin.difference(talos.model, state.q, q_ref), 0.0, atol=1e-12)


def test_limits_are_enforced_when_a_plan_overshoots(talos: RobotModel) -> None:
    smoother = whole_body_smoother(talos)
    knee = talos.joint_index("leg_left_4_joint")
    q = talos.q_initial.copy()
    q[7 + knee] = talos.joint_lower_rad[knee] + 0.001
    qd = np.zeros(talos.nv)
    qd[6 + knee] = -3.0  # moving fast toward the lower limit
    smoother.reset(q, qd)
    q_ref = q.copy()
    q_ref[7 + knee] += 0.5
    state = smoother.step(q_ref, DT)
    assert state.q[7 + knee] >= talos.joint_lower_rad[knee]
    assert state.qd[6 + knee] == 0.0


def test_bad_input_is_rejected() -> None:
    smoother = SplineSmoother(np.ones(2))
    with pytest.raises(ValueError, match="reset"):
        smoother.step(np.zeros(2), DT)
    smoother.reset(np.zeros(2))
    with pytest.raises(InputRejected):
        smoother.step(np.array([0.0, math.nan]), DT)
    with pytest.raises(ValueError, match="dt"):
        smoother.step(np.zeros(2), 0.0)
    with pytest.raises(ValueError):
        SplineSmoother(np.array([1.0, 0.0]))
    with pytest.raises(ConfigError) as info:
        config_from_mapping(SmootherConfig, {"duration_rule": "mpc"}, "params.yaml")
    assert info.value.key == "duration_rule"
