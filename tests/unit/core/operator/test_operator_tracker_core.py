"""Operator tracker core: countdown, retargeting, calibration, swap/teleport/NaN guards, dropouts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.kinematics.robot_model import load_robot
from tablis_teleop.core.kinematics.whole_body_ik import (
    rotation_from_quaternion_xyzw,
    targets_from_posture,
)
from tablis_teleop.core.operator.sample import (
    LEFT_FOOT,
    LEFT_HAND,
    RIGHT_FOOT,
    RIGHT_HAND,
    WAIST,
    OperatorSample,
    quat_from_rpy,
    quat_multiply,
)
from tablis_teleop.core.operator.scenarios import make_scenario
from tablis_teleop.core.operator.tracker import (
    ContactHysteresis,
    OperatorTracker,
    TrackerConfig,
    TrackerMode,
    TrackerPhase,
    poses_from_ik_targets,
)
from tablis_teleop.core.types import ContactIntent

DT_S = 0.002
ROBOT = load_robot("talos")
INITIAL = targets_from_posture(ROBOT, ROBOT.q_initial)
INITIAL_POSES = poses_from_ik_targets(INITIAL)
STANDING = make_scenario("standing_idle", {"start_s": 0.0, "sway_amplitude_m": 0.0}).sample(0.0)
FIELDS = ("head", "com", "left_hand", "right_hand", "left_foot", "right_foot")


def _sample(t_s: float, moves: dict[int, object] | None = None, forces=(343.0, 343.0),
            origin=(0.0, 0.0, 0.0)) -> OperatorSample:  # fmt: skip
    """The standing operator at ``t_s``, tracker rows moved by ``moves`` {row: dxyz}."""
    poses = STANDING.poses.copy()
    poses[:, :3] += np.asarray(origin)
    for row, delta in (moves or {}).items():
        poses[row, :3] += np.asarray(delta, dtype=float)
    return OperatorSample(t_s, poses, *forces)


def _rows(out) -> np.ndarray:
    """(6, 7) rows of an output's targets, in TRACKERS order (waist = COM)."""
    return np.array(
        [np.concatenate([getattr(out.targets, f).position_m, getattr(out.targets, f).quaternion_xyzw])
         for f in FIELDS]
    )  # fmt: skip


def _tracker(**config) -> OperatorTracker:
    return OperatorTracker(INITIAL, TrackerConfig(**config))


def _run(tracker, t0_s, t1_s, sample_at):
    """Step every 2 ms over [t0_s, t1_s); ``sample_at(t)`` gives the source's sample (or None)."""
    outs = []
    for k in range(round((t1_s - t0_s) / DT_S)):
        t = t0_s + k * DT_S
        outs.append(tracker.step(t, sample_at(t)))
    return outs


def _max_step_m(outs) -> float:
    positions = np.array([_rows(o)[:, :3] for o in outs])
    return float(np.linalg.norm(np.diff(positions, axis=0), axis=2).max())


def test_countdown_holds_the_robot_initial_pose_then_blends_in():
    tracker = _tracker()  # defaults: 5 s countdown, 1 s blend, scale 0.96
    assert tracker.step(0.0, None).phase == TrackerPhase.WAITING

    def walk(t):  # stands during the countdown, then sways right at 0.1 m/s
        return _sample(t, {WAIST: [0.0, -0.1 * max(t - 5.0, 0.0), 0.0]})

    outs = _run(tracker, 0.002, 7.0, walk)
    counting = [o for o in outs if o.phase == TrackerPhase.COUNTDOWN]
    assert len(counting) == pytest.approx(5.0 / DT_S, abs=2)
    for o in counting:
        assert np.array_equal(_rows(o), INITIAL_POSES)
        assert o.targets.left_contact_intent == ContactIntent.LANDED
    assert counting[0].countdown_remaining_s == pytest.approx(5.0)
    assert np.all(np.diff([o.countdown_remaining_s for o in counting]) < 0)
    synced = [o for o in outs if o.phase == TrackerPhase.SYNC]
    assert synced[0].blend_ratio == 0.0 and synced[-1].blend_ratio == 1.0
    # Smooth: the robot COM target never steps more than a slow sway allows.
    assert _max_step_m(outs) < 0.25 * DT_S
    # After the blend: exactly the scaled displacement since the capture (the first SYNC
    # cycle, 5 s after the first sample at 2 ms); nothing else moved.
    last = _rows(outs[-1])
    captured_s = 5.0 + DT_S
    assert last[WAIST, 1] - INITIAL_POSES[WAIST, 1] == pytest.approx(
        -0.96 * 0.1 * (7.0 - DT_S - captured_s)
    )
    others = [r for r in range(6) if r != WAIST]
    np.testing.assert_allclose(last[others], INITIAL_POSES[others], atol=1e-12)


