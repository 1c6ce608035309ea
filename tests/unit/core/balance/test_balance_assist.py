import dataclasses
import math

import numpy as np
import pytest
from balance_invariants import check_run, run_stream

from tablis_teleop.benchmarks.balance import Segment, make_targets, stream
from tablis_teleop.core.balance.assist import (
    BalanceAssist,
    BalanceConfig,
    MeasuredContacts,
)
from tablis_teleop.core.config import config_from_mapping
from tablis_teleop.core.errors import ConfigError, InputRejected
from tablis_teleop.core.types import (
    BalanceState,
    ContactIntent,
    FloorHeights,
    FootMode,
    LimbWrench,
    LimbWrenches,
    Pose,
)

DT = 0.002
STAND = make_targets((0.0, 0.0, 0.9), (0.0, -0.1, 0.0), (0.0, 0.1, 0.0))


def standing(assist, n=50, t0=0.0, targets=STAND):
    out = state = None
    for k in range(n):
        out, state = assist.step(t0 + (k + 1) * DT, DT, targets, None)
    return out, state


def test_config_defaults_follow_the_thesis_and_impl():
    cfg = BalanceConfig()
    assert (cfg.sole_x_min_m, cfg.sole_x_max_m, cfg.sole_y_min_m, cfg.sole_y_max_m) == (
        -0.10,
        0.13,
        -0.08,
        0.06,
    )
    insets = (
        cfg.safe_inset_front_m,
        cfg.safe_inset_back_m,
        cfg.safe_inset_inner_m,
        cfg.safe_inset_outer_m,
    )
    assert insets == (0.02, 0.01, 0.02, 0.01)
    assert (cfg.dcm_margin_m, cfg.ccm_margin_m) == (0.001, 0.01)
    assert (cfg.com_cutoff_hz, cfg.com_filter_q, cfg.max_landing_speed_mps) == (1.0, 0.5, 0.4)
    assert (cfg.unknown_terrain_landing_speed_mps, cfg.unknown_terrain_com_cutoff_hz) == (0.1, 0.4)
    assert (cfg.step_reach_max_m, cfg.foot_separation_min_m, cfg.swing_height_max_m) == (
        0.25,
        0.16,
        0.5,
    )
    assert (cfg.contact_lift_force_n, cfg.contact_land_force_n, cfg.contact_height_m) == (
        20.0,
        50.0,
        0.005,
    )
    assert cfg.limit_mode == "dcm_ccm_lpf"


def test_config_from_yaml_mapping_and_validation():
    talos = {
        "sole_x_min_m": -0.09,
        "sole_x_max_m": 0.12,
        "sole_y_min_m": -0.07,
        "sole_y_max_m": 0.07,
    }
    cfg = config_from_mapping(BalanceConfig, {**talos, "limit_mode": "lpf_only"}, "talos.yaml")
    assert cfg.sole_y_max_m == 0.07 and cfg.limit_mode == "lpf_only"
    BalanceAssist(cfg)  # builds with other sole dimensions
    with pytest.raises(ConfigError, match="unknown key"):
        config_from_mapping(BalanceConfig, {"dcm_margin": 0.0}, "x.yaml")
    with pytest.raises(ConfigError, match="not one of"):
        config_from_mapping(BalanceConfig, {"limit_mode": "fast"}, "x.yaml")
    bad = [
        {"ccm_margin_m": 0.0005},  # below the DCM margin
        {"com_margin_m": 0.01},  # not deeper than the CCM hull
        {"contact_lift_force_n": 60.0},
        {"sole_x_max_m": -0.05},  # sole shorter than its insets
        {"dcm_margin_m": -1.0},
        {"max_dt_s": 0.2},  # longer than sqrt(h_min / g)
        {"gravity_mps2": math.nan},
    ]
    for values in bad:
        with pytest.raises(ConfigError) as err:
            BalanceConfig(**values)
        assert err.value.source == "BalanceConfig"


