import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from tablis_teleop.core.balance.support_region import ConvexPolygon, SoleRect, place_corners_xy
from tablis_teleop.core.balance.swing_foot import (
    ForcedLandingConfig,
    SwingFootStateMachine,
    horizontal_speed_limit_mps,
    landing_penalty,
    landing_speed_limit_mps,
    limit_height_step,
    limit_planar_step,
    tilt_limit_rad,
)
from tablis_teleop.core.types import FootMode

S, W, L, D = FootMode.SUPPORT, FootMode.SWING, FootMode.LOCKED_FOR_LANDING, FootMode.LANDING
JAXON = SoleRect(-0.10, 0.13, -0.08, 0.06)
# Safe regions of feet at y = -0.1 (right) and y = +0.1 (left): y in [-0.17, -0.06] / [0.06, 0.17].
RIGHT = ConvexPolygon(
    place_corners_xy(SoleRect(-0.09, 0.11, -0.07, 0.04).corners(), (0.0, -0.1), 0.0)
)
LEFT = ConvexPolygon(
    place_corners_xy(SoleRect(-0.09, 0.11, -0.04, 0.07).corners(), (0.0, 0.1), 0.0)
)
REGIONS = (RIGHT, LEFT)
OVER_LEFT, MIDDLE, OVER_RIGHT = (0.0, 0.10), (0.0, 0.0), (0.0, -0.10)
BOTH_DOWN = (True, True)


def test_landing_speed_limit_values():
    assert landing_penalty(0.1) == pytest.approx(1.5)
    assert landing_penalty(0.5) == 1.0 and landing_penalty(0.0) == 2.0
    # v = k0 * penalty * h, at least 0.01, at most V_f_max.
    assert landing_speed_limit_mps(0.01, 0.1) == pytest.approx(4.0 * 1.5 * 0.01)
    assert landing_speed_limit_mps(0.3, 0.1) == pytest.approx(0.4)
    assert landing_speed_limit_mps(0.0, 0.1) == pytest.approx(0.01)
    assert landing_speed_limit_mps(0.3, 0.1, max_speed_mps=0.1) == pytest.approx(0.1)


def test_height_step_and_horizontal_limits():
    assert limit_height_step(0.1, 0.0, 0.0, 0.002, 0.2) == pytest.approx(0.1 - 0.0004)
    assert limit_height_step(0.0, 0.3, 0.0, 0.002, 0.2, up_speed_mps=0.4) == pytest.approx(0.0008)
    assert limit_height_step(-0.05, -0.1, 0.0, 0.002, 0.2) == 0.0  # never below the floor
    assert horizontal_speed_limit_mps(0.0) == 0.0
    assert horizontal_speed_limit_mps(0.05) == pytest.approx(0.5)
    assert horizontal_speed_limit_mps(0.5) == 1.0
    xy, yaw = limit_planar_step((0.0, 0.0), (1.0, 0.0), 3.0, -3.0, 0.002, 0.5, 1.0)
    assert xy == pytest.approx((0.001, 0.0))
    assert yaw == pytest.approx(3.002)  # the short way round, through +pi


@settings(max_examples=60, deadline=None)
@given(
    height=st.floats(0.0, 0.3),
    direction=st.floats(-math.pi, math.pi),
    yaw=st.floats(-math.pi, math.pi),
)
def test_tilt_limit_keeps_every_sole_corner_above_the_floor(height, direction, yaw):
    corners = np.column_stack([JAXON.corners(), np.zeros(4)])
    reach = float(np.max(np.linalg.norm(corners, axis=1)))
    theta = tilt_limit_rad(height, reach, math.radians(30), 0.5)
    assert 0.0 <= theta <= math.radians(30) + 1e-12
    # The largest tilt that keeps L sin(theta) <= 0.5 h, up to the 30 deg cap: not less.
    assert theta == pytest.approx(min(math.radians(30), math.asin(min(1.0, 0.5 * height / reach))))
    tilt = Rotation.from_rotvec(theta * np.array([math.cos(direction), math.sin(direction), 0.0]))
    rotation = Rotation.from_euler("z", yaw) * tilt
    assert (rotation.apply(corners)[:, 2] + height).min() >= -1e-12