def test_displacements_are_scaled_and_rotations_relative():
    tracker = _tracker(countdown_s=0.0, blend_s=0.0)
    origin = (
        2.0,
        -1.0,
        0.05,
    )  # the operator stands elsewhere in the room: only displacements count
    first = tracker.step(0.0, _sample(0.0, origin=origin))
    assert first.phase == TrackerPhase.SYNC and np.allclose(_rows(first), INITIAL_POSES)
    moved = _sample(0.01, {WAIST: [0.0, 0.1, -0.05], RIGHT_HAND: [0.2, 0.0, 0.1]}, origin=origin)
    yaw30 = quat_from_rpy(0.0, 0.0, math.radians(30.0))
    moved.poses[RIGHT_HAND, 3:] = quat_multiply(yaw30, moved.poses[RIGHT_HAND, 3:])
    rows = _rows(tracker.step(0.01, moved))
    np.testing.assert_allclose(rows[WAIST, :3] - INITIAL_POSES[WAIST, :3], [0.0, 0.096, -0.048])
    np.testing.assert_allclose(rows[RIGHT_HAND, :3] - INITIAL_POSES[RIGHT_HAND, :3],
                               [0.192, 0.0, 0.096], atol=1e-12)  # fmt: skip
    np.testing.assert_allclose(
        rotation_from_quaternion_xyzw(rows[RIGHT_HAND, 3:]),
        rotation_from_quaternion_xyzw(yaw30) @ INITIAL.right_hand.rotation, atol=1e-9,
    )  # fmt: skip
    np.testing.assert_allclose(rows[LEFT_FOOT], INITIAL_POSES[LEFT_FOOT], atol=1e-12)
    scaled = _tracker(countdown_s=0.0, blend_s=0.0, scale=1.5)
    scaled.step(0.0, _sample(0.0))
    rows = _rows(scaled.step(0.01, _sample(0.01, {LEFT_FOOT: [0.1, 0.0, 0.05]})))
    np.testing.assert_allclose(rows[LEFT_FOOT, :3] - INITIAL_POSES[LEFT_FOOT, :3], [0.15, 0, 0.075])
    with pytest.raises(ConfigError):
        TrackerConfig(lift_force_n=60.0)  # not below the landing threshold


def test_calibration_takes_the_current_input_as_the_initial_pose():
    tracker = _tracker(countdown_s=0.0, blend_s=0.2)
    assert tracker.calibrate(0.0) == (False, "no valid operator input yet")
    shifted = {WAIST: [0.0, 0.1, 0.0]}
    outs = _run(tracker, 0.0, 0.4, lambda t: _sample(t, shifted if t >= 0.1 else None))
    assert _rows(outs[-1])[WAIST, 1] == pytest.approx(INITIAL_POSES[WAIST, 1] + 0.096)
    done, why = tracker.calibrate(0.4)
    assert done and "t=0.398" in why
    outs += _run(tracker, 0.4, 0.8, lambda t: _sample(t, shifted))
    np.testing.assert_allclose(_rows(outs[-1]), INITIAL_POSES, atol=1e-12)  # blended back
    assert _max_step_m(outs[200:]) < 0.096 * 1.6 * DT_S / 0.2  # smoothstep: 1.5x mean slope
    # Stale input: refused.
    _run(tracker, 0.8, 1.0, lambda t: None)
    done, why = tracker.calibrate(1.0)
    assert not done and "stale" in why


def test_calibration_during_the_countdown_is_kept_at_sync():
    tracker = _tracker(countdown_s=0.5, blend_s=0.0)
    _run(tracker, 0.0, 0.1, _sample)
    assert tracker.calibrate(0.1)[0]
    outs = _run(tracker, 0.1, 0.7, lambda t: _sample(t, {WAIST: [0.0, 0.05, 0.0]}))
    assert outs[-1].phase == TrackerPhase.SYNC
    # Measured from the calibrated pose, not re-captured at the end of the countdown.
    assert _rows(outs[-1])[WAIST, 1] - INITIAL_POSES[WAIST, 1] == pytest.approx(0.048)