def test_first_cycle_initialises_and_standing_is_still():
    assist = BalanceAssist()
    out, state = standing(assist, 200)
    np.testing.assert_allclose(out.com.position_m, [0.0, 0.0, 0.9], atol=1e-12)
    assert state.foot_modes == (FootMode.SUPPORT, FootMode.SUPPORT)
    assert out.right_contact_intent == out.left_contact_intent == ContactIntent.LANDED
    assert not state.com_limited and state.counters.rejected_inputs == 0
    assert state.dcm_margin_m > 0.05 and state.ccm_margin_m > 0.05
    assert state.psr_polygon_xy.shape[1] == 2 and len(state.psr_polygon_xy) >= 4


def test_unusable_input_is_rejected_counted_and_changes_nothing():
    assist, twin = BalanceAssist(), BalanceAssist()
    standing(assist)
    standing(twin)
    nan_com = dataclasses.replace(STAND, com=Pose.of((math.nan, 0.0, 0.9)))
    long_q = dataclasses.replace(STAND, head=Pose(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.1])))
    t = 51 * DT
    for bad, field in ((nan_com, "com.position"), (long_q, "head.orientation")):
        with pytest.raises(InputRejected) as err:
            assist.step(t, DT, bad, None)
        assert err.value.field == field
    with pytest.raises(InputRejected, match="not after"):
        assist.step(50 * DT, DT, STAND, None)  # same time as the last cycle
    with pytest.raises(InputRejected):
        assist.step(math.inf, DT, STAND, None)
    with pytest.raises(InputRejected):
        assist.step(t, 0.0, STAND, None)
    assert assist.counters.rejected_inputs == 5
    moving = make_targets((0.05, 0.05, 0.9), (0.0, -0.1, 0.0), (0.0, 0.1, 0.0))
    a, sa = assist.step(t, DT, moving, None)
    b, _ = twin.step(t, DT, moving, None)
    np.testing.assert_array_equal(a.com.position_m, b.com.position_m)
    assert sa.counters.rejected_inputs == 5


def test_without_input_before_any_sample_is_rejected():
    with pytest.raises(InputRejected, match="no operator input"):
        BalanceAssist().step_without_input(0.1, DT, None)


def test_bad_feedback_is_dropped_and_counted():
    assist = BalanceAssist()
    standing(assist, 5)
    _, state = assist.step(6 * DT, DT, STAND, [math.nan, 0.0], measured_zmp=[0.0, math.inf])
    assert state.zmp_ref_is_estimate and state.zmp_measured_xy is None
    assert state.counters.feedback_rejected == 2


def test_foot_far_below_the_floor_is_clamped_and_counted():
    assist = BalanceAssist()
    deep = make_targets((0.0, 0.0, 0.9), (0.0, -0.1, -0.5), (0.0, 0.1, -0.3))
    out, state = standing(assist, 20, targets=deep)
    assert out.right_foot.position_m[2] == 0.0 and out.left_foot.position_m[2] == 0.0
    assert state.counters.feet_below_floor_clamped == 40


def test_hand_and_head_targets_beyond_reach_are_pulled_in_and_counted():
    # The rogue publisher of issue 18 lifted a hand target to 8.7 m: nothing that far
    # may reach the IK. A target inside the reach passes unchanged.
    cfg = BalanceConfig()
    assist = BalanceAssist(cfg)
    out, state = standing(assist, 5)
    assert state.counters.reach_clamped == 0
    inside = out.left_hand.position_m.copy()
    rogue = dataclasses.replace(
        STAND,
        left_hand=Pose.of((0.3, 0.3, 8.7)),
        head=Pose.of((0.0, -5.0, 0.9)),
    )
    out, state = standing(assist, 10, 5 * DT, rogue)
    com = np.asarray(STAND.com.position_m)
    to_hand = out.left_hand.position_m - com
    # The assisted hands ride on the assisted torso (a small shift at most).
    assert np.linalg.norm(to_hand) == pytest.approx(cfg.hand_reach_max_m, abs=0.02)
    asked = np.array([0.3, 0.3, 8.7]) - com
    assert to_hand / np.linalg.norm(to_hand) == pytest.approx(
        asked / np.linalg.norm(asked), abs=0.02
    )
    assert np.linalg.norm(out.head.position_m - com) == pytest.approx(
        cfg.head_reach_max_m, abs=0.02
    )
    assert out.right_hand.position_m[2] == pytest.approx(inside[2], abs=0.02)  # untouched
    assert state.counters.reach_clamped == 20  # two targets per cycle, 10 cycles


