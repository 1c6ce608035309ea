"""Operator-motion scenarios: valid, continuous, physically consistent, the thesis' shapes."""

from __future__ import annotations

import functools
import math
import os

import numpy as np
import pytest
import yaml

from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.operator.sample import (
    HEAD,
    LEFT_FOOT,
    LEFT_HAND,
    RIGHT_FOOT,
    RIGHT_HAND,
    WAIST,
    quat_from_rpy,
    rotation_from_rpy,
    yaw_from_quat,
)
from tablis_teleop.core.operator.scenarios import (
    LIFT_HEIGHT_M,
    SCENARIO_DIR,
    SCENARIOS,
    Scenario,
    foot_forces_n,
    load_scenario_file,
    make_scenario,
    scenario_from_file,
)

DT_S = 0.002  # the tracker's 500 Hz control period
WEIGHT_N = 70.0 * 9.80665


def _run(scenario: Scenario, dt_s: float = DT_S):
    times = np.arange(0.0, scenario.duration_s + dt_s, dt_s)
    samples = [scenario.sample(t) for t in times]
    poses = np.array([s.poses for s in samples])
    forces = np.array([[s.left_foot_force_n, s.right_foot_force_n] for s in samples])
    return times, poses, forces


START_S = 1.0  # shorter than the default standing start, to keep the tests fast


def _computed(name: str):
    """(scenario, times since the motion started, poses, forces) with default parameters."""
    scenario = make_scenario(name, {"start_s": START_S})
    times, poses, forces = _run(scenario)
    return scenario, times - START_S, poses, forces


# One run per scenario for the whole module, except under mutation testing (mutmut sets
# MUTANT_UNDER_TEST): there a cached run would count as called by the first test only,
# so a mutant would never meet the later tests that assert on it.
_cached = _computed if os.environ.get("MUTANT_UNDER_TEST") else functools.cache(_computed)


@pytest.fixture(params=sorted(SCENARIOS))
def run(request):
    scenario, tau, poses, forces = _cached(request.param)
    return request.param, scenario, tau + START_S, poses, forces


# Peak tracker speed bounds (m/s): a human's, or the square wave's edge for stepping in place.
MAX_SPEED_MPS = {"step_in_place_rising": 10.0, "tennis_swing": 5.2, "high_kick": 5.0}