def machine(latched=False, enabled=True):
    m = SwingFootStateMachine(ForcedLandingConfig(0.02, 0.01, enabled))
    m.reset(latched=latched)
    return m


def test_starts_latched_until_the_operator_stands_on_the_foot():
    m = SwingFootStateMachine()
    assert m.decide((True, False), BOTH_DOWN, REGIONS, OVER_LEFT, None, OVER_LEFT) == (L, S)
    m.decide((False, False), BOTH_DOWN, REGIONS, OVER_LEFT, None, OVER_LEFT)
    assert m.decide((True, False), BOTH_DOWN, REGIONS, OVER_LEFT, None, OVER_LEFT) == (W, S)


def test_lock_until_zmp_is_inside_the_support_foot():
    m = machine()
    assert m.decide((True, False), BOTH_DOWN, REGIONS, MIDDLE, None, MIDDLE) == (L, S)
    edge = (0.0, 0.075)  # 0.015 m inside the left safe region: not deep enough
    assert m.decide((True, False), BOTH_DOWN, REGIONS, edge, None, edge) == (L, S)
    assert m.decide((True, False), BOTH_DOWN, REGIONS, OVER_LEFT, None, OVER_LEFT) == (W, S)


def test_measured_zmp_also_locks_and_contact_of_the_support_foot_is_required():
    m = machine()
    assert m.decide((True, False), BOTH_DOWN, REGIONS, OVER_LEFT, MIDDLE, OVER_LEFT) == (L, S)
    assert m.decide((True, False), BOTH_DOWN, REGIONS, OVER_LEFT, None, None, (True, False)) == (
        L,
        S,
    )
    assert m.decide((True, False), BOTH_DOWN, REGIONS, OVER_LEFT, OVER_LEFT, None, BOTH_DOWN) == (
        W,
        S,
    )


def lifted_right():
    m = machine()
    assert m.decide((True, False), BOTH_DOWN, REGIONS, OVER_LEFT, None, OVER_LEFT) == (W, S)
    return m


def test_forced_landing_by_extended_dcm_toward_the_swing_foot_only():
    m = lifted_right()
    air = (False, True)
    outward = (0.0, 0.2)  # leaves the left foot away from the right foot: no use lowering
    assert m.decide((True, False), air, REGIONS, OVER_LEFT, None, outward) == (W, S)
    toward = (0.0, 0.03)
    assert m.decide((True, False), air, REGIONS, OVER_LEFT, None, toward) == (L, S)
    assert m.forced_landings == 1
    # Latched: down to the floor, held there while the operator keeps the foot up.
    assert m.decide((True, False), air, REGIONS, OVER_LEFT, None, OVER_LEFT) == (L, S)
    assert m.touch_down(BOTH_DOWN, (True, False)) == (L, S)
    assert m.decide((True, False), BOTH_DOWN, REGIONS, OVER_LEFT, None, OVER_LEFT) == (L, S)
    # The operator puts the foot down once; the next lift is allowed again.
    assert m.decide((False, False), BOTH_DOWN, REGIONS, OVER_LEFT, None, OVER_LEFT) == (S, S)
    assert m.decide((True, False), BOTH_DOWN, REGIONS, OVER_LEFT, None, OVER_LEFT) == (W, S)


def test_zmp_hysteresis_band_does_not_chatter():
    m = lifted_right()
    air = (False, True)
    band = (0.0, 0.075)  # 0.015 m inside: would not allow a lift, does not force a landing
    for _ in range(5):
        assert m.decide((True, False), air, REGIONS, band, None, OVER_LEFT) == (W, S)
    shallow = (0.0, 0.065)  # 0.005 m inside: within 0.02 - 0.01 of the edge, toward the swing foot
    assert m.decide((True, False), air, REGIONS, shallow, None, OVER_LEFT) == (L, S)