def test_crossing_feet_are_clamped_and_counted():
    assist = BalanceAssist()
    standing(assist)
    # Weight on the right foot, then the left foot is lifted and swung across the right one.
    over_right = make_targets((0.0, -0.1, 0.9), (0.0, -0.1, 0.0), (0.0, 0.1, 0.0))
    standing(assist, 1500, 50 * DT, over_right)
    t = 1550 * DT
    crossing = make_targets((0.0, -0.1, 0.9), (0.0, -0.1, 0.0), (0.05, -0.3, 0.1), left_force_n=0.0)
    for k in range(600):
        out, state = assist.step(t + (k + 1) * DT, DT, crossing, None)
    assert FootMode.SWING in state.foot_modes or state.counters.forced_landings > 0
    lateral = out.left_foot.position_m[1] - out.right_foot.position_m[1]
    assert lateral >= 0.16 - 1e-9
    assert state.counters.crossing_feet_clamped > 0


def test_input_timeout_returns_com_to_the_middle_and_lands_both_feet():
    cfg = BalanceConfig()
    assist = BalanceAssist(cfg)
    samples = list(
        stream([Segment("square", 1.5, amplitude_m=0.09, frequency_hz=0.4, foot_height_m=0.15)])
    )
    run_stream(assist, samples)  # ends with the right foot in the air
    t = len(samples) * DT
    assist.step_without_input(t + DT, DT, None)
    assert not assist.last_state.input_timed_out  # within the timeout: last sample held
    for k in range(2, 2500):
        out, state = assist.step_without_input(t + k * DT, DT, None)
    assert state.input_timed_out and state.counters.timed_out > 0
    assert state.foot_modes == (FootMode.SUPPORT, FootMode.SUPPORT)
    assert max(state.foot_height_m) == pytest.approx(0.0, abs=1e-9)
    middle = 0.5 * (out.right_foot.position_m[:2] + out.left_foot.position_m[:2])
    np.testing.assert_allclose(out.com.position_m[:2], middle, atol=0.02)
    # Input comes back: the COM moves on without a jump.
    before = out.com.position_m.copy()
    out, _ = assist.step(
        t + 2500 * DT, DT, make_targets((0.0, 0.08, 0.9), (0, -0.1, 0), (0, 0.1, 0)), None
    )
    assert np.linalg.norm(out.com.position_m - before) < 1e-3


def _held_after_a_stop_mid_swing(held: bool):
    """Operator over the left foot, right foot up and ahead; then the tracker holds that."""
    assist = BalanceAssist()
    standing(assist, 250)
    t = 250 * DT
    over_left = make_targets((0.0, 0.1, 0.9), (0.1, -0.1, 0.1), (0.0, 0.1, 0.0), right_force_n=0.0)
    for _ in range(750):
        t += DT
        out, state = assist.step(t, DT, over_left, None)
    assert state.foot_modes[0] != FootMode.SUPPORT  # the right foot is in the air
    for k in range(2000):  # 4 s of held targets, both intents LANDED (the tracker's hold)
        t += DT
        targets = dataclasses.replace(
            over_left,
            right_contact_intent=ContactIntent.LANDED,
            left_contact_intent=ContactIntent.LANDED,
            held_s=(0.1 + k * DT) if held else 0.0,
        )
        out, state = assist.step(t, DT, targets, None)
    return assist, t, out, state