def test_every_scenario_is_finite_valid_and_continuous(run):
    name, scenario, times, poses, _forces = run
    assert np.isfinite(poses).all()
    norms = np.linalg.norm(poses[:, :, 3:], axis=2)
    np.testing.assert_allclose(norms, 1.0, atol=1e-9)
    scenario.sample(times[len(times) // 2]).validated()
    speed = np.linalg.norm(np.diff(poses[:, :, :3], axis=0), axis=2) / DT_S
    assert speed.max() <= MAX_SPEED_MPS.get(name, 2.0), (name, speed.max(axis=0))
    # Far below the tracker's teleport guard (0.3 m per sample), also at a 90 Hz VIVE rate.
    assert speed.max() / 90.0 < 0.3
    # Orientations continuous too (no sign flips between samples).
    dots = np.abs(np.sum(poses[1:, :, 3:] * poses[:-1, :, 3:], axis=2))
    assert dots.min() > 0.99


def test_every_scenario_stands_still_at_start_and_end(run):
    name, scenario, times, poses, _forces = run
    start = scenario.params.start_s
    still = times < start
    assert np.allclose(poses[still], poses[0], atol=1e-12), name
    after = times >= scenario.params.start_s + scenario.motion_s
    assert np.allclose(poses[after], poses[-1], atol=1e-12), name
    # The operator ends standing on both feet, level.
    assert poses[-1, LEFT_FOOT, 2] == pytest.approx(0.0) and poses[-1, RIGHT_FOOT, 2] == 0.0
    assert scenario.finished(scenario.duration_s) and not scenario.finished(start)


def test_foot_forces_follow_the_motion(run):
    name, _scenario, _times, poses, forces = run
    np.testing.assert_allclose(forces.sum(axis=1)[forces.sum(axis=1) > 0], WEIGHT_N)
    assert (forces >= 0.0).all()
    for foot, column, other in ((LEFT_FOOT, 0, 1), (RIGHT_FOOT, 1, 0)):
        lifted = poses[:, foot, 2] > LIFT_HEIGHT_M
        if lifted.any():
            assert forces[lifted, column].max() < 20.0, name  # below the lift threshold
            assert np.allclose(forces[lifted, other], WEIGHT_N), name  # stance foot: all of it
    both_down = (poses[:, LEFT_FOOT, 2] <= LIFT_HEIGHT_M) & (
        poses[:, RIGHT_FOOT, 2] <= LIFT_HEIGHT_M
    )
    assert both_down.any()


def test_lever_rule_splits_the_weight():
    left, right = np.array([0.0, 0.1, 0.0]), np.array([0.0, -0.1, 0.0])
    assert foot_forces_n(700.0, [0.0, 0.0, 1.0], left, right) == pytest.approx((350.0, 350.0))
    assert foot_forces_n(700.0, [0.0, 0.05, 1.0], left, right) == pytest.approx((525.0, 175.0))
    assert foot_forces_n(700.0, [0.0, 0.5, 1.0], left, right) == pytest.approx((700.0, 0.0))
    assert foot_forces_n(700.0, [0.0, 0.0, 1.0], left + np.array([0, 0, 0.1]), right) == (
        0.0,
        700.0,
    )


def test_step_in_place_sweeps_0p1_to_1hz_over_60s_with_0p09m_square_com():
    scenario, times, poses, _forces = _cached("step_in_place_rising")
    com_y = poses[:, WAIST, 1]
    assert np.abs(com_y).max() == pytest.approx(0.09)
    # Square wave: the COM is at ±0.09 m except on the short edges.
    at_plateau = np.isclose(np.abs(com_y), 0.09)
    assert at_plateau[times < scenario.motion_s].mean() > 0.9
    # Upward zero crossings bound full periods; 1/period vs the linear sweep at mid-period.
    up = np.flatnonzero((com_y[:-1] <= 0.0) & (com_y[1:] > 0.0))
    t_up = times[up]
    measured_hz = 1.0 / np.diff(t_up)
    mid_s = 0.5 * (t_up[1:] + t_up[:-1])
    expected_hz = np.array([scenario.frequency_hz(t) for t in mid_s])
    np.testing.assert_allclose(measured_hz, expected_hz, rtol=0.03)
    assert scenario.frequency_hz(0.0) == 0.1 and scenario.frequency_hz(60.0) == 1.0
    assert measured_hz[0] < 0.16  # the first (longest) cycle, while f rises 0.1 -> 0.2 Hz
    assert measured_hz[-1] == pytest.approx(1.0, rel=0.05)
    assert 58.0 < t_up[-1] <= scenario.motion_s  # cycles until the end of the sweep
    # The foot opposite the COM is lifted (to 0.10 m), never both at once.
    right_up = poses[:, RIGHT_FOOT, 2] > LIFT_HEIGHT_M
    left_up = poses[:, LEFT_FOOT, 2] > LIFT_HEIGHT_M
    assert not (right_up & left_up).any()
    assert (com_y[right_up] > 0.08).all() and (com_y[left_up] < -0.08).all()
    assert poses[:, RIGHT_FOOT, 2].max() == pytest.approx(0.10)
    lifts = np.count_nonzero(np.diff(right_up.astype(int)) == 1)
    assert lifts == len(up) or lifts == len(up) + 1


def test_step_in_place_is_configurable():
    scenario = make_scenario(
        "step_in_place_rising",
        {"start_s": 0.0, "start_frequency_hz": 0.5, "end_frequency_hz": 0.5, "sweep_s": 8.0,
         "com_amplitude_m": 0.05, "step_height_m": 0.03},
    )  # fmt: skip
    _times, poses, _forces = _run(scenario)
    assert np.abs(poses[:, WAIST, 1]).max() == pytest.approx(0.05)
    assert poses[:, LEFT_FOOT, 2].max() == pytest.approx(0.03)
    assert scenario.motion_s == pytest.approx(8.0)  # 4 whole cycles at 0.5 Hz


def test_spiral_winds_outward_around_the_feet_while_the_right_foot_steps():
    scenario, times, poses, forces = _cached("spiral_com_step")
    p = scenario.params
    spiral = (times >= 0.0) & (times <= p.spiral_s)
    centre = np.array([scenario.centre_xy(max(t, 0.0)) for t in times])
    midpoint = 0.5 * (poses[:, LEFT_FOOT, :2] + poses[:, RIGHT_FOOT, :2])
    shifting = (times > p.step_at_s - p.weight_shift_s) & (
        times < p.step_at_s + p.step_duration_s + p.weight_shift_s
    )
    np.testing.assert_allclose(centre[~shifting], midpoint[~shifting], atol=1e-12)
    offset = poses[:, WAIST, :2] - centre
    radius = np.linalg.norm(offset, axis=1)
    np.testing.assert_allclose(radius[spiral], p.radius_max_m * times[spiral] / p.spiral_s,
                               atol=1e-9)  # fmt: skip
    angle = np.unwrap(np.arctan2(offset[spiral, 1], offset[spiral, 0])[1:])
    assert (angle[-1] - angle[0]) / (2 * math.pi) == pytest.approx(p.turns, abs=0.01)
    assert (np.diff(angle) > 0).all()  # always the same way round
    # Right foot: one step 0.2 m forward; the left foot never moves.
    assert poses[-1, RIGHT_FOOT, 0] == pytest.approx(p.step_length_m)
    assert np.ptp(poses[:, LEFT_FOOT, :3], axis=0).max() == 0.0
    lifted = poses[:, RIGHT_FOOT, 2] > LIFT_HEIGHT_M
    t_lifted = times[lifted]
    assert t_lifted[0] >= p.step_at_s and t_lifted[-1] <= p.step_at_s + p.step_duration_s
    assert forces[lifted, 1].max() == 0.0
    # Weight on the left foot before lift-off: the spiral winds around it during the step.
    np.testing.assert_allclose(centre[lifted], [[0.0, 0.1]] * lifted.sum(), atol=1e-12)
    # Afterwards the COM returns to the new midpoint of the feet.
    assert radius[-1] == pytest.approx(0.0, abs=1e-12)
    assert centre[-1] == pytest.approx([p.step_length_m / 2, 0.0])


def test_walk_forward_sways_then_takes_four_steps():
    assert SCENARIOS["walk_forward"].Params is SCENARIOS["sway_then_walk"].Params
    scenario, times, poses, _forces = _cached("walk_forward")
    p = scenario.params
    lift_starts = {
        foot: times[1:][np.diff((poses[:, foot, 2] > LIFT_HEIGHT_M).astype(int)) == 1]
        for foot in (LEFT_FOOT, RIGHT_FOOT)
    }
    steps = sorted((t, foot) for foot, ts in lift_starts.items() for t in ts)
    assert len(steps) == p.in_place_steps + p.steps
    assert [foot for _t, foot in steps] == [RIGHT_FOOT, LEFT_FOOT] * 3  # alternating, right first
    # Sway first: the COM reaches ±A before the first step, the feet still down.
    before = times <= p.sway_cycles * p.sway_period_s
    assert steps[0][0] > p.sway_cycles * p.sway_period_s
    assert poses[before, WAIST, 1].max() == pytest.approx(p.sway_amplitude_m)
    assert poses[before, WAIST, 1].min() == pytest.approx(-p.sway_amplitude_m)
    # 3 steps of 0.2 m ahead of the stance foot, the 4th closes: feet end side by side at 0.6 m.
    assert poses[-1, LEFT_FOOT, 0] == pytest.approx(3 * p.step_length_m)
    assert poses[-1, RIGHT_FOOT, 0] == pytest.approx(3 * p.step_length_m)
    assert poses[:, RIGHT_FOOT, 2].max() == pytest.approx(p.step_height_m)
    # Feet only move forward; the COM ends between them.
    assert (np.diff(poses[:, LEFT_FOOT, 0]) >= -1e-12).all()
    assert poses[-1, WAIST, :2] == pytest.approx([3 * p.step_length_m, 0.0])


def test_tennis_swing_reaches_its_peak_hand_speed_with_torso_motion():
    scenario, _times, poses, _forces = _cached("tennis_swing")
    speed = np.linalg.norm(np.diff(poses[:, RIGHT_HAND, :3], axis=0), axis=1) / DT_S
    assert speed.max() == pytest.approx(5.0, rel=0.01)
    faster = make_scenario("tennis_swing", {"peak_hand_speed_mps": 7.0})
    assert faster.forward_swing_s == pytest.approx(scenario.forward_swing_s * 5.0 / 7.0)
    assert scenario.forward_swing_s < 1.0  # a fast forehand over a 200 deg arc
    yaws = np.degrees([yaw_from_quat(q) for q in poses[:, WAIST, 3:]])
    assert yaws.min() == pytest.approx(-35.0, abs=0.01) and yaws.max() == pytest.approx(35.0)
    assert np.ptp(poses[:, WAIST, 1]) == pytest.approx(0.08)  # weight transfer right → left
    # The left hand is carried by the torso; the hands never cross (no false left/right swap).
    for k in range(0, len(poses), 50):
        yaw = math.radians(yaws[k])
        d = poses[k, LEFT_HAND, :2] - poses[k, RIGHT_HAND, :2]
        assert -math.sin(yaw) * d[0] + math.cos(yaw) * d[1] > 0.05


def test_high_kick_reaches_the_board_height_on_one_foot():
    scenario, times, poses, forces = _cached("high_kick")
    p = scenario.params
    top = int(np.argmax(poses[:, RIGHT_FOOT, 2]))
    assert poses[top, RIGHT_FOOT, 2] == pytest.approx(0.6)  # the board on the 0.6 m pole
    assert poses[top, RIGHT_FOOT, 0] == pytest.approx(p.kick_reach_m)
    kicking = poses[:, RIGHT_FOOT, 2] > LIFT_HEIGHT_M
    assert np.allclose(forces[kicking, 0], WEIGHT_N) and (forces[kicking, 1] == 0.0).all()
    # COM over the left foot before lift-off, until after touch-down.
    assert (poses[kicking, WAIST, 1] > 0.09).all()
    assert np.ptp(poses[:, LEFT_FOOT, :3], axis=0).max() == 0.0
    # Lift-off is vertical, the top moves forward; fast (< 0.5 s up).
    up_s = times[top] - times[np.flatnonzero(kicking)[0]]
    assert up_s < 0.5
    first = np.flatnonzero(kicking)[:5]
    assert np.all(np.abs(poses[first, RIGHT_FOOT, 0]) < 0.2 * poses[first, RIGHT_FOOT, 2] + 1e-9)
    assert poses[-1, RIGHT_FOOT, :3] == pytest.approx([0.0, -0.1, 0.0])


def test_reach_and_lift_moves_both_hands_together():
    scenario, times, poses, _forces = _cached("reach_and_lift")
    p = scenario.params
    t0, t1 = scenario.lift_window_s
    window = (times >= t0) & (times <= t1)
    relative = poses[window, LEFT_HAND, :3] - poses[window, RIGHT_HAND, :3]
    assert np.ptp(relative, axis=0).max() < 1e-12  # a rigid object between the hands
    rise = poses[window, LEFT_HAND, 2]
    assert rise[-1] - rise[0] == pytest.approx(p.lift_height_m)
    assert (np.diff(rise) >= -1e-12).all()
    # Reach: forward and down from the standing hands; the body crouches and leans.
    assert poses[window, LEFT_HAND, 0][0] - poses[0, LEFT_HAND, 0] == pytest.approx(0.25)
    assert poses[0, LEFT_HAND, 2] - poses[window, LEFT_HAND, 2][0] == pytest.approx(0.40)
    assert poses[:, WAIST, 2].min() == pytest.approx(1.05 - p.com_drop_m)
    assert poses[-1, LEFT_HAND] == pytest.approx(poses[0, LEFT_HAND])


def test_head_rides_on_the_torso():
    scenario = make_scenario("high_kick", {"start_s": 0.0})
    sample = scenario.sample(scenario.params.shift_s + scenario.params.kick_s)
    lean = math.radians(scenario.params.lean_back_deg)
    expected = sample.poses[WAIST, :3] + rotation_from_rpy(0, -lean, 0) @ [0, 0, 0.62]
    assert sample.poses[HEAD, :3] == pytest.approx(expected)
    assert sample.poses[HEAD, 0] < sample.poses[WAIST, 0]  # leaning back


def test_rpy_helpers_agree():
    from tablis_teleop.core.kinematics.whole_body_ik import rotation_from_quaternion_xyzw

    for rpy in ((0.1, -0.4, 2.0), (-1.0, 0.3, -0.5), (0.0, 0.0, 3.0)):
        np.testing.assert_allclose(
            rotation_from_quaternion_xyzw(quat_from_rpy(*rpy)), rotation_from_rpy(*rpy), atol=1e-12
        )
        assert yaw_from_quat(quat_from_rpy(0.0, 0.0, rpy[2])) == pytest.approx(rpy[2])


def test_make_scenario_rejects_unknown_names_keys_and_values():
    with pytest.raises(ConfigError) as err:
        make_scenario("moonwalk", {})
    assert err.value.key == "scenario" and "tennis_swing" in err.value.reason
    with pytest.raises(ConfigError) as err:
        make_scenario("tennis_swing", {"peak_speed": 3.0}, source="x.yaml")
    assert err.value.key == "parameters.peak_speed" and err.value.source == "x.yaml"
    with pytest.raises(ConfigError) as err:
        make_scenario("high_kick", {"kick_height_m": -1.0})
    assert err.value.key == "parameters.kick_height_m"
    with pytest.raises(ConfigError) as err:
        make_scenario("spiral_com_step", {"step_at_s": 11.5})  # step would end after the spiral
    assert err.value.key == "parameters.step_at_s"
    with pytest.raises(ConfigError) as err:
        make_scenario("standing_idle", {"body": {"mass_kg": "heavy"}})
    assert err.value.key == "parameters.body.mass_kg"


def test_scenario_files_load_and_select_themselves():
    files = sorted(SCENARIO_DIR.glob("*.yaml"))
    names = {f.stem for f in files}
    assert set(SCENARIOS) <= names
    for path in files:
        spec = load_scenario_file(path.stem)
        scenario = scenario_from_file(path.stem)
        assert spec.duration_s >= scenario.duration_s - 1e-9, path.name
        # The orchestrator applies `params`: it must point the tracker at this very file.
        data = yaml.safe_load(path.read_text())
        section = data["params"]["operator_tracker"]["ros__parameters"]
        assert section["source"] == "scenario" and section["scenario"] == path.stem


def test_scenario_file_errors_name_the_file_and_key(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("scenario: high_kick\nduration_s: 10\nparamters: {}\n")
    with pytest.raises(ConfigError) as err:
        load_scenario_file(bad)
    assert err.value.source == str(bad) and err.value.key == "paramters"
    bad.write_text("scenario: high_kick\nparameters: {kick_hieght_m: 0.5}\n")
    with pytest.raises(ConfigError) as err:
        load_scenario_file(bad)
    assert err.value.key == "parameters.kick_hieght_m"
    bad.write_text("scenario: high_kick\nduration_s: -3\n")
    with pytest.raises(ConfigError) as err:
        load_scenario_file(bad)
    assert err.value.key == "duration_s"
    with pytest.raises(ConfigError) as err:
        load_scenario_file("no_such_scenario")
    assert "walk_forward" in err.value.reason
