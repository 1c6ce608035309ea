import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.linalg import expm
from scipy.signal import cont2discrete

from tablis_teleop.core.balance.com_limiter import (
    ComLimiter,
    LimitMode,
    SecondOrderLowPass,
    lowpass_transition,
    velocity_scale,
)
from tablis_teleop.core.balance.lipm import lipm_omega
from tablis_teleop.core.balance.support_region import (
    SoleRect,
    foot_safe_rect,
    place_corners_xy,
    predicted_support_region,
)

JAXON = SoleRect(-0.10, 0.13, -0.08, 0.06)


def hulls(right=(0.0, -0.1, 0.0), left=(0.0, 0.1, 0.0)):
    def hull(extra):
        rects = [foot_safe_rect(JAXON, side, 0.02, 0.01, 0.02, 0.01, extra) for side in (0, 1)]
        return predicted_support_region(
            [
                place_corners_xy(r.corners(), pose[:2], pose[2])
                for r, pose in zip(rects, (right, left), strict=True)
            ]
        )

    return hull(0.001), hull(0.01), hull(0.02)


def state_space(cutoff_hz, q):
    w0 = 2 * math.pi * cutoff_hz
    a = np.array([[0.0, 1.0], [-(w0**2), -w0 / q]])
    b = np.array([[0.0], [w0**2]])
    return a, b


@pytest.mark.parametrize("q", [0.3, 0.5, 0.9])
def test_lowpass_matches_scipy_zoh(q):
    dt, cutoff = 0.002, 1.0
    a, b = state_space(cutoff, q)
    ad, bd, *_ = cont2discrete((a, b, np.eye(2), np.zeros((2, 1))), dt, method="zoh")
    np.testing.assert_allclose(
        lowpass_transition(cutoff, q, dt), expm(a * dt), rtol=1e-10, atol=1e-12
    )
    rng = np.random.default_rng(0)
    inputs = rng.normal(size=400)
    lpf = SecondOrderLowPass(cutoff, q, size=1)
    lpf.reset([0.0])
    state = np.zeros(2)
    for u in inputs:
        state = ad @ state + bd[:, 0] * u
        assert lpf.step([u], dt)[0] == pytest.approx(state[0], abs=1e-12)


def test_lowpass_q05_has_no_overshoot_unit_gain_and_gain_q_at_cutoff():
    dt = 0.002
    lpf = SecondOrderLowPass(1.0, 0.5, size=1)
    lpf.reset([0.0])
    response = np.array([lpf.step([1.0], dt)[0] for _ in range(5000)])
    assert np.all(np.diff(response) >= -1e-15) and response.max() <= 1.0 + 1e-12
    assert response[-1] == pytest.approx(1.0, abs=1e-9)
    # |H(j w0)| = Q: a sinusoid at the cutoff comes out at half amplitude.
    lpf.reset([0.0])
    t = np.arange(20000) * dt
    out = np.array([lpf.step([math.sin(2 * math.pi * 1.0 * tk)], dt)[0] for tk in t])
    assert np.abs(out[-2000:]).max() == pytest.approx(0.5, rel=2e-3)


def test_lowpass_dt_independence_and_reset():
    a, b = SecondOrderLowPass(0.7, size=2), SecondOrderLowPass(0.7, size=2)
    a.reset([0.0, 1.0])
    b.reset([0.0, 1.0])
    for _ in range(50):
        a.step([1.0, -1.0], 0.002)
        a.step([1.0, -1.0], 0.002)
        b.step([1.0, -1.0], 0.004)
    np.testing.assert_allclose(a.step([1.0, -1.0], 0.003), b.step([1.0, -1.0], 0.003), atol=1e-12)
    a.set_cutoff(0.4)
    assert a.cutoff_hz == 0.4
    a.reset(None)
    np.testing.assert_allclose(a.step([3.0, 4.0], 0.002), [3.0, 4.0])  # first sample passes
    with pytest.raises(ValueError):
        SecondOrderLowPass(0.0)


