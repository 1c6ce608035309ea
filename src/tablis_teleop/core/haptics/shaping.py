"""Frequency shaping of the fed-back slave force (thesis 5.4, Fig 5.8-5.9).

The fed-back wrench is split into three bands with their own gains::

    H(s) = g_low · L(s) + g_mid · (1 − L(s) − Hh(s)) + g_high · Hh(s)

``L`` is a Butterworth low-pass at ``low_cutoff_hz``, ``Hh`` a Butterworth
high-pass at ``high_cutoff_hz`` (order ``order``). With all three gains 1,
``H = 1``; lowering ``g_mid`` makes the band-stop of Fig 5.8: keep the
static load (low band) and the contact impact / texture (high band),
attenuate the middle band where the delayed loop resonates. The [impl]
defaults are the split of the public implementation: 20 Hz high-pass with
gain 1 plus 0.3 Hz low-pass with gain 0.2 and nothing in between.

:class:`BandShapingFilter` is the discrete filter (bilinear transform of
``H`` at the step's ``dt``, state space, vectorised over channels) with
``reset()`` and ``step(x, dt)``; :func:`frequency_response` gives ``|H|``
for Bode plots.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType

import numpy as np
from numpy.typing import NDArray

from tablis_teleop.core.config import param, require

Vec = NDArray[np.float64]


@dataclass(frozen=True)
class BandShapingConfig:
    """Three-band gains and cut-offs (defaults: [impl] 20 Hz HP x1 + 0.3 Hz LP x0.2)."""

    low_cutoff_hz: float = param(0.3, "low-pass cut-off of the static band (Hz)", lo=1e-3, hi=500.0)
    high_cutoff_hz: float = param(
        20.0, "high-pass cut-off of the contact band (Hz)", lo=1e-3, hi=500.0
    )
    low_gain: float = param(0.2, "gain of the low band", lo=0.0, hi=10.0)
    mid_gain: float = param(0.0, "gain of the middle band (band-stop depth)", lo=0.0, hi=10.0)
    high_gain: float = param(1.0, "gain of the high band", lo=0.0, hi=10.0)
    order: int = param(1, "Butterworth order of both band edges", lo=1, hi=4)

    def __post_init__(self) -> None:
        require(
            self.low_cutoff_hz < self.high_cutoff_hz,
            "BandShapingConfig",
            "high_cutoff_hz",
            self.high_cutoff_hz,
            f"must be above low_cutoff_hz {self.low_cutoff_hz}",
        )


def _signal() -> ModuleType:
    """``scipy.signal``, imported when a filter is designed, not with this module.

    Importing it costs ~0.8 s of CPU (it pulls in scipy.stats); the processes
    that import this module only for its config types (the TABLIS sim, through
    the master model) do not pay that at every start.
    """
    from scipy import signal

    return signal


def _polyadd(a: Vec, b: Vec) -> Vec:
    size = max(len(a), len(b))
    return np.pad(a, (size - len(a), 0)) + np.pad(b, (size - len(b), 0))


def transfer_function(config: BandShapingConfig) -> tuple[Vec, Vec]:
    """Continuous ``H(s)`` as (numerator, denominator) polynomial coefficients."""
    signal = _signal()
    w_low, w_high = 2 * np.pi * config.low_cutoff_hz, 2 * np.pi * config.high_cutoff_hz
    b_l, a_l = signal.butter(config.order, w_low, btype="low", analog=True)
    b_h, a_h = signal.butter(config.order, w_high, btype="high", analog=True)
    den = np.polymul(a_l, a_h)
    g_l, g_m, g_h = config.low_gain, config.mid_gain, config.high_gain
    # H = g_m + (g_l − g_m) L + (g_h − g_m) Hh over the common denominator.
    num = _polyadd(
        g_m * den,
        _polyadd((g_l - g_m) * np.polymul(b_l, a_h), (g_h - g_m) * np.polymul(b_h, a_l)),
    )
    return num, den


def frequency_response(config: BandShapingConfig, frequencies_hz: Vec) -> Vec:
    """``|H(j 2π f)|`` at ``frequencies_hz`` (dimensionless)."""
    num, den = transfer_function(config)
    _, response = _signal().freqs(num, den, worN=2 * np.pi * np.asarray(frequencies_hz))
    return np.abs(response)


class BandShapingFilter:
    """Discrete :func:`transfer_function` on ``channels`` signals at once."""

    def __init__(self, config: BandShapingConfig, channels: int) -> None:
        self.config = config
        self.channels = channels
        self._num, self._den = transfer_function(config)
        self._dt_s = -1.0
        self._state: Vec | None = None

    def _discretise(self, dt_s: float) -> None:
        signal = _signal()
        a, b, c, d = signal.tf2ss(self._num, self._den)
        ad, bd, cd, dd, _ = signal.cont2discrete((a, b, c, d), dt_s, method="bilinear")
        self._a, self._b = np.asarray(ad), np.asarray(bd)
        self._c, self._d = np.asarray(cd), float(np.asarray(dd).item())
        self._dt_s = dt_s
        self._state = None  # a new discretisation has a different state basis

    def reset(self) -> None:
        """Forget the history; the next input starts the filter at its steady state."""
        self._state = None

    def step(self, x: Vec, dt_s: float) -> Vec:
        """Filter one sample ``x`` (channels,) taken ``dt_s`` after the previous one."""
        if abs(dt_s - self._dt_s) > 1e-3 * self._dt_s:
            self._discretise(dt_s)
        if self._state is None:
            # Start at the steady state of x: a wrench that is already there
            # (a slave standing on its feet) gives no high-pass kick.
            eye = np.eye(self._a.shape[0])
            self._state = np.linalg.solve(eye - self._a, self._b) @ x[None, :]
        y = (self._c @ self._state)[0] + self._d * x
        self._state = self._a @ self._state + self._b @ x[None, :]
        return y