def _swapped(sample: OperatorSample, a: int, b: int) -> OperatorSample:
    return sample.with_rows_swapped(a, b)


def test_swapped_tracker_ids_are_swapped_back():
    # Hands swapped from the start (IDs assigned the wrong way round).
    tracker = _tracker(countdown_s=0.0, blend_s=0.0)
    outs = _run(tracker, 0.0, 0.1, lambda t: _swapped(
        _sample(t, {LEFT_HAND: [0.1 * t, 0, 0]}), LEFT_HAND, RIGHT_HAND))  # fmt: skip
    assert outs[-1].hands_swapped and not outs[-1].feet_swapped
    rows = _rows(outs[-1])
    assert rows[LEFT_HAND, 1] > 0.3 and rows[RIGHT_HAND, 1] < -0.3  # robot left hand on the left
    assert rows[LEFT_HAND, 0] - INITIAL_POSES[LEFT_HAND, 0] == pytest.approx(0.096 * 0.098)
    # Feet IDs swap in the middle of a run: no jump, no rejection.
    tracker = _tracker(countdown_s=0.0, blend_s=0.0)
    outs = _run(tracker, 0.0, 0.2, lambda t: (
        _swapped(_sample(t), LEFT_FOOT, RIGHT_FOOT) if t >= 0.1 else _sample(t)))  # fmt: skip
    assert outs[-1].feet_swapped and not outs[40].feet_swapped
    assert outs[-1].rejected_total == 0 and _max_step_m(outs) < 1e-12


def test_swap_guard_hysteresis_heading_and_switch():
    tracker = _tracker(countdown_s=0.0, blend_s=0.0, teleport_distance_m=5.0)

    def hands_at(t, lateral_m, yaw_rad=0.0):
        s = _sample(t)
        heading = np.array([math.cos(yaw_rad), math.sin(yaw_rad)])
        side = np.array([-math.sin(yaw_rad), math.cos(yaw_rad)])
        s.poses[WAIST, 3:] = quat_from_rpy(0.0, 0.0, yaw_rad)
        s.poses[LEFT_HAND, :2] = 0.3 * heading + 0.5 * lateral_m * side
        s.poses[RIGHT_HAND, :2] = 0.3 * heading - 0.5 * lateral_m * side
        return s

    flags = [tracker.step(i * DT_S, hands_at(i * DT_S, lat)).hands_swapped
             for i, lat in enumerate((0.4, -0.03, -0.06, -0.03, 0.03, 0.06, -0.03))]  # fmt: skip
    assert flags == [False, False, True, True, True, False, False]
    # Operator turned 90°: left/right are judged in the waist's heading frame.
    assert not tracker.step(0.1, hands_at(0.1, 0.4, math.pi / 2)).hands_swapped
    assert tracker.step(0.2, hands_at(0.2, -0.4, math.pi / 2)).hands_swapped
    off = _tracker(countdown_s=0.0, swap_guard=False)
    assert not off.step(0.0, hands_at(0.0, -0.4)).hands_swapped


def test_contact_intent_has_hysteresis():
    h = ContactHysteresis(20.0, 50.0)
    assert [h.step(f) for f in (35.0, 300.0, 30.0, 10.0, 40.0, 60.0)] == [
        ContactIntent.UNKNOWN, ContactIntent.LANDED, ContactIntent.LANDED,
        ContactIntent.LIFTED, ContactIntent.LIFTED, ContactIntent.LANDED,
    ]  # fmt: skip
    tracker = _tracker(countdown_s=0.0, blend_s=0.0)
    intents = [tracker.step(i * DT_S, _sample(i * DT_S, forces=(f, 686.0 - f))).targets
               for i, f in enumerate((343.0, 30.0, 10.0, 40.0, 60.0))]  # fmt: skip
    assert [t.left_contact_intent for t in intents] == [
        ContactIntent.LANDED, ContactIntent.LANDED, ContactIntent.LIFTED,
        ContactIntent.LIFTED, ContactIntent.LANDED,
    ]  # fmt: skip
    assert intents[2].left_foot_force_n == 10.0 and intents[2].right_foot_force_n == 676.0