def test_targets_held_past_the_timeout_get_the_safe_stance_between_the_robots_feet():
    assist, t, out, state = _held_after_a_stop_mid_swing(held=True)
    assert state.input_timed_out and state.counters.timed_out > 0
    assert state.foot_modes == (FootMode.SUPPORT, FootMode.SUPPORT)
    assert max(state.foot_height_m) == pytest.approx(0.0, abs=1e-9)
    middle = 0.5 * (out.right_foot.position_m[:2] + out.left_foot.position_m[:2])
    np.testing.assert_allclose(out.com.position_m[:2], middle, atol=0.02)
    # The operator is back (the same pose, no longer held): no jump of the COM or the hands.
    back = make_targets((0.0, 0.1, 0.9), (0.1, -0.1, 0.0), (0.0, 0.1, 0.0))  # right foot down
    for k in range(1, 6):
        previous = out
        out, state = assist.step(t + k * DT, DT, back, None)
        assert not state.input_timed_out
        for limb in ("com", "right_hand", "left_hand", "head"):
            step = getattr(out, limb).position_m - getattr(previous, limb).position_m
            assert np.linalg.norm(step) < 1e-3, (limb, k, step)
    # Control: the same targets not marked as held keep the COM over the left foot.
    _, _, out, state = _held_after_a_stop_mid_swing(held=False)
    assert not state.input_timed_out
    assert out.com.position_m[1] > out.left_foot.position_m[1] - 0.04


def test_held_targets_with_a_bad_hold_time_are_rejected():
    assist = BalanceAssist()
    standing(assist, 10)
    for bad in (math.nan, -1.0, math.inf):
        with pytest.raises(InputRejected, match="held_s"):
            assist.step(0.1, DT, dataclasses.replace(STAND, held_s=bad), None)


def test_unknown_terrain_mode_lands_slower():
    def landing_time(unknown):
        assist = BalanceAssist(BalanceConfig(unknown_terrain_mode=unknown))
        assert assist.unknown_terrain_mode == unknown
        square = Segment("square", 2.4, amplitude_m=0.1, frequency_hz=0.2, foot_height_m=0.3)
        samples = list(stream([square]))
        landed_at = len(samples)
        samples += [STAND] * 3000
        run = run_stream(assist, samples)
        v_f = 0.1 if unknown else 0.4
        check_run(assist.config, run, rebuild_every=50, landing_speed_mps=v_f)
        heights = np.array([s.foot_height_m[0] for s in run.states])
        assert heights[landed_at] > 0.05  # the right foot was up when the operator landed it
        return int(np.argmax(heights[landed_at:] < 0.005))

    assert landing_time(True) > 1.5 * landing_time(False)
    assist = BalanceAssist()
    assist.set_unknown_terrain_mode(True)
    assert assist.unknown_terrain_mode


def test_ablation_modes():
    jump = make_targets((0.0, 0.3, 0.9), (0.0, -0.1, 0.0), (0.0, 0.1, 0.0))
    results = {}
    for mode in ("none", "lpf_only", "dcm_ccm_lpf"):
        assist = BalanceAssist(BalanceConfig(limit_mode=mode))
        standing(assist, 10)
        out, state = assist.step(11 * DT, DT, jump, None)
        results[mode] = (out.com.position_m[1], state.dcm_margin_m)
    assert results["none"][0] == pytest.approx(0.3)  # raw target, extended DCM far outside
    assert results["none"][1] < -1.0
    assert 0.0 < results["lpf_only"][0] < 1e-3
    assert results["dcm_ccm_lpf"][1] >= 0.001 - 1e-9
    assist = BalanceAssist()
    standing(assist, 10)
    assist.set_limit_mode("none")
    assert assist.limit_mode.value == "none"


