"""decay_time_s: how long a contact's mid-band ring lasts, on signals with known answers."""

import math

import numpy as np
import pytest

from tablis_teleop.analysis.metrics import decay_time_s

DT_S = 2e-3
T_S = np.arange(0.0, 4.0, DT_S)


def _contact(tau_s: float, ring_n: float = 40.0, freq_hz: float = 4.0, step_n=100.0) -> np.ndarray:
    """A ``step_n`` contact at 0.5 s with a ``freq_hz`` ring decaying with ``tau_s``."""
    after = T_S >= 0.5
    tau = T_S - 0.5
    ring = ring_n * np.exp(-tau / tau_s) * np.sin(2 * math.pi * freq_hz * tau)
    return np.where(after, step_n + ring, 0.0)


def test_decaying_ring_reads_its_time_constant():
    # A ring alone: its envelope e^(-t/τ) falls to 20 % after τ ln 5 (band-pass smear ±0.1 s).
    for tau_s in (0.2, 0.4):
        decay = decay_time_s(T_S, _contact(tau_s, step_n=0.0))
        assert abs(decay - tau_s * math.log(5.0)) < 0.1, (tau_s, decay)


def test_slower_ring_takes_longer_and_a_sustained_ring_never_decays():
    fast, slow = decay_time_s(T_S, _contact(0.15)), decay_time_s(T_S, _contact(0.6))
    assert fast < slow
    sustained = decay_time_s(T_S, _contact(1e9))
    assert sustained == math.inf


def test_channels_share_one_envelope_and_nan_rows_are_dropped():
    x = np.stack([_contact(0.3), 0.5 * _contact(0.3)], axis=1)
    one = decay_time_s(T_S, x[:, 0])
    x[100, 1] = np.nan
    assert decay_time_s(T_S, x) == pytest.approx(one, abs=0.02)


def test_flat_signal_and_bad_inputs():
    assert decay_time_s(T_S, np.full_like(T_S, 5.0)) == 0.0
    with pytest.raises(ValueError, match="cannot resolve"):
        decay_time_s(T_S[::40], _contact(0.3)[::40])  # 12.5 Hz sampling
    with pytest.raises(ValueError, match="shorter"):
        decay_time_s(T_S[:500], _contact(0.3)[:500])
