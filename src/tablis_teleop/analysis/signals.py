"""Signal comparisons used by the metrics: lag by cross-correlation, RMS error.

Both signals are resampled on a common uniform grid first (recordings are
event-stamped) and the lag is the shift of the cross-correlation peak:
positive when ``response`` trails ``reference``. At each shift the correlation
is computed on the overlap only, with the overlap's own means removed
(Pearson per lag): dividing a whole-signal correlation by the overlap length
instead still pulls the peak off when the signal has slow components.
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
    a0 = a2 - a2.mean(axis=0)
    if np.sqrt((a0**2).sum(axis=1).mean()) < 1e-4:
        return None
    max_shift = min(int(max_lag_s / dt_s), len(grid) // 2)
    lags = signal.correlation_lags(len(grid), len(grid), mode="full")
    corr = _overlap_correlation(a2, b2, lags)
    window = np.abs(lags) <= max_shift
    k = int(lags[window][np.argmax(corr[window])])
    shifted_a = a2[: len(grid) - k] if k >= 0 else a2[-k:]
    shifted_b = b2[k:] if k >= 0 else b2[: len(grid) + k]
    return Comparison(
        lag_s=k * dt_s,
        rms_error=float(np.sqrt(((shifted_b - shifted_a) ** 2).sum(axis=1).mean())),
        rms_error_unshifted=float(np.sqrt(((b2 - a2) ** 2).sum(axis=1).mean())),
        correlation=float(corr[window].max()),
        samples=len(grid),
    )


def _overlap_correlation(a: np.ndarray, b: np.ndarray, lags: np.ndarray) -> np.ndarray:
    """Pearson correlation of ``b[n + k]`` with ``a[n]`` over their overlap, per lag ``k``.

    ``a``, ``b``: (N, k) on the same grid; the axes are pooled (summed
    covariances over summed variances). Window sums come from cumulative sums,
    the cross term from an FFT correlation, so the cost is O(N log N).
    """
    n = len(a)
    cov = np.zeros(len(lags))
    var_a = np.zeros(len(lags))
    var_b = np.zeros(len(lags))
    overlap = (n - np.abs(lags)).astype(float)
    # overlap of a: [max(0, -k), n - max(0, k)); of b: [max(0, k), n - max(0, -k))
    a_lo, a_hi = np.maximum(0, -lags), n - np.maximum(0, lags)
    b_lo, b_hi = np.maximum(0, lags), n - np.maximum(0, -lags)
    for i in range(a.shape[1]):
        x, y = a[:, i] - a[:, i].mean(), b[:, i] - b[:, i].mean()  # (conditioning only)
        sxy = signal.correlate(y, x, mode="full", method="fft")
        cx, cy = np.concatenate([[0.0], np.cumsum(x)]), np.concatenate([[0.0], np.cumsum(y)])
        cxx = np.concatenate([[0.0], np.cumsum(x * x)])
        cyy = np.concatenate([[0.0], np.cumsum(y * y)])
        sx, sy = cx[a_hi] - cx[a_lo], cy[b_hi] - cy[b_lo]
        cov += sxy - sx * sy / overlap
        var_a += cxx[a_hi] - cxx[a_lo] - sx**2 / overlap
        var_b += cyy[b_hi] - cyy[b_lo] - sy**2 / overlap
    denom = np.sqrt(np.clip(var_a, 0.0, None) * np.clip(var_b, 0.0, None))
    return np.where(denom > 0, cov / np.where(denom > 0, denom, 1.0), 0.0)
