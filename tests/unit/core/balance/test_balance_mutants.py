"""Behaviour the mutation run of ``core/balance`` showed the other tests leave unchecked.

Each test pins one documented behaviour that a surviving mutant changed
(mutmut 3.10, sample of 150, seed 0); the mapping and the equivalent
mutants are in the mutation notes, not here. Scenarios reuse the helpers of
the neighbouring balance tests and stay short (a few hundred cycles at most).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from balance_invariants import Run, check_run
from test_balance_assist import DT, STAND, standing
from test_balance_com_limiter import hulls
from test_balance_swing_foot import BOTH_DOWN, OVER_LEFT, REGIONS, L, S, W, lifted_right

from tablis_teleop.benchmarks.balance import make_targets
from tablis_teleop.core.balance.assist import BalanceAssist, BalanceConfig, MeasuredContacts
from tablis_teleop.core.balance.com_limiter import ComLimiter, LimitMode, velocity_scale
from tablis_teleop.core.balance.support_region import ConvexPolygon
from tablis_teleop.core.balance.workspace import (
    RotationLimits,
    limit_step_reach,
    limit_yaw_tilt,
    quat_from_yaw,
)
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.types import ContactIntent, FootMode, Pose, WholeBodyTargets

# Feet at y = -0.1 (right) and +0.1 (left); the operator stands over the left foot and the
# smoothed and measured ZMP are given there, so the right foot may lift at once.
FEET = ((0.0, -0.1, 0.0), (0.0, 0.1, 0.0))
OVER_LEFT_COM = (0.0, 0.1, 0.9)
ZMP_LEFT = (0.0, 0.1)


def _lift_right_over_left(assist, height_m=0.1, cycles=60, contacts=None):
    """Stand over the left foot, then lift the right one for ``cycles``; returns (t, lift)."""
    stand = make_targets(OVER_LEFT_COM, *FEET)
    t = 0.0
    for _ in range(5):
        t += DT
        assist.step(t, DT, stand, ZMP_LEFT, ZMP_LEFT, contacts)
    right_up = (FEET[0][0], FEET[0][1], height_m)
    lift = make_targets(OVER_LEFT_COM, right_up, FEET[1], right_force_n=0.0)
    for _ in range(cycles):
        t += DT
        _, state = assist.step(t, DT, lift, ZMP_LEFT, ZMP_LEFT, contacts)
    assert state.foot_modes[0] == FootMode.SWING and state.foot_height_m[0] > 0.02
    return t, lift


# ------------------------------------------------------------------ input validation
def test_non_finite_time_is_rejected_naming_t_s():
    """Errors name the bad key and say why: a NaN cycle time is reported as t_s, non-finite."""
    assist = BalanceAssist()
    with pytest.raises(InputRejected) as err:
        assist.step(math.nan, DT, STAND, None)
    assert err.value.field == "t_s"
    assert "non-finite time" in str(err.value)


@pytest.mark.parametrize("bad_dt", [0.0, -DT, math.inf])
def test_bad_cycle_length_is_rejected_naming_dt_s(bad_dt):
    """Errors name the bad key and say why: a zero, negative or infinite dt is reported as dt_s."""
    assist = BalanceAssist()
    with pytest.raises(InputRejected) as err:
        assist.step(DT, bad_dt, STAND, None)
    assert err.value.field == "dt_s"
    assert "dt must be finite and >= 1e-6 s" in str(err.value)


def test_targets_given_as_lists_or_integer_arrays_are_accepted_like_float_arrays():
    """Poses built from plain lists or int arrays must be converted, not rejected as malformed."""
    exact = make_targets((0.0, 0.0, 1.0), (0.0, -0.1, 0.0), (0.0, 0.1, 0.0))
    as_lists = dataclasses.replace(
        exact,
        **{
            name: Pose(pose.position_m.tolist(), pose.quaternion_xyzw.tolist())
            for name in WholeBodyTargets.POSE_FIELDS
            for pose in (getattr(exact, name),)
        },
    )
    as_ints = dataclasses.replace(exact, com=Pose(np.array([0, 0, 1]), np.array([0, 0, 0, 1])))
    ref, _ = standing(BalanceAssist(), 3, targets=exact)
    for targets in (as_lists, as_ints):
        out, state = standing(BalanceAssist(), 3, targets=targets)
        assert state.counters.rejected_inputs == 0
        for name in WholeBodyTargets.POSE_FIELDS:
            np.testing.assert_array_equal(
                getattr(out, name).position_m, getattr(ref, name).position_m
            )


def test_quaternions_slightly_off_unit_norm_come_out_normalised():
    """Inputs within the norm tolerance are accepted; every assisted pose must be a unit quaternion."""
    scale = 1.0005  # inside QUATERNION_NORM_TOLERANCE (1e-3)
    fields = {
        name: Pose(pose.position_m, pose.quaternion_xyzw * scale)
        for name in WholeBodyTargets.POSE_FIELDS
        for pose in (getattr(STAND, name),)
    }
    targets = dataclasses.replace(STAND, **fields)
    out, state = standing(BalanceAssist(), 5, targets=targets)
    assert state.counters.rejected_inputs == 0
    for name in WholeBodyTargets.POSE_FIELDS:
        q = getattr(out, name).quaternion_xyzw
        assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-12), name


# ------------------------------------------------------------------ start-up and feedback
def test_foot_lifted_at_start_up_is_held_for_landing_from_the_first_cycle():
    """The latch set at reset holds a foot the operator lifts before standing on it: LOCKED at once."""
    lifted = make_targets((0.0, 0.0, 0.9), (0.0, -0.1, 0.1), (0.0, 0.1, 0.0), right_force_n=0.0)
    assist = BalanceAssist()
    modes = [assist.step((k + 1) * DT, DT, lifted, None)[1].foot_modes for k in range(3)]
    assert modes == [(FootMode.LOCKED_FOR_LANDING, FootMode.SUPPORT)] * 3


def test_own_zmp_estimate_of_a_standing_robot_is_under_its_com():
    """Without a smoothed ZMP the LIPM estimate is used: at rest (no acceleration) it is the COM."""
    assist = BalanceAssist()
    for n in (2, 3):
        _, state = standing(assist, 1, t0=(n - 1) * DT)
        assert state.zmp_ref_is_estimate
        np.testing.assert_allclose(state.zmp_ref_xy, state.com_m[:2], atol=1e-9)


def test_rejected_feedback_is_counted_in_every_cycle():
    """feedback_rejected counts since construction: two cycles with a bad ZMP count two."""
    assist = BalanceAssist()
    standing(assist, 5)
    assist.step(6 * DT, DT, STAND, [math.nan, 0.0])
    _, state = assist.step(7 * DT, DT, STAND, [math.nan, 0.0])
    assert state.counters.feedback_rejected == 2


# ------------------------------------------------------------------ feet
def test_descending_foot_felt_by_the_force_sensor_is_in_contact_at_once():
    """A landing foot the sensor feels (floor higher than expected) is in contact, not only near z=0."""
    cfg = BalanceConfig()
    assist = BalanceAssist(cfg)
    swinging = MeasuredContacts(right_in_contact=False, left_in_contact=True)
    t, _ = _lift_right_over_left(assist, contacts=swinging)
    down = make_targets(OVER_LEFT_COM, *FEET)  # the operator puts the right foot down
    felt = MeasuredContacts(right_in_contact=True, left_in_contact=True)
    out, state = assist.step(t + DT, DT, down, ZMP_LEFT, ZMP_LEFT, felt)
    assert state.foot_height_m[0] > cfg.contact_height_m  # still above the expected floor
    assert state.foot_in_contact == (True, True)
    assert state.foot_modes[0] == FootMode.SUPPORT
    assert out.right_contact_intent == ContactIntent.LANDED


def test_input_timeout_lands_the_swing_foot_without_an_operator_lift_or_a_forced_landing():
    """Timed out, the operator's intent is unknown: no foot counts as lifted, landing is not forced."""
    assist = BalanceAssist(BalanceConfig(input_timeout_s=0.1))  # 50 cycles, to keep it short
    t, _ = _lift_right_over_left(assist, height_m=0.03)
    timed_out = []
    for k in range(1, 400):
        _, state = assist.step_without_input(t + k * DT, DT, ZMP_LEFT, ZMP_LEFT)
        if state.input_timed_out:
            timed_out.append(state)
    assert timed_out and timed_out[-1].foot_modes == (FootMode.SUPPORT, FootMode.SUPPORT)
    assert timed_out[-1].foot_in_contact == (True, True)
    for state in timed_out:
        assert state.operator_foot_lifted == (False, False)
        assert state.foot_modes[0] in (FootMode.LANDING, FootMode.SUPPORT)
    assert timed_out[-1].counters.forced_landings == 0