def _walking(t: float) -> OperatorSample:
    """The operator's COM moving forward at 0.2 m/s, the right foot lifted."""
    return _sample(t, {WAIST: [0.2 * t, 0.0, 0.0], RIGHT_FOOT: [0.0, 0.0, 0.05]}, forces=(686, 0))


def test_dropout_of_half_a_second_holds_then_resumes_smoothly():
    tracker = _tracker(countdown_s=0.0, blend_s=0.3)
    outs = _run(tracker, 0.0, 1.0, _walking)
    assert outs[-1].targets.right_contact_intent == ContactIntent.LIFTED
    before = _rows(outs[-1])
    gap = _run(tracker, 1.0, 1.5, lambda t: None)  # no frames for 0.5 s
    assert not any(o.dropout for o in gap[:49]) and all(o.dropout for o in gap[51:])
    assert gap[0].input_age_s == pytest.approx(DT_S)
    for o in gap:
        assert np.array_equal(_rows(o), before)  # held, never extrapolated
    assert gap[-1].targets.right_contact_intent == ContactIntent.LANDED  # safe intent
    assert gap[-1].targets.left_contact_intent == ContactIntent.LANDED
    back = _run(tracker, 1.5, 2.2, _walking)
    assert not back[0].dropout and back[0].accepted
    # Blended: < 0.8 m/s while catching up 0.1 m (a 0.1 m jump without the blend).
    assert _max_step_m([outs[-1], *gap, *back]) < 0.8 * DT_S
    live = INITIAL_POSES[WAIST, 0] + 0.96 * 0.2 * (2.2 - DT_S)
    assert _rows(back[-1])[WAIST, 0] == pytest.approx(live)
    # A source repeating its last sample (a replay between frames, or stalled) is no new input.
    stalled = _run(tracker, 2.2, 2.5, lambda t: _walking(2.198))
    assert stalled[-1].dropout and not stalled[-1].accepted


def test_a_dropout_holds_every_target_and_says_for_how_long():
    # A lost link while the operator stood on its left foot, COM over it, the right lifted:
    # the tracker holds all targets exactly and counts the dropout in held_s; the safe
    # posture (COM between the robot's feet) is the balance assist's, which knows them.
    tracker = _tracker(countdown_s=0.0, blend_s=0.3)
    over_left = {WAIST: [0.0, 0.1, 0.0], RIGHT_FOOT: [0.05, 0.0, 0.05]}

    def on_left(t: float) -> OperatorSample:  # calibrated standing, then over the left foot
        return _sample(t, over_left, forces=(686, 0)) if t > 0.05 else _sample(t)

    outs = _run(tracker, 0.0, 1.0, on_left)
    assert all(o.targets.held_s == 0.0 for o in outs)  # following: not held
    before = _rows(outs[-1])
    gap = _run(tracker, 1.0, 3.5, lambda t: None)
    rows = np.array([_rows(o) for o in gap])
    assert np.array_equal(rows, np.broadcast_to(before, rows.shape))
    held = np.array([o.targets.held_s for o in gap])
    ages = np.array([o.input_age_s for o in gap])
    dropout = np.array([o.dropout for o in gap])
    assert dropout[-1] and not dropout[0]
    np.testing.assert_array_equal(held[dropout], ages[dropout])  # the time since the last sample
    assert np.all(held[~dropout] == 0.0)
    assert held[-1] == pytest.approx(3.5 - DT_S - (1.0 - DT_S), abs=DT_S)
    assert gap[-1].targets.right_contact_intent == ContactIntent.LANDED
    # Input back: following resumes blended from the hold, and held_s is 0 again.
    back = _run(tracker, 3.5, 4.0, on_left)
    assert back[0].targets.held_s == 0.0
    assert _max_step_m([gap[-1], *back]) < 0.8 * DT_S
    np.testing.assert_allclose(_rows(back[-1]), before, atol=1e-9)


