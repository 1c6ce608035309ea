"""Scenario shapes, recording retiming and source defaults on known numbers."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.haptics.types import MasterState
from tablis_teleop.core.operator.replay import load_csv, write_csv
from tablis_teleop.core.operator.sample import (
    LEFT_HAND,
    RIGHT_HAND,
    TRACKERS,
    WAIST,
    OperatorSample,
    quat_from_rpy,
    quat_slerp,
)
from tablis_teleop.core.operator.scenarios import make_scenario
from tablis_teleop.core.operator.source import make_source
from tablis_teleop.core.operator.tablis_source import TablisSource, TablisSourceConfig
from tablis_teleop.core.types import Pose


def _sample(t_s: float) -> OperatorSample:
    poses = np.zeros((len(TRACKERS), 7))
    poses[:, 6] = 1.0
    return OperatorSample(t_s, poses, 350.0, 350.0)


def test_standing_sway_is_a_lissajous_figure_faded_in_and_out() -> None:
    scenario = make_scenario("standing_idle", {"hold_s": 20.0, "sway_amplitude_m": 0.01})
    rest = scenario.posture(0.0).waist_m
    # Mid-hold (envelope 1), w = 2 pi 0.2 Hz t = 2.5 pi at t = 6.25 s: y = A, x = A/2 sin(1.75 pi).
    offset = scenario.posture(6.25).waist_m - rest
    np.testing.assert_allclose(offset, [0.005 * math.sin(1.75 * math.pi), 0.01, 0.0], atol=1e-12)
    # Fading out over the last 2 s: at 19.5 s the envelope is smoothstep(0.25) = 0.15625.
    w = 2.0 * math.pi * 0.2 * 19.5
    offset = scenario.posture(19.5).waist_m - rest
    expected = 0.15625 * 0.01 * np.array([0.5 * math.sin(0.7 * w), math.sin(w), 0.0])
    np.testing.assert_allclose(offset, expected, atol=1e-12)
    np.testing.assert_allclose(scenario.posture(20.0).waist_m, rest, atol=1e-12)


def test_a_clock_jump_is_retimed_to_the_median_normal_step(tmp_path: Path) -> None:
    # 50 Hz recording (0.02 s steps) with one 5 s jump: the jump becomes one 0.02 s step.
    times = [0.0, 0.02, 0.04, 5.04, 5.06]
    path = write_csv(tmp_path / "jump.csv", [_sample(t) for t in times])
    recording = load_csv(path, max_gap_s=1.0)
    np.testing.assert_allclose(recording.times_s, [0.0, 0.02, 0.04, 0.06, 0.08], atol=1e-9)
    assert len(recording.clock_jumps) == 1
    assert recording.clock_jumps[0].recorded_dt_s == pytest.approx(5.0)
    assert recording.clock_jumps[0].index == 3


def test_a_recording_of_jumps_only_is_retimed_at_100_hz(tmp_path: Path) -> None:
    path = write_csv(tmp_path / "jumps.csv", [_sample(t) for t in (0.0, 3.0, 6.0)])
    recording = load_csv(path, max_gap_s=1.0)
    np.testing.assert_allclose(recording.times_s, [0.0, 0.01, 0.02], atol=1e-12)


def test_a_scenario_source_needs_a_scenario_name() -> None:
    with pytest.raises(ConfigError) as info:
        make_source("scenario")
    error = info.value
    assert (error.source, error.key, error.value, error.reason) == (
        "parameters",
        "scenario",
        "",
        "no scenario given",
    )


def _master(stamp_ns: int, x_m: float) -> MasterState:
    q = np.array([0.0, 0.0, 0.0, 1.0])
    positions = ((0.35, 0.25, 0.95), (0.35, -0.25, 0.95), (0.0, 0.1, 0.0), (0.0, -0.1, 0.0))
    poses = tuple(Pose.of(p, q) for p in positions)
    shift = np.array([x_m, 0.0, 0.0])
    world = tuple(Pose.of(p.position_m + shift, p.quaternion_xyzw) for p in poses)
    return MasterState(
        stamp_ns=stamp_ns,
        poses_master=poses,
        twists_master=np.zeros((4, 6)),
        poses_world=world,
        odometry=Pose.of(shift, q),
        walked_distance_m=x_m,
        foot_contact=(True, True),
        floor_force_n=(150.0, 150.0),
        floor_height_m=(0.0, 0.0),
    )


def test_a_gap_of_exactly_resume_gap_s_is_a_resume() -> None:
    source = TablisSource(TablisSourceConfig(resume_gap_s=0.5))
    source.push(_master(10**9, 0.0))
    source.sample(0.0)
    source.push(_master(10**9 + 499_999_999, 0.1))  # 1 ns short: ordinary walking
    source.sample(0.5)
    assert source.resumes == 0
    source.push(_master(10**9 + 999_999_999, 0.2))  # exactly 0.5 s later
    source.sample(1.0)
    assert (source.resumes, source.restarts) == (1, 0)


def test_walk_forward_sways_alternately_left_and_right() -> None:
    scenario = make_scenario("walk_forward")
    p = scenario.params
    start = p.start_s
    times = np.arange(start, start + p.sway_cycles * p.sway_period_s, 0.002)
    y = np.array([scenario.sample(t).poses[WAIST, 1] for t in times])
    at_extreme = np.abs(y) > 0.99 * p.sway_amplitude_m
    signs = np.sign(y[at_extreme])
    runs = [int(s) for i, s in enumerate(signs) if i == 0 or s != signs[i - 1]]
    # Left first (+y), then right, left, ...: one extreme per half period.
    assert runs == [1, -1] * p.sway_cycles


def test_the_tennis_swing_repeats_every_cycle() -> None:
    scenario = make_scenario("tennis_swing", {"swings": 3})
    cycle, start = scenario._cycle_s, scenario.params.start_s
    assert scenario.motion_s == pytest.approx(3 * cycle)
    for tau in (0.3 * cycle, 0.7 * cycle):
        first = scenario.sample(start + tau).poses
        for k in (1, 2):
            again = scenario.sample(start + tau + k * cycle).poses
            np.testing.assert_allclose(again, first, atol=1e-9)


def test_reach_and_lift_keeps_the_grips_level_while_the_torso_pitches() -> None:
    scenario = make_scenario("reach_and_lift")
    start = scenario.params.start_s
    pitched = 0
    for tau in np.linspace(0.0, scenario.motion_s, 60):
        poses = scenario.sample(start + tau).poses
        waist_pitch = 2.0 * math.atan2(poses[WAIST, 4], poses[WAIST, 6])
        pitched += abs(waist_pitch) > 0.05
        np.testing.assert_allclose(poses[LEFT_HAND, 3:], [0.0, 0.0, 0.0, 1.0], atol=1e-12)
        np.testing.assert_allclose(poses[RIGHT_HAND, 3:], [0.0, 0.0, 0.0, 1.0], atol=1e-12)
    assert pitched > 0


def test_hands_without_an_orientation_take_the_torso_orientation() -> None:
    scenario = make_scenario("standing_idle")
    posture = scenario.posture(0.0)
    posture.waist_rpy_rad = np.array([0.0, 0.3, 0.0])
    grip_q = quat_from_rpy(0.0, 0.0, 0.5)
    posture.right_hand_q = grip_q
    poses = posture.to_sample(0.0, scenario.body).poses
    np.testing.assert_allclose(poses[LEFT_HAND, 3:], quat_from_rpy(0.0, 0.3, 0.0), atol=1e-12)
    np.testing.assert_allclose(poses[RIGHT_HAND, 3:], grip_q, atol=1e-12)


def test_slerp_on_known_rotations() -> None:
    identity = np.array([0.0, 0.0, 0.0, 1.0])
    yaw90 = quat_from_rpy(0.0, 0.0, math.pi / 2.0)
    np.testing.assert_allclose(
        quat_slerp(identity, yaw90, 0.5), quat_from_rpy(0.0, 0.0, math.pi / 4.0), atol=1e-12
    )
    np.testing.assert_allclose(
        quat_slerp(identity, yaw90, 0.25), quat_from_rpy(0.0, 0.0, math.pi / 8.0), atol=1e-12
    )
    # The short way: -yaw90 is the same rotation.
    np.testing.assert_allclose(
        quat_slerp(identity, -yaw90, 0.5), quat_from_rpy(0.0, 0.0, math.pi / 4.0), atol=1e-12
    )
    # Nearly equal (1e-7 rad apart): linear, still half-way.
    tiny = quat_from_rpy(0.0, 0.0, 1e-7)
    half = quat_slerp(identity, tiny, 0.5)
    assert half[2] == pytest.approx(math.sin(0.25e-7), rel=1e-6)
    assert np.linalg.norm(half) == pytest.approx(1.0)