def test_zmp_landing_trigger_must_persist_but_the_dcm_trigger_acts_at_once():
    # Regression (high kick on Talos): a 20-40 ms swing of the smoothed-command ZMP
    # toward the swing foot as the leg starts to move forced every kick down at once.
    m = SwingFootStateMachine(ForcedLandingConfig(0.02, 0.01, True, zmp_persistence_s=0.04))
    m.reset(latched=False)
    assert m.decide((True, False), BOTH_DOWN, REGIONS, OVER_LEFT, None, OVER_LEFT, dt_s=0.002) == (
        W,
        S,
    )
    air = (False, True)
    shallow = (0.0, 0.065)  # would force the landing at once without the persistence
    for _ in range(15):  # 30 ms
        assert m.decide((True, False), air, REGIONS, shallow, None, OVER_LEFT, dt_s=0.002) == (W, S)
    # Back inside: the timer restarts; a new 30 ms transient still does not force it.
    assert m.decide((True, False), air, REGIONS, OVER_LEFT, None, OVER_LEFT, dt_s=0.002) == (W, S)
    for _ in range(15):
        assert m.decide((True, False), air, REGIONS, shallow, None, OVER_LEFT, dt_s=0.002) == (W, S)
    # Held for 40 ms in total: forced down and latched.
    modes = [
        m.decide((True, False), air, REGIONS, shallow, None, OVER_LEFT, dt_s=0.002)
        for _ in range(6)
    ]
    assert modes[-1] == (L, S) and m.forced_landings == 1
    # The extended-DCM trigger does not wait.
    m = SwingFootStateMachine(ForcedLandingConfig(0.02, 0.01, True, zmp_persistence_s=0.04))
    m.reset(latched=False)
    m.decide((True, False), BOTH_DOWN, REGIONS, OVER_LEFT, None, OVER_LEFT, dt_s=0.002)
    assert m.decide((True, False), air, REGIONS, OVER_LEFT, None, (0.0, 0.03), dt_s=0.002) == (
        L,
        S,
    )


def test_operator_landing_and_relift_in_the_air():
    m = lifted_right()
    air = (False, True)
    assert m.decide((False, False), air, REGIONS, OVER_LEFT, None, OVER_LEFT) == (D, S)
    assert m.decide((True, False), air, REGIONS, OVER_LEFT, None, OVER_LEFT) == (W, S)
    m.decide((False, False), air, REGIONS, OVER_LEFT, None, OVER_LEFT)
    assert m.touch_down(BOTH_DOWN, (False, False)) == (S, S)


def test_never_two_feet_in_the_air():
    m = lifted_right()
    air = (False, True)
    assert m.decide((True, True), air, REGIONS, OVER_LEFT, None, OVER_LEFT) == (W, L)
    # Overlapping feet hold the ZMP in both: only the one with the deeper support lifts.
    m = machine()
    both = (LEFT, LEFT)
    deep = (0.0, 0.12)
    modes = m.decide((True, True), BOTH_DOWN, both, deep, None, deep)
    assert sorted(modes) == sorted((W, L))


def test_land_all_and_disabled_forced_landing():
    m = lifted_right()
    air = (False, True)
    assert m.decide((True, False), air, REGIONS, OVER_LEFT, None, OVER_LEFT, land_all=True) == (
        L,
        S,
    )
    assert m.latched == (True, True)
    free = machine(enabled=False)
    assert free.decide((True, False), BOTH_DOWN, REGIONS, MIDDLE, None, MIDDLE) == (W, S)
    assert free.decide((True, False), (False, True), REGIONS, MIDDLE, None, (0.0, 0.03)) == (W, S)
    assert free.decide((True, True), (False, True), REGIONS, MIDDLE, None, MIDDLE) == (W, L)