def test_a_tracker_teleporting_1m_is_rejected_and_held():
    tracker = _tracker(countdown_s=0.0, blend_s=0.3)
    outs = _run(tracker, 0.0, 0.5, _walking)
    held = _rows(outs[-1])
    # A glitch: the right hand reads 1 m off for 20 ms.
    glitch = _run(tracker, 0.5, 0.52, lambda t: _sample(t, {RIGHT_HAND: [1.0, 0.0, 0.0]}))
    assert all(o.rejection is not None and o.rejection.kind == "teleport" for o in glitch)
    assert glitch[0].rejection.field == "right_hand.position"
    assert glitch[-1].rejected == {"invalid": 0, "teleport": 10, "stale": 0, "future": 0}
    for o in glitch:
        np.testing.assert_array_equal(_rows(o), held)
    after = _run(tracker, 0.52, 0.8, _walking)
    assert after[0].accepted and not after[0].dropout
    # Shorter than the dropout timeout: not blended; the step is the motion missed meanwhile.
    assert _max_step_m([*glitch, *after]) < 0.96 * 0.2 * (0.02 + DT_S) + 1e-9
    # It stays 1 m off: rejected, a dropout (held, feet down), then taken after
    # (1 − 0.3 m) / 2 m/s = 0.35 s and blended in.
    far = _run(tracker, 0.8, 1.8, lambda t: _sample(t, {RIGHT_HAND: [1.0, 0.0, 0.0]}))
    first = next(i for i, o in enumerate(far) if o.accepted)
    assert first * DT_S == pytest.approx(0.35, abs=0.01)
    assert far[first - 1].dropout and far[first - 1].targets.right_contact_intent == 1
    assert _max_step_m(far) < 1.6 * 0.96 * DT_S / 0.3
    assert _rows(far[-1])[RIGHT_HAND, 0] == pytest.approx(INITIAL_POSES[RIGHT_HAND, 0] + 0.96)


def test_nan_and_malformed_samples_are_rejected_and_held():
    tracker = _tracker(countdown_s=0.0, blend_s=0.0)
    outs = _run(tracker, 0.0, 0.1, _walking)
    held = _rows(outs[-1])
    bad = []
    for i, change in enumerate(("nan", "inf", "quaternion", "force")):
        s = _walking(0.1 + i * DT_S)
        if change == "nan":
            s.poses[0, 0] = np.nan
        elif change == "inf":
            s.poses[LEFT_HAND, 5] = np.inf
        elif change == "quaternion":
            s.poses[RIGHT_FOOT, 3:] = [0.0, 0.0, 0.0, 1.1]
        else:
            s = OperatorSample(s.t_s, s.poses, -5.0, 700.0)
        bad.append(tracker.step(s.t_s, s))
    assert [o.rejection.field for o in bad] == [
        "head.position", "left_hand.orientation", "right_foot.orientation", "left_foot_force_n",
    ]  # fmt: skip
    assert bad[-1].rejected == {"invalid": 4, "teleport": 0, "stale": 0, "future": 0}
    for o in bad:
        np.testing.assert_array_equal(_rows(o), held)
        assert np.isfinite(_rows(o)).all()
    # NaN poses for 0.5 s: a dropout, held; then recovery.
    nan_sample = _walking(0.2)
    nan_sample.poses[:, :] = np.nan
    nans = _run(tracker, 0.2, 0.7, lambda t: OperatorSample(t, nan_sample.poses, 0.0, 0.0))
    assert nans[-1].dropout and nans[-1].rejected["invalid"] == 4 + 250
    assert np.isfinite(np.array([_rows(o) for o in nans])).all()
    back = _run(tracker, 0.7, 0.8, _walking)
    assert back[0].accepted and not back[-1].dropout


def test_hold_and_idle_modes():
    tracker = _tracker(countdown_s=0.1, blend_s=0.1)
    outs = _run(tracker, 0.0, 0.5, _walking)
    assert outs[-1].phase == TrackerPhase.SYNC
    tracker.set_mode(TrackerMode.HOLD, 0.5)
    hold = _run(tracker, 0.5, 0.7, _walking)
    assert all(o.phase == TrackerPhase.HOLD for o in hold)
    assert all(np.array_equal(_rows(o), _rows(outs[-1])) for o in hold)
    assert hold[-1].targets.right_contact_intent == ContactIntent.LANDED
    tracker.set_mode(TrackerMode.SYNC, 0.7)
    resumed = _run(tracker, 0.7, 1.0, _walking)
    assert resumed[-1].phase == TrackerPhase.SYNC and resumed[-1].blend_ratio == 1.0
    assert _max_step_m([hold[-1], *resumed]) < 0.01
    tracker.set_mode(TrackerMode.IDLE, 1.0)
    idle = _run(tracker, 1.0, 1.2, _walking)
    assert idle[-1].phase == TrackerPhase.IDLE and tracker.operator_initial is None
    np.testing.assert_allclose(_rows(idle[-1]), INITIAL_POSES, atol=1e-12)
    tracker.set_mode(TrackerMode.SYNC, 1.2)  # a new countdown and a new initial pose
    again = _run(tracker, 1.2, 1.5, _walking)
    assert again[0].phase == TrackerPhase.COUNTDOWN and again[-1].phase == TrackerPhase.SYNC
    np.testing.assert_allclose(tracker.operator_initial.com_position_m[0], 0.2 * 1.3, atol=0.01)


