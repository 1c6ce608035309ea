"""Balance settings and helpers reject bad values with the key, the value and the reason.

``BalanceConfig`` errors are ``BalanceConfig: key=value: reason``; the helper
functions raise ``ValueError`` whose text shows the offending numbers. Also
the closed-form LIPM quantities on known numbers.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from tablis_teleop.core.balance.assist import BalanceConfig
from tablis_teleop.core.balance.com_limiter import SecondOrderLowPass, lowpass_transition
from tablis_teleop.core.balance.lipm import (
    ccm,
    dcm,
    extended_dcm,
    landing_delay_s,
    lipm_omega,
)
from tablis_teleop.core.balance.support_region import ConvexPolygon, SoleRect, convex_hull_xy
from tablis_teleop.core.balance.swing_foot import (
    horizontal_speed_limit_mps,
    landing_penalty,
    landing_speed_limit_mps,
    limit_height_step,
    limit_planar_step,
    tilt_limit_rad,
)
from tablis_teleop.core.balance.workspace import ContactIntentFilter, quat_normalized
from tablis_teleop.core.errors import ConfigError

CONFIG_CASES: list[tuple[str, dict[str, object], str, object, str]] = [
    ("nan", {"com_cutoff_hz": math.nan}, "com_cutoff_hz", math.nan, "must be finite"),
    ("below", {"com_cutoff_hz": 0.001}, "com_cutoff_hz", 0.001, "below the minimum 0.01"),
    ("above", {"com_filter_q": 2.5}, "com_filter_q", 2.5, "above the maximum 2.0"),
    (
        "mode",
        {"limit_mode": "magic"},
        "limit_mode",
        "magic",
        "not one of ['none', 'lpf_only', 'dcm_ccm_lpf']",
    ),
    (
        "short sole",
        {"sole_x_min_m": 0.05, "sole_x_max_m": 0.1},
        "sole_x_max_m",
        0.1,
        "sole length - insets - margins <= 1 mm",
    ),
    (
        "narrow sole",
        {"sole_y_min_m": 0.0, "sole_y_max_m": 0.06},
        "sole_y_max_m",
        0.06,
        "sole width - insets - margins <= 1 mm",
    ),
    ("ccm", {"ccm_margin_m": 0.0005}, "ccm_margin_m", 0.0005, "must be >= dcm_margin_m"),
    ("com", {"com_margin_m": 0.01}, "com_margin_m", 0.01, "must be > ccm_margin_m"),
    (
        "hysteresis",
        {"swing_release_hysteresis_m": 0.03},
        "swing_release_hysteresis_m",
        0.03,
        "must be <= swing_lock_margin_m",
    ),
    (
        "contact",
        {"contact_lift_force_n": 50.0},
        "contact_land_force_n",
        50.0,
        "must be > contact_lift_force_n",
    ),
    (
        "separation",
        {"foot_separation_min_m": 0.25},
        "foot_separation_min_m",
        0.25,
        "must be < step_reach_max_m",
    ),
    (
        "yaw",
        {"right_foot_yaw_min_deg": 10.0},
        "right_foot_yaw_min_deg",
        10.0,
        "must be <= right_foot_yaw_max_deg",
    ),
    ("pitch", {"head_pitch_min_deg": 30.0}, "head_pitch_min_deg", 30.0, "must be <= max"),
    (
        "dt",
        {"max_dt_s": 0.2, "com_height_min_m": 0.3},
        "max_dt_s",
        0.2,
        f"must be < sqrt(h_min/g) = {math.sqrt(0.3 / 9.80665):.3f} s",
    ),
]


@pytest.mark.parametrize(
    ("changes", "key", "value", "reason"),
    [c[1:] for c in CONFIG_CASES],
    ids=[c[0] for c in CONFIG_CASES],
)
def test_balance_config_error_is_exact(
    changes: dict[str, object], key: str, value: object, reason: str
) -> None:
    with pytest.raises(ConfigError) as info:
        BalanceConfig(**changes)  # type: ignore[arg-type]
    error = info.value
    assert (error.source, error.key, error.reason) == ("BalanceConfig", key, reason)
    assert error.value == value or (math.isnan(value) and math.isnan(error.value))  # type: ignore[arg-type]


def test_balance_config_bounds_are_inclusive() -> None:
    BalanceConfig(com_cutoff_hz=0.01, com_filter_q=2.0)
    BalanceConfig(ccm_margin_m=0.001, dcm_margin_m=0.001)
    BalanceConfig(swing_release_hysteresis_m=0.02, swing_lock_margin_m=0.02)
    BalanceConfig(right_foot_yaw_min_deg=5.0, right_foot_yaw_max_deg=5.0)
    BalanceConfig(head_pitch_min_deg=20.0, head_pitch_max_deg=20.0)


VALUE_ERRORS: list[tuple[Callable[[], object], str]] = [
    (lambda: lipm_omega(0.0), "com_height_m must be finite and > 0, got 0.0"),
    (lambda: lipm_omega(math.inf), "com_height_m must be finite and > 0, got inf"),
    (lambda: lipm_omega(0.8, -9.8), "gravity_mps2 must be finite and > 0, got -9.8"),
    (lambda: lipm_omega(0.8, math.nan), "gravity_mps2 must be finite and > 0, got nan"),
    (lambda: landing_delay_s(0.1, 0.0), "max_landing_speed_mps must be > 0, got 0.0"),
    (lambda: landing_delay_s(0.1, math.inf), "max_landing_speed_mps must be > 0, got inf"),
    (lambda: lowpass_transition(1.0, 0.5, 0.0), "need cutoff_hz, q, dt_s > 0, got 1.0, 0.5, 0.0"),
    (lambda: lowpass_transition(1.0, 0.0, 0.01), "need cutoff_hz, q, dt_s > 0, got 1.0, 0.0, 0.01"),
    (lambda: SecondOrderLowPass(0.0), "cutoff_hz and q must be > 0, got 0.0, 0.5"),
    (lambda: SecondOrderLowPass(1.0, q=-1.0), "cutoff_hz and q must be > 0, got 1.0, -1.0"),
    (lambda: SecondOrderLowPass(1.0).set_cutoff(0.0), "cutoff_hz must be > 0, got 0.0"),
    (
        lambda: SoleRect(-0.1, 0.1, math.nan, 0.05),
        "SoleRect bounds must be finite, got (-0.1, 0.1, nan, 0.05)",
    ),
    (
        lambda: SoleRect(0.1, -0.1, -0.05, 0.05),
        "SoleRect bounds are inverted: (0.1, -0.1, -0.05, 0.05)",
    ),
    (
        lambda: SoleRect(-0.1, 0.1, 0.05, -0.05),
        "SoleRect bounds are inverted: (-0.1, 0.1, 0.05, -0.05)",
    ),
    (lambda: convex_hull_xy(np.zeros((3, 3))), "expected (M, 2) points, got shape (3, 3)"),
    (lambda: convex_hull_xy(np.zeros(4)), "expected (M, 2) points, got shape (4,)"),
    (lambda: ConvexPolygon([]), "a polygon needs at least one vertex"),
    (
        lambda: ConvexPolygon.from_points([(0.0, 0.0), (1.0, math.inf), (0.0, 1.0)]),
        "hull points must be finite",
    ),
    (
        lambda: quat_normalized((0.0, 0.0, 0.0, 0.0)),
        "cannot normalise quaternion (0.0, 0.0, 0.0, 0.0)",
    ),
    (
        lambda: ContactIntentFilter(50.0, 50.0),
        "need lift_below_n < land_above_n, got 50.0, 50.0",
    ),
]


@pytest.mark.parametrize(("call", "text"), VALUE_ERRORS)
def test_helper_errors_show_the_numbers(call: Callable[[], object], text: str) -> None:
    with pytest.raises(ValueError) as info:
        call()
    assert str(info.value) == text


def test_sole_rect_may_be_a_line_or_a_point() -> None:
    # Equal bounds are a degenerate but valid sole (a knife edge).
    SoleRect(0.0, 0.0, -0.05, 0.05)
    SoleRect(-0.1, 0.1, 0.0, 0.0)


def test_lipm_quantities_on_known_numbers() -> None:
    # h = g / 4 gives omega = 2 rad/s exactly.
    g = 9.80665
    assert lipm_omega(g / 4.0, g) == pytest.approx(2.0)
    assert lipm_omega(0.8) == pytest.approx(math.sqrt(g / 0.8))
    com, vel = np.array([0.1, -0.2, 0.8]), np.array([0.4, 0.2, 0.0])
    np.testing.assert_allclose(dcm(com, vel, 2.0), [0.3, -0.1, 0.8])
    np.testing.assert_allclose(ccm(com, vel, 2.0), [-0.1, -0.3, 0.8])
    # T_d = h_f / V_max; a foot at or below its floor lands at once.
    assert landing_delay_s(0.1, 0.4) == pytest.approx(0.25)
    assert landing_delay_s(-0.02, 0.4) == 0.0
    np.testing.assert_allclose(extended_dcm(com, vel, 2.0, 0.25), com + vel * 0.75)


def test_hull_of_integer_points_is_a_float_array_counter_clockwise() -> None:
    hull = convex_hull_xy([[0, 0], [2, 0], [1, 1], [2, 2], [0, 2]])
    assert hull.dtype == np.float64
    assert {tuple(p) for p in hull.tolist()} == {(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)}
    x, y = hull[:, 0], hull[:, 1]
    assert 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)) == pytest.approx(4.0)


@pytest.mark.parametrize(
    ("distance_m", "penalty"),
    [(0.2, 1.0), (0.1, 1.5), (-0.1, 1.5), (0.0, 2.0), (-0.05, 1.75), (0.5, 1.0)],
)
def test_landing_penalty_grows_as_the_com_nears_the_foot(distance_m: float, penalty: float) -> None:
    # clip(1 + (0.2 - |d|) * 5, 1, 2) [impl]
    assert landing_penalty(distance_m) == pytest.approx(penalty)


def test_landing_penalty_takes_its_parameters() -> None:
    assert landing_penalty(0.1, distance_ref_m=0.3, gain_per_m=2.0, penalty_max=3.0) == (
        pytest.approx(1.4)
    )
    assert landing_penalty(0.0, distance_ref_m=0.3, gain_per_m=20.0, penalty_max=3.0) == 3.0


@pytest.mark.parametrize(
    ("height_m", "distance_m", "kwargs", "speed_mps"),
    [
        (0.05, 0.1, {}, 0.3),  # k = 4 * 1.5 = 6 /s, 6 * 0.05 m
        (1.0, 0.1, {}, 0.4),  # capped at V_f_max
        (0.001, 0.2, {}, 0.01),  # v_min: the foot still arrives
        (-0.1, 0.2, {}, 0.01),  # below the floor: v_min, never upward
        (0.05, 0.1, {"max_speed_mps": 0.1}, 0.1),  # unknown terrain
        (0.05, 0.2, {"gain_per_s": 2.0}, 0.1),
        (0.001, 0.2, {"min_speed_mps": 0.002}, 0.004),
        (0.05, 0.1, {"distance_ref_m": 0.1}, 0.2),
        (0.05, 0.1, {"penalty_gain_per_m": 8.0}, 0.36),
        (0.05, 0.0, {"penalty_max": 1.5}, 0.3),
    ],
)
def test_landing_speed_limit(
    height_m: float, distance_m: float, kwargs: dict[str, float], speed_mps: float
) -> None:
    assert landing_speed_limit_mps(height_m, distance_m, **kwargs) == pytest.approx(speed_mps)


@pytest.mark.parametrize(
    ("args", "z_m"),
    [
        ((0.1, 0.0, 0.0, 0.01, 0.4), 0.096),  # down at most 4 mm per cycle
        ((0.1, 0.099, 0.0, 0.01, 0.4), 0.099),  # a small step is taken whole
        ((0.1, 0.2, 0.0, 0.01, 0.4, 0.4), 0.104),  # up at most 4 mm per cycle
        ((0.1, 0.2, 0.0, 0.01, 0.4), 0.2),  # no upward bound by default
        ((-0.01, 0.05, 0.0, 0.01, 0.4, 0.4), 0.004),  # a foot below the floor rises from it
        ((0.001, -0.05, 0.0, 0.01, 0.4), 0.0),  # never below the floor
        ((0.06, 0.0, 0.05, 0.01, 0.4), 0.056),  # raised floor
    ],
)
def test_height_step_is_rate_limited_and_floored(args: tuple[float, ...], z_m: float) -> None:
    assert limit_height_step(*args) == pytest.approx(z_m)


def test_horizontal_speed_and_tilt_limits_vanish_on_the_floor() -> None:
    assert horizontal_speed_limit_mps(0.05) == pytest.approx(0.5)
    assert horizontal_speed_limit_mps(0.2) == 1.0
    assert horizontal_speed_limit_mps(-0.01) == 0.0
    assert horizontal_speed_limit_mps(0.05, gain_per_s=4.0, max_speed_mps=2.0) == pytest.approx(0.2)
    assert tilt_limit_rad(0.0, 0.15, 0.5) == 0.0
    assert tilt_limit_rad(-0.1, 0.15, 0.5) == 0.0
    # L sin(theta) = 0.5 h: h = 0.03 m, L = 0.15 m -> sin(theta) = 0.1
    assert tilt_limit_rad(0.03, 0.15, 0.5) == pytest.approx(math.asin(0.1))
    assert tilt_limit_rad(0.03, 0.15, 0.5, drop_ratio=0.25) == pytest.approx(math.asin(0.05))
    assert tilt_limit_rad(1.0, 0.15, 0.5) == 0.5


def test_planar_step_is_speed_and_yaw_rate_limited() -> None:
    # 0.5 m away at 1 m/s for 0.1 s: 0.1 m along the line (3-4-5 triangle).
    xy, yaw = limit_planar_step((0.0, 0.0), (0.3, 0.4), 0.0, 0.0, 0.1, 1.0, 1.0)
    assert xy == pytest.approx((0.06, 0.08)) and yaw == 0.0
    xy, yaw = limit_planar_step((0.1, 0.1), (0.12, 0.1), 0.0, 0.05, 0.1, 1.0, 1.0)
    assert xy == pytest.approx((0.12, 0.1)) and yaw == pytest.approx(0.05)
    # The yaw takes the short way across +-pi and is limited to 0.1 rad.
    _, yaw = limit_planar_step((0.0, 0.0), (0.0, 0.0), 3.1, -3.0, 0.1, 1.0, 1.0)
    assert yaw == pytest.approx(math.remainder(3.2, 2.0 * math.pi))
    _, yaw = limit_planar_step((0.0, 0.0), (0.0, 0.0), 0.0, -1.0, 0.1, 1.0, 1.0)
    assert yaw == pytest.approx(-0.1)