def test_switching_the_limit_on_recovers_a_com_outside_the_psr():
    cfg = BalanceConfig(limit_mode="none")
    assist = BalanceAssist(cfg)
    outside = make_targets((0.0, 0.3, 0.9), (0.0, -0.1, 0.0), (0.0, 0.1, 0.0))
    standing(assist, 10, targets=outside)  # raw mode: the COM is 0.13 m outside the PSR
    assist.set_limit_mode("dcm_ccm_lpf")
    _, state = standing(assist, 2000, 10 * DT, STAND)
    assert state.com_m[1] < 0.15 - 0.02 and state.dcm_margin_m >= cfg.dcm_margin_m - 1e-9
    run = run_stream(assist, [STAND] * 200, t0=state.t_s)
    check_run(cfg, run, rebuild_every=50)


def test_measured_zmp_forces_the_swing_foot_down():
    assist = BalanceAssist()
    over_left = make_targets((0.0, 0.1, 0.9), (0.0, -0.1, 0.0), (0.0, 0.1, 0.0))
    standing(assist, 1500, targets=over_left)
    lift = make_targets((0.0, 0.1, 0.9), (0.0, -0.1, 0.1), (0.0, 0.1, 0.0), right_force_n=0.0)
    t = 1500 * DT
    for k in range(100):
        _, state = assist.step(t + (k + 1) * DT, DT, lift, (0.0, 0.1), (0.0, 0.1))
    assert state.foot_modes[0] == FootMode.SWING and state.foot_height_m[0] > 0.02
    # The measured ZMP swings toward the right foot and stays there for the
    # persistence time (0.04 s = 20 cycles): lower it then.
    persistence = round(assist.config.forced_landing_zmp_persistence_s / DT)
    modes = []
    for k in range(persistence + 2):
        _, state = assist.step(t + (101 + k) * DT, DT, lift, (0.0, 0.1), (0.0, 0.0))
        modes.append(state.foot_modes[0])
    assert modes[: persistence - 1] == [FootMode.SWING] * (persistence - 1)
    assert state.foot_modes[0] == FootMode.LOCKED_FOR_LANDING
    assert state.counters.forced_landings == 1


def test_measured_contacts_and_floor_heights():
    assist = BalanceAssist()
    contacts = MeasuredContacts(right_floor_height_m=0.07, left_floor_height_m=0.0)
    out, state = assist.step(DT, DT, STAND, None, None, contacts)
    assert out.right_foot.position_m[2] == pytest.approx(0.07)
    assert state.floor_height_m == (0.07, 0.0) and state.measured_contact == (True, True)
    wrenches = LimbWrenches(
        0, LimbWrench(), LimbWrench(), LimbWrench(in_contact=False), LimbWrench(in_contact=True)
    )
    floors = FloorHeights(0, 0.0, 0.07, False, True)
    built = MeasuredContacts.from_types(wrenches, floors)
    assert built == MeasuredContacts(True, False, 0.07, 0.0)
    assert MeasuredContacts.from_types(None, None) is None


def test_message_shaped_state():
    assist = BalanceAssist()
    _, state = standing(assist, 5)
    msg = state.to_balance_state(stamp_ns=123)
    assert isinstance(msg, BalanceState) and msg.stamp_ns == 123
    assert msg.support_region_m.shape == state.psr_polygon_xy.shape
    assert msg.right_foot.mode == FootMode.SUPPORT and msg.right_foot.measured_contact
    assert not msg.zmp_measured_valid and msg.extended_dcm_m.shape == (3,)
    assert msg.dcm_margin_m == state.dcm_margin_m


def test_reset_with_an_initial_pose():
    assist = BalanceAssist()
    standing(assist, 5)
    start = make_targets((0.12, 0.01, 0.85), (0.1, -0.12, 0.0), (0.1, 0.12, 0.0))
    assist.reset(start)
    out, _ = assist.step(1.0, DT, start, None)
    np.testing.assert_allclose(out.right_foot.position_m, [0.1, -0.12, 0.0])
    np.testing.assert_allclose(out.com.position_m, [0.12, 0.01, 0.85], atol=1e-12)
    # A COM outside the PSR starts at the nearest point of the COM hull (0.02 m inside).
    assist.reset(make_targets((0.0, 0.01, 0.85), (0.1, -0.12, 0.0), (0.1, 0.12, 0.0)))
    out, _ = assist.step(2.0, DT, start, None)
    # (the hull of the two soles' safe regions: its back edge at x = 0.1 - 0.09 + 0.02).
    np.testing.assert_allclose(out.com.position_m, [0.03, 0.01, 0.85], atol=1e-6)
    assert assist.counters.rejected_inputs == 0


