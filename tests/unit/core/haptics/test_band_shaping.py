"""Frequency shaping of the fed-back force (thesis 5.4): gains per band, discrete filter."""

import numpy as np
import pytest

from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.haptics.shaping import (
    BandShapingConfig,
    BandShapingFilter,
    frequency_response,
)


def test_default_is_the_impl_split_low_0_2_high_1_middle_stopped():
    magnitude = frequency_response(BandShapingConfig(), np.array([1e-3, 2.0, 1e4]))
    assert magnitude[0] == pytest.approx(0.2, abs=1e-3)  # static load at 0.2
    assert magnitude[2] == pytest.approx(1.0, abs=1e-2)  # contact impact passes
    assert magnitude[1] < 0.12  # the middle band, where the delayed loop resonates


def test_unity_gains_are_the_identity():
    config = BandShapingConfig(low_gain=1.0, mid_gain=1.0, high_gain=1.0, order=2)
    freqs = np.logspace(-2, 3, 50)
    assert np.allclose(frequency_response(config, freqs), 1.0, atol=1e-9)


def test_band_stop_depth_is_configurable():
    shallow = BandShapingConfig(low_gain=1.0, mid_gain=0.5, high_gain=1.0)
    deep = BandShapingConfig(low_gain=1.0, mid_gain=0.0, high_gain=1.0, order=2)
    mid = np.array([np.sqrt(0.3 * 20.0)])
    assert frequency_response(deep, mid)[0] < frequency_response(shallow, mid)[0] < 1.0


def test_discrete_filter_steady_state_and_contact_pulse():
    f = BandShapingFilter(BandShapingConfig(), channels=2)
    dt = 1e-3
    # A load already present at start: no high-pass kick, 0.2 x the load.
    first = f.step(np.array([100.0, 0.0]), dt)
    assert first[0] == pytest.approx(20.0, rel=1e-6)
    # A sudden 50 N step on channel 1: passes at once (high band), settles low.
    out = [f.step(np.array([100.0, 50.0]), dt) for _ in range(20000)]
    assert out[0][1] > 0.8 * 50.0 * (1.0 - 0.2) and out[-1][1] == pytest.approx(10.0, rel=1e-2)
    # Between the two bands (tens of ms after the step) little is passed on.
    assert np.array(out)[30:100, 1].max() < 0.3 * 10.0


def test_filter_matches_the_continuous_response_at_a_mid_frequency():
    config = BandShapingConfig()
    f = BandShapingFilter(config, channels=1)
    dt, freq = 1e-3, 3.0
    t = np.arange(0, 20.0, dt)
    y = np.array([f.step(np.array([np.sin(2 * np.pi * freq * ti)]), dt)[0] for ti in t])
    amplitude = np.abs(y[-3000:]).max()
    assert amplitude == pytest.approx(frequency_response(config, np.array([freq]))[0], rel=0.05)


def test_band_edges_in_the_wrong_order_fail():
    with pytest.raises(ConfigError) as info:
        BandShapingConfig(low_cutoff_hz=30.0, high_cutoff_hz=20.0)
    assert info.value.key == "high_cutoff_hz"
