"""Signal comparisons used by the metrics: lag by cross-correlation, RMS error.

Both signals are resampled on a common uniform grid first (recordings are
event-stamped), the means removed, and the lag is the shift of the
cross-correlation peak: positive when ``response`` trails ``reference``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal


@dataclass(frozen=True)
class Comparison:
    """How ``response`` follows ``reference``."""

    lag_s: float  # > 0: the response trails
    rms_error: float  # after shifting the response back by the lag
    rms_error_unshifted: float
    correlation: float  # normalised peak correlation (1: same shape)
    samples: int


def resample(t_s: np.ndarray, x: np.ndarray, grid_s: np.ndarray) -> np.ndarray:
    """Linear interpolation of ``x(t)`` (1-D or (N, k)) on ``grid_s``."""
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        return np.interp(grid_s, t_s, x)
    return np.stack([np.interp(grid_s, t_s, x[:, i]) for i in range(x.shape[1])], axis=1)


def compare(t_ref_s, reference, t_resp_s, response, dt_s: float = 0.01,
            max_lag_s: float = 3.0) -> Comparison | None:  # fmt: skip
    """Lag and error of ``response`` against ``reference`` (1-D or (N, k) arrays).

    Returns None when the signals do not overlap for at least 2 s or the
    reference does not move (a lag is then meaningless).
    """
    t_ref_s, t_resp_s = np.asarray(t_ref_s, float), np.asarray(t_resp_s, float)
    if len(t_ref_s) < 4 or len(t_resp_s) < 4:
        return None
    start, end = max(t_ref_s[0], t_resp_s[0]), min(t_ref_s[-1], t_resp_s[-1])
    if end - start < 2.0:
        return None
    grid = np.arange(start, end, dt_s)
    a = resample(t_ref_s, reference, grid)
    b = resample(t_resp_s, response, grid)
    a2, b2 = a.reshape(len(grid), -1), b.reshape(len(grid), -1)
    a0, b0 = a2 - a2.mean(axis=0), b2 - b2.mean(axis=0)
    if np.sqrt((a0**2).sum(axis=1).mean()) < 1e-4:
        return None
    max_shift = min(int(max_lag_s / dt_s), len(grid) // 2)
    corr = sum(signal.correlate(b0[:, i], a0[:, i], mode="full", method="fft")
               for i in range(a0.shape[1]))  # fmt: skip
    lags = signal.correlation_lags(len(grid), len(grid), mode="full")
    # Unbiased: divide by the overlap, or the peak is pulled toward zero lag.
    corr = corr / (len(grid) - np.abs(lags))
    window = np.abs(lags) <= max_shift
    k = int(lags[window][np.argmax(corr[window])])
    norm = np.sqrt((a0**2).sum() * (b0**2).sum()) / len(grid)
    shifted_a = a2[: len(grid) - k] if k >= 0 else a2[-k:]
    shifted_b = b2[k:] if k >= 0 else b2[: len(grid) + k]
    return Comparison(
        lag_s=k * dt_s,
        rms_error=float(np.sqrt(((shifted_b - shifted_a) ** 2).sum(axis=1).mean())),
        rms_error_unshifted=float(np.sqrt(((b2 - a2) ** 2).sum(axis=1).mean())),
        correlation=float(corr[window].max() / norm) if norm > 0 else 0.0,
        samples=len(grid),
    )