def _swing_back_behind_the_com(target_x: float = -0.1, cycles: int = 120):
    """COM over the inner front corner of the left foot, kept in the PSR by the right foot ahead.

    The right foot (0.1 m ahead) is lifted and swung straight back, without turning: the PSR
    would leave the COM behind once the foot is behind x = 0.0288 m (the COM hull's edge from
    the right foot's front inner corner to the left foot's front outer corner passes the COM).
    """
    cfg = BalanceConfig()
    assist = BalanceAssist(cfg)
    com = (0.10, 0.07, 0.9)  # 0.01 m inside the left safe region: no extended-DCM landing
    right, left = (0.1, -0.1, 0.0), (0.0, 0.1, 0.0)
    run, t = Run(), 0.0

    def cycle(targets):
        nonlocal t
        t += DT
        out, state = assist.step(t, DT, targets, ZMP_LEFT, ZMP_LEFT)
        run.outputs.append(out)
        run.states.append(state)
        run.dts.append(DT)

    for _ in range(10):
        cycle(make_targets(com, right, left))
    for _ in range(100):
        cycle(make_targets(com, (0.1, -0.1, 0.1), left, right_force_n=0.0))
    assert run.states[-1].foot_modes[0] == FootMode.SWING
    lifted_at = len(run.states)
    back = make_targets(com, (target_x, -0.1, 0.1), left, right_force_n=0.0)
    for _ in range(cycles):
        cycle(back)
    return cfg, run, lifted_at