def test_terrain_parameters_are_settable_at_run_time():
    assist = BalanceAssist()
    assist.set_terrain_parameters(0.3, 0.8)
    assert assist.config.max_landing_speed_mps == 0.3 and assist.config.com_cutoff_hz == 0.8
    assert assist._com._lpf_xy.cutoff_hz == 0.8
    assist.set_unknown_terrain_mode(True)
    assert assist._com._lpf_xy.cutoff_hz == assist.config.unknown_terrain_com_cutoff_hz == 0.4
    assist.set_terrain_parameters(0.3, 0.8, 0.05, 0.2)
    assert assist._max_landing_speed_mps() == 0.05 and assist._com._lpf_xy.cutoff_hz == 0.2
    with pytest.raises(ConfigError):
        assist.set_terrain_parameters(0.0, 0.8)
    assert assist.config.max_landing_speed_mps == 0.3


@pytest.mark.parametrize("follow", [True, False])
def test_hands_and_head_ride_on_the_assisted_torso(follow):
    # Regression (Fig 3.11 sweep on Talos): hands carried by a square-wave operator torso
    # jumped 0.17 m per edge while the COM was limited; the smoother then held every joint
    # back to the arm's pace and the IK posture's COM caught up with 0.3-0.5 m ZMP spikes.
    cfg = BalanceConfig(limbs_follow_com=follow, limbs_follow_com_highpass_hz=0.0)
    assist = BalanceAssist(cfg)
    feet = ((0.0, -0.1, 0.0), (0.0, 0.1, 0.0))
    standing(assist, 200, targets=make_targets((0.0, 0.0, 0.9), *feet))
    jumped = make_targets((0.0, 0.1, 0.9), *feet)  # the operator torso jumps 0.1 m sideways
    offsets = []
    for k in range(50):
        out, state = assist.step((201 + k) * DT, DT, jumped, None)
        offsets.append(out.right_hand.position_m - out.com.position_m)
    offsets = np.array(offsets)
    assert state.com_m[1] < 0.05  # the COM is still on its way
    if follow:  # hand - COM offset as the operator holds it: (0.3, -0.3, 0.1)
        assert np.allclose(offsets[:, :2], [0.3, -0.3], atol=1e-9)
        assert np.allclose(out.head.position_m[:2], out.com.position_m[:2], atol=1e-9)
    else:  # the hand is already where the operator's torso went
        assert out.right_hand.position_m[1] == pytest.approx(0.1 - 0.3)


def test_limb_shift_is_high_passed_so_a_steady_com_lag_leaves_the_hands():
    # Walking-like: the operator torso moves steadily (0.05 m/s sideways, inside the feet); the
    # assisted COM trails it by the LPF's steady lag. Without the high-pass the hands trail the
    # operator's hands by the same offset; with it they come back onto them.
    feet = ((0.0, -0.1, 0.0), (0.0, 0.1, 0.0))
    errors = {}
    for fc in (0.0, 0.3):
        assist = BalanceAssist(BalanceConfig(limbs_follow_com_highpass_hz=fc))
        standing(assist, 200, targets=make_targets((0.0, -0.05, 0.9), *feet))
        for k in range(1000):  # 2 s ramp from y = -0.05 to +0.05
            target = make_targets((0.0, -0.05 + 0.05 * k * DT, 0.9), *feet)
            out, _ = assist.step((201 + k) * DT, DT, target, None)
        errors[fc] = out.right_hand.position_m[1] - target.right_hand.position_m[1]
    assert errors[0.0] < -0.01, errors  # trails by ~ v x lag
    assert abs(errors[0.3]) < 0.2 * abs(errors[0.0]), errors