def test_a_sample_from_the_future_is_rejected_and_does_not_blind_the_tracker():
    """A clock that jumps 20 s ahead once: that sample is rejected, the next real ones are used.

    Accepted, it would have hidden every real sample for 20 s (all older than
    it) and widened the teleport guard by 20 s x max tracker speed.
    """
    tracker = _tracker(countdown_s=0.0, blend_s=0.3)
    _run(tracker, 0.0, 0.5, _walking)
    jumped = tracker.step(0.5, _sample(20.5, {RIGHT_HAND: [3.0, 0.0, 0.0]}))
    assert jumped.rejection is not None and jumped.rejection.kind == "future"
    assert jumped.rejected["future"] == 1 and not jumped.accepted
    after = _run(tracker, 0.502, 0.6, _walking)
    assert all(o.accepted and not o.dropout for o in after)
    assert after[-1].rejected == {"invalid": 0, "teleport": 0, "stale": 0, "future": 1}


def test_older_samples_are_stale_and_a_repeated_sample_is_no_new_data():
    tracker = _tracker(countdown_s=0.0, blend_s=0.3)
    outs = _run(tracker, 0.0, 0.5, _walking)
    newest = _walking(0.498)
    repeat = tracker.step(0.5, newest)  # the same sample again: nothing new, nothing rejected
    assert not repeat.accepted and repeat.rejection is None
    # Reordered: samples of 10 and 20 ms ago arrive now.
    for k, lag_s in enumerate((0.010, 0.020)):
        out = tracker.step(0.502 + k * DT_S, _walking(0.498 - lag_s))
        assert out.rejection is not None and out.rejection.kind == "stale"
        np.testing.assert_array_equal(_rows(out), _rows(outs[-1]))
    assert out.rejected["stale"] == 2
    assert tracker.step(0.506, _walking(0.506)).accepted


def test_the_sync_countdown_counts_from_the_mode_switch():
    # /teleop/set_mode SYNC at 1.0 s; the next cycle runs 0.05 s later: 0.05 s of the
    # 0.1 s countdown are already gone (the operator's "3, 2, 1" started at the switch).
    tracker = _tracker(countdown_s=0.1, blend_s=0.1)
    _run(tracker, 0.0, 0.5, _walking)
    tracker.set_mode(TrackerMode.IDLE, 0.5)
    _run(tracker, 0.5, 1.0, _walking)
    tracker.set_mode(TrackerMode.SYNC, 1.0)
    out = tracker.step(1.05, _walking(1.05))
    assert out.phase == TrackerPhase.COUNTDOWN
    assert out.countdown_remaining_s == pytest.approx(0.05)


def test_before_any_sample_the_targets_carry_no_foot_force():
    out = _tracker().step(0.0, None)
    assert (out.targets.left_foot_force_n, out.targets.right_foot_force_n) == (0.0, 0.0)


def test_a_sample_without_a_finite_time_is_rejected_as_invalid():
    tracker = _tracker(countdown_s=0.0)
    out = tracker.step(0.0, _sample(math.nan))
    assert out.rejection is not None and out.rejection.kind == "invalid"
    assert (out.rejection.field, out.rejection.reason) == ("t_s", "non-finite time")


def test_hold_reports_no_countdown_and_a_finished_blend():
    tracker = _tracker(countdown_s=0.1, blend_s=0.1)
    _run(tracker, 0.0, 0.3, _walking)
    tracker.set_mode(TrackerMode.HOLD, 0.3)
    out = tracker.step(0.302, _walking(0.302))
    assert out.phase == TrackerPhase.HOLD
    assert (out.countdown_remaining_s, out.blend_ratio) == (0.0, 1.0)