def test_swing_foot_moving_straight_back_is_held_where_the_psr_still_holds_the_com():
    """A swing step without a turn that would leave the COM outside the PSR is shortened (held)."""
    cfg, run, _ = _swing_back_behind_the_com()
    check_run(cfg, run, rebuild_every=20)  # COM, CCM and extended DCM inside by their margins
    last = run.states[-1]
    assert last.foot_modes[0] == FootMode.SWING
    assert last.feasible and last.counters.infeasible == 0
    np.testing.assert_allclose(last.com_m[:2], [0.10, 0.07], atol=1e-9)  # the COM stays put
    # Held at the edge (bisection of the last 1.6 mm step: within 1e-5 m), not at the target.
    assert run.outputs[-1].right_foot.position_m[0] == pytest.approx(0.02875, abs=1e-4)
    assert run.outputs[-1].right_foot.position_m[1] == pytest.approx(-0.1, abs=1e-12)
    assert last.counters.swing_step_held > 0


def test_held_swing_step_never_moves_the_foot_away_from_its_target():
    """Holding shortens a step (a fraction in [0, 1] of it); it never sends the foot backward."""
    _, run, lifted_at = _swing_back_behind_the_com()
    xs = [out.right_foot.position_m[0] for out in run.outputs[lifted_at - 1 :]]
    steps = np.diff(xs)
    assert np.all(steps <= 1e-15), steps.max()  # the target is behind: x never increases
    assert run.states[-1].counters.swing_step_held > 0


# ------------------------------------------------------------------ COM limiter
def test_velocity_scale_keeps_the_dcm_bound_when_its_region_lies_ahead_of_the_origin():
    """Documented: if the intervals do not meet, the DCM and COM bounds are kept, the CCM one given up.

    The limiter's own hulls are nested (the origin inside all three or none); this calls the
    public function with a DCM region that only a faster COM reaches.
    """
    omega, dt = 1.0 / 0.3, 0.002  # 1/omega = 0.3 s: extended DCM at o + s v 0.302
    square = ConvexPolygon([(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)])
    dcm = ConvexPolygon(
        [(0.151, -0.1), (0.2416, -0.1), (0.2416, 0.1), (0.151, 0.1)]
    )  # s in [.5, .8]
    ccm = ConvexPolygon([(-0.0894, -1.0), (1.0, -1.0), (1.0, 1.0), (-0.0894, 1.0)])  # s <= 0.3
    s, feasible = velocity_scale((0.0, 0.0), (1.0, 0.0), dt, omega, 0.0, dcm, ccm, square)
    assert not feasible  # no s meets the DCM and the CCM bound together
    assert dcm.contains((s * (dt + 1.0 / omega), 0.0))  # the DCM bound is kept ...
    assert s == pytest.approx(0.5)  # ... at the end nearest to the CCM interval


@pytest.mark.parametrize("mode", [LimitMode.NONE, LimitMode.LPF_ONLY])
def test_variants_without_the_limit_never_report_the_output_guard(mode):
    """The output guard belongs to dcm_ccm_lpf; the raw and LPF-only variants never report it."""
    dcm_hull, ccm_hull, com_hull = hulls()
    limiter = ComLimiter(mode)
    limiter.reset([0.0, 0.0, 0.9])
    for _ in range(5):
        out = limiter.step([0.5, 0.4, 0.8], 0.002, 0.0, 0.0, dcm_hull, ccm_hull, com_hull)
        assert not out.guard_active and out.feasible and not out.limited