@settings(max_examples=80, deadline=None)
@given(
    origin=st.tuples(st.floats(-0.15, 0.15), st.floats(-0.2, 0.2)),
    velocity=st.tuples(st.floats(-5.0, 5.0), st.floats(-5.0, 5.0)),
    height=st.floats(0.4, 1.2),
    delay=st.floats(0.0, 1.0),
    dt=st.floats(0.0005, 0.02),
    step_x=st.floats(-0.25, 0.25),
)
def test_velocity_scale_is_feasible_and_maximal(origin, velocity, height, delay, dt, step_x):
    dcm_hull, ccm_hull, com_hull = hulls(right=(step_x, -0.1, 0.0))
    assume(com_hull.contains(origin))
    omega = lipm_omega(height)
    s, feasible = velocity_scale(origin, velocity, dt, omega, delay, dcm_hull, ccm_hull, com_hull)
    assert feasible and 0.0 <= s <= 1.0
    o, v = np.array(origin), np.array(velocity)

    def worst(scale):
        p = o + scale * v * dt
        return max(
            dcm_hull.signed_distance(p + scale * v * (1 / omega + delay)),
            ccm_hull.signed_distance(p - scale * v / omega),
            com_hull.signed_distance(p),
        )

    assert worst(s) <= 1e-12
    if s < 1.0:
        assert worst(min(1.0, s + 1e-6)) > 0.0  # a larger velocity breaks a bound


def test_velocity_scale_zero_velocity_and_degenerate_region():
    dcm_hull, ccm_hull, com_hull = hulls()
    assert velocity_scale((0, 0), (0, 0), 0.002, 3.3, 0.0, dcm_hull, ccm_hull, com_hull) == (
        1.0,
        True,
    )
    point = predicted_support_region([np.zeros((4, 2))])
    assert velocity_scale((0, 0), (1, 0), 0.002, 3.3, 0.0, point, point, point) == (0.0, False)


def test_modes_none_and_lpf_only():
    dcm_hull, ccm_hull, com_hull = hulls()
    target = np.array([0.5, 0.4, 0.8])  # far outside the PSR
    raw = ComLimiter(LimitMode.NONE)
    raw.reset([0.0, 0.0, 0.9])
    out = raw.step(target, 0.002, 0.0, 0.0, dcm_hull, ccm_hull, com_hull)
    np.testing.assert_allclose(out.com_m, target)
    assert out.omega_radps == pytest.approx(lipm_omega(0.8))
    smooth = ComLimiter("lpf_only", cutoff_hz=1.0)
    smooth.reset([0.0, 0.0, 0.9])
    reference = SecondOrderLowPass(1.0, size=3)
    reference.reset([0.0, 0.0, 0.9])
    for _ in range(10):
        out = smooth.step(target, 0.002, 0.0, 0.0, dcm_hull, ccm_hull, com_hull)
    for _ in range(10):
        expected = reference.step(target, 0.002)
    np.testing.assert_allclose(out.com_m, expected, atol=1e-12)


def test_assist_mode_keeps_bounds_after_jumps_and_switches_smoothly():
    dcm_hull, ccm_hull, com_hull = hulls()
    limiter = ComLimiter(LimitMode.DCM_CCM_LPF)
    limiter.reset([0.0, 0.0, 0.9])
    rng = np.random.default_rng(1)
    omega = lipm_omega(0.9)
    previous = np.zeros(2)
    target = np.array([0.0, 0.0, 0.9])
    for k in range(3000):
        if k % 200 == 0:
            target = np.append(rng.uniform(-0.5, 0.5, 2), 0.9)
        out = limiter.step(target, 0.002, 0.0, 0.1, dcm_hull, ccm_hull, com_hull)
        p, v = out.com_m[:2], (out.com_m[:2] - previous) / 0.002
        previous = p.copy()
        assert dcm_hull.signed_distance(p + v * (1 / omega + 0.1)) <= 1e-12
        assert ccm_hull.signed_distance(p - v / omega) <= 1e-12
        assert com_hull.signed_distance(p) <= 1e-12
        assert out.feasible
    before = limiter.output_m
    limiter.set_mode("lpf_only")
    after = limiter.step(before, 0.002, 0.0, 0.0, dcm_hull, ccm_hull, com_hull).com_m
    np.testing.assert_allclose(after, before, atol=1e-12)  # no jump at the switch


def test_com_at_rest_on_the_com_hull_edge_can_move_inward():
    """Regression: one hull for COM and CCM deadlocks a COM resting on its edge."""
    dcm_hull, ccm_hull, com_hull = hulls()
    edge = com_hull.nearest_point((0.0, 1.0))  # top edge, over the left foot
    limiter = ComLimiter(LimitMode.DCM_CCM_LPF)
    limiter.reset([edge[0], edge[1], 0.9])
    for _ in range(500):
        out = limiter.step([0.0, 0.0, 0.9], 0.002, 0.0, 0.0, dcm_hull, ccm_hull, com_hull)
    assert out.com_m[1] < edge[1] - 0.02