def test_target_outside_the_com_hull_counts_as_limited_even_at_full_speed():
    """Limited means "velocity reduced or target clamped": a clamped target is limited at s = 1."""
    dcm_hull, ccm_hull, com_hull = hulls()
    edge = com_hull.nearest_point((0.0, 1.0))  # top edge of the COM hull, over the left foot
    limiter = ComLimiter(LimitMode.DCM_CCM_LPF)
    limiter.reset([edge[0], edge[1], 0.9])
    out = limiter.step([0.0, 1.0, 0.9], 0.002, 0.0, 0.0, dcm_hull, ccm_hull, com_hull)
    assert out.velocity_scale == 1.0  # already at the clamped target: nothing to slow down
    assert out.limited


def test_velocity_scale_reports_the_fraction_of_the_commanded_velocity_kept():
    """velocity_scale is 1 for a small step inside the PSR and in (0, 1) for a limited jump."""
    dcm_hull, ccm_hull, com_hull = hulls()
    limiter = ComLimiter(LimitMode.DCM_CCM_LPF)
    limiter.reset([0.0, 0.0, 0.9])
    out = limiter.step([0.0, 0.0001, 0.9], 0.002, 0.0, 0.0, dcm_hull, ccm_hull, com_hull)
    assert out.velocity_scale == 1.0 and not out.limited
    out = limiter.step([0.0, 0.1, 0.9], 0.002, 0.0, 0.0, dcm_hull, ccm_hull, com_hull)
    assert isinstance(out.velocity_scale, float)
    assert 0.0 < out.velocity_scale < 1.0 and out.limited


# ------------------------------------------------------------------ support region
def test_hull_of_a_long_point_list_matches_the_hull_of_the_same_array():
    """from_points takes a list of (x, y) of any length (more than 16 points go the array way)."""
    angles = np.linspace(0.0, 2.0 * math.pi, 40, endpoint=False)
    ring = [(0.3 * math.cos(a), 0.2 * math.sin(a)) for a in angles] + [(0.0, 0.0), (0.1, 0.05)]
    from_list = ConvexPolygon.from_points(ring)
    from_array = ConvexPolygon.from_points(np.array(ring))
    assert len(from_list.vertices) == 40
    assert from_list.area_m2 == pytest.approx(from_array.area_m2, rel=1e-12)
    for vertex in from_array.vertex_list:
        assert abs(from_list.signed_distance(vertex)) < 1e-12


def test_point_a_rounding_error_outside_an_edge_counts_as_on_it():
    """ray_interval: within _ON_EDGE_M outside an edge, a ray may not go further out, only in."""
    square = ConvexPolygon([(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)])
    on_edge = (1.0 + 5e-13, 0.0)
    lo, hi = square.ray_interval(on_edge, (1.0, 0.0))  # outward
    assert hi == 0.0 and lo == pytest.approx(-2.0)
    lo, hi = square.ray_interval(on_edge, (-1.0, 0.0))  # inward
    assert lo == 0.0 and hi == pytest.approx(2.0)


# ------------------------------------------------------------------ swing-foot machine
def test_forced_landings_are_counted_as_events():
    """forced_landings counts every forced landing since construction, not only whether one happened."""
    m = lifted_right()
    air = (False, True)
    toward = (0.0, 0.03)  # extended DCM leaves the left foot toward the right one
    assert m.decide((True, False), air, REGIONS, OVER_LEFT, None, toward) == (L, S)
    assert m.touch_down(BOTH_DOWN, (True, False)) == (L, S)
    assert m.decide((False, False), BOTH_DOWN, REGIONS, OVER_LEFT, None, OVER_LEFT) == (S, S)
    assert m.decide((True, False), BOTH_DOWN, REGIONS, OVER_LEFT, None, OVER_LEFT) == (W, S)
    assert m.decide((True, False), air, REGIONS, OVER_LEFT, None, toward) == (L, S)
    assert m.forced_landings == 2


# ------------------------------------------------------------------ workspace
def test_clamped_foot_yaw_is_relative_to_the_com_heading():
    """limit_yaw_tilt clamps yaw - heading and returns the absolute yaw heading + clamped value."""
    limits = RotationLimits.from_degrees(yaw=(-20.0, 20.0))
    heading = 1.0
    for asked, kept in ((40.0, 20.0), (-35.0, -20.0)):
        yaw, tx, ty, clamped = limit_yaw_tilt(
            quat_from_yaw(heading + math.radians(asked)), limits, heading
        )
        assert clamped and (tx, ty) == (0.0, 0.0)
        assert yaw == pytest.approx(heading + math.radians(kept), abs=1e-12)


def test_crossing_foot_pushed_back_keeps_its_forward_offset():
    """Only the lateral offset is pushed out to the separation; d_x is kept while within reach."""
    for x in (0.05, 0.0, -0.08):
        xy, reach, crossing = limit_step_reach((x, -0.1), (0.0, 0.0), 0.0, True, 0.25, 0.16)
        assert crossing and not reach
        assert xy == pytest.approx((x, 0.16), abs=1e-12)
