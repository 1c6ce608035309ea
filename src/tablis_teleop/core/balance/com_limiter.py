"""COM velocity limit by DCM/CCM in the PSR, then the extra COM low-pass (thesis 3.2.3, Fig 3.3).

Each cycle the commanded COM velocity ``v = (p_target − p_prev)/Δt`` is reduced
so that, after the step ``p = p_prev + v'Δt``,

* the extended DCM ``p + v'(1/ω + T_d)`` stays in the DCM hull (braking bound:
  the robot can still stop on both feet once the swing foot is down),
* the CCM ``p − v'/ω`` stays in the CCM hull (acceleration bound: a COM that
  leaves the CCM behind outside the feet needs a ZMP the feet cannot give),
* the COM ``p`` itself stays in the COM hull (static balance), which is
  deeper than the CCM hull (0.02 m vs 0.01 m, ours).

**Choice: the largest feasible velocity along the commanded one**
(``v' = s·v``, ``s ∈ [0, 1]`` maximal), not the projection of ``v`` onto the
feasible set. Reasons: the thesis speaks of *decelerating* the COM ("重心が減速
されている"); scaling never moves the COM in a direction the operator did not
command (a projection slides it along the PSR edge toward a corner, sideways
motion the operator cannot see coming); and it is exact and cheap: every
constraint point moves on a line through ``p_prev`` as ``s`` grows, so each
constraint is an interval of ``s`` found by clipping that line against the
hull's half-planes. The commanded target is first clamped to the nearest point
of the COM hull so that a target outside the PSR still gives the tangential
motion a projection would give, without the drift.

Why a solution exists: the hulls are nested (COM ⊂ CCM ⊂ DCM), so if
``p_prev`` is in the COM hull, ``s = 0`` is feasible (DCM = CCM = p_prev);
the COM bound keeps that true next cycle as long as the hull does not move
away from ``p`` (the swing-foot step is checked for that, :mod:`.assist`).
The COM hull must be strictly deeper than the CCM hull: with one hull for
both, a COM come to rest on its edge (target clamped there) can never move
inward again, because the CCM, which trails behind ``p`` by ``v/ω``, would
leave. With a deeper COM hull the CCM always has that depth as slack, so
every target inside gives ``s > 0``. The public implementation clamps the COM
to the safe-region hull itself (no margin), wider than its CCM hull, which
leaves states from which no velocity satisfies both bounds.

**Low-pass, then a guard.** The thesis smooths the limited COM with a
2nd-order IIR low-pass (Q = 0.5, no overshoot, 1.0 Hz [impl]; 0.4 Hz in
unknown-terrain mode) because velocity jumps from the limiter excite contact
chatter. A low-pass output is a weighted mean of past inputs, but when the PSR
or ``T_d`` changes (a foot rising quickly) its lagging velocity can push the
extended DCM out again. The output therefore passes the same velocity scaling
once more, from the previous *output* to the filter output. The guard is
rarely active (about 1 % of the cycles of the random benchmark streams, 0-3 %
per stream, with the defaults; ~10 % with forced landing off and ~46 % with an
overshooting Q = 0.9, so keep Q ≤ 0.5); it is what makes
"the extended DCM and CCM of the command sent to the IK are inside the PSR"
exact instead of approximate.

Ablation (thesis Fig 3.11-3.13): :class:`LimitMode` ``none`` (raw target),
``lpf_only`` and ``dcm_ccm_lpf`` (the assist).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tablis_teleop.core.balance.lipm import STANDARD_GRAVITY_MPS2, lipm_omega
from tablis_teleop.core.balance.support_region import ConvexPolygon

Array = NDArray[np.float64]

# A scale within this of 1 counts as "not limited" (rounding of the interval bounds).
_SCALE_EPS = 1e-12


class LimitMode(StrEnum):
    """COM limiting variant of the ablation experiment (thesis Fig 3.11-3.13)."""

    NONE = "none"
    LPF_ONLY = "lpf_only"
    DCM_CCM_LPF = "dcm_ccm_lpf"


def lowpass_transition(cutoff_hz: float, q: float, dt_s: float) -> Array:
    """Transition matrix ``Φ = exp(A Δt)`` of the 2nd-order low-pass error dynamics.

    The filter is ``H(s) = ω0² / (s² + (ω0/Q) s + ω0²)``, ``ω0 = 2π f0``. With
    the input ``u`` held over the step (zero-order hold), the error state
    ``e = (y − u, ẏ)`` obeys ``ė = A e``, ``A = [[0, 1], [−ω0², −ω0/Q]]``, so
    ``e(t + Δt) = Φ e(t)`` exactly. For a 2×2 matrix with ``λ = tr A / 2``
    and ``μ² = λ² − det A``::

        exp(A Δt) = e^{λΔt} [C I + S (A − λ I)],
        C = cosh μΔt, S = sinh(μΔt)/μ   (μ² > 0, Q < 0.5)
        C = cos  μΔt, S = sin(μΔt)/μ    (μ² < 0, Q > 0.5)
        C = 1,        S = Δt            (μ = 0, Q = 0.5: critically damped)
    """
    if not (cutoff_hz > 0.0 and q > 0.0 and dt_s > 0.0):
        raise ValueError(f"need cutoff_hz, q, dt_s > 0, got {cutoff_hz}, {q}, {dt_s}")
    w0 = 2.0 * math.pi * cutoff_hz
    lam = -0.5 * w0 / q
    mu2 = lam * lam - w0 * w0
    x = abs(mu2) * dt_s * dt_s
    if x < 1e-8:  # series of cosh/sinh (or cos/sin) around μ = 0, exact to O(x²)
        c = 1.0 + 0.5 * mu2 * dt_s * dt_s
        s = dt_s * (1.0 + mu2 * dt_s * dt_s / 6.0)
    elif mu2 > 0.0:
        mu = math.sqrt(mu2)
        c, s = math.cosh(mu * dt_s), math.sinh(mu * dt_s) / mu
    else:
        mu = math.sqrt(-mu2)
        c, s = math.cos(mu * dt_s), math.sin(mu * dt_s) / mu
    decay = math.exp(lam * dt_s)
    return decay * np.array([[c - s * lam, s], [-s * w0 * w0, c + s * (-w0 / q - lam)]])


class SecondOrderLowPass:
    """Vector 2nd-order IIR low-pass ``ω0² / (s² + (ω0/Q) s + ω0²)``, unit DC gain.

    Discretised exactly for a zero-order-held input (the same recursion as
    ``scipy.signal.cont2discrete(..., method="zoh")``, which the tests compare
    against), evaluated in closed form. Its state is the output and its rate
    ``(y, ẏ)``, so a varying ``dt`` changes nothing but the step length — a
    biquad's state would be tied to the coefficients of one ``dt``. Q = 0.5
    (the thesis default) is critically damped: no overshoot, and the output is
    a positively weighted mean of past inputs.
    """

    def __init__(self, cutoff_hz: float, q: float = 0.5, size: int = 3) -> None:
        """Create the filter; ``size`` is the length of the filtered vector."""
        if not (cutoff_hz > 0.0 and q > 0.0):
            raise ValueError(f"cutoff_hz and q must be > 0, got {cutoff_hz}, {q}")
        self._cutoff_hz = float(cutoff_hz)
        self._q = float(q)
        self._size = int(size)
        self._key: tuple[float, float] | None = None
        self._phi = np.eye(2)
        self._y = np.zeros(self._size)
        self._ydot = np.zeros(self._size)
        self._initialised = False

    @property
    def cutoff_hz(self) -> float:
        """Current cutoff frequency (Hz)."""
        return self._cutoff_hz

    @property
    def rate(self) -> Array:
        """Current output rate ``ẏ`` (units of x per second)."""
        return self._ydot.copy()

    def set_cutoff(self, cutoff_hz: float) -> None:
        """Change the cutoff; output and rate are kept (no jump)."""
        if not cutoff_hz > 0.0:
            raise ValueError(f"cutoff_hz must be > 0, got {cutoff_hz}")
        self._cutoff_hz = float(cutoff_hz)

    def reset(self, x: ArrayLike | None = None) -> None:
        """Rest at ``x`` (output ``x``, rate 0), or forget the state if None (next input passes)."""
        if x is None:
            self._initialised = False
            return
        self._y = np.asarray(x, dtype=float).reshape(self._size).copy()
        self._ydot = np.zeros(self._size)
        self._initialised = True

    def step(self, x: ArrayLike, dt_s: float) -> Array:
        """Filter the input ``x`` held over the ``dt_s`` since the previous step."""
        u = np.asarray(x, dtype=float).reshape(self._size)
        if not self._initialised:
            self.reset(u)
            return u.copy()
        key = (self._cutoff_hz, dt_s)
        if key != self._key:
            self._phi = lowpass_transition(self._cutoff_hz, self._q, dt_s)
            self._key = key
        (p00, p01), (p10, p11) = self._phi
        err = self._y - u
        self._y = u + p00 * err + p01 * self._ydot
        self._ydot = p10 * err + p11 * self._ydot
        return self._y.copy()


def velocity_scale(
    origin_xy: ArrayLike,
    velocity_mps: ArrayLike,
    dt_s: float,
    omega_radps: float,
    landing_delay_s: float,
    dcm_region: ConvexPolygon,
    ccm_region: ConvexPolygon,
    com_region: ConvexPolygon,
) -> tuple[float, bool]:
    """Largest ``s ∈ [0, 1]`` such that the step ``p = o + s·v·Δt`` keeps every bound.

    With ``v' = s v`` the three constrained points move on lines through ``o``::

        COM      p      = o + s v Δt                   ∈ COM hull
        ext-DCM  p̂_DCM = o + s v (Δt + 1/ω + T_d)     ∈ DCM hull
        CCM      p_CCM  = o + s v (Δt − 1/ω)           ∈ CCM hull

    so each bound is an interval of ``s`` (line clipping against the hull).

    Returns:
        ``(s, feasible)``. When the intervals do not meet (only possible if
        ``o`` starts outside a hull), the COM and DCM bounds are kept and the
        CCM one is given up (``feasible`` False, ``s`` the kept value nearest to
        the CCM interval); if even those do not meet, only the DCM bound is kept
        (the largest ``s`` it allows, else 0).

    """
    ox, oy = float(origin_xy[0]), float(origin_xy[1])  # type: ignore[index]
    vx, vy = float(velocity_mps[0]), float(velocity_mps[1])  # type: ignore[index]
    if vx == 0.0 and vy == 0.0:
        return 1.0, True
    if dcm_region.is_degenerate or ccm_region.is_degenerate or com_region.is_degenerate:
        return 0.0, False
    reach_s = 1.0 / omega_radps
    c_dcm = dt_s + reach_s + landing_delay_s
    c_ccm = dt_s - reach_s
    dcm_lo, dcm_hi = dcm_region.ray_interval((ox, oy), (vx * c_dcm, vy * c_dcm))
    com_lo, com_hi = com_region.ray_interval((ox, oy), (vx * dt_s, vy * dt_s))
    ccm_lo, ccm_hi = ccm_region.ray_interval((ox, oy), (vx * c_ccm, vy * c_ccm))
    lo_hard, hi_hard = max(0.0, dcm_lo, com_lo), min(1.0, dcm_hi, com_hi)
    if lo_hard > hi_hard:
        # Recovery (origin outside the COM hull: after a mode switch or an outside
        # start): keep only the DCM bound. Toward a target inside, the extended-DCM
        # line crosses the DCM hull for some s in (0, 1), so the COM moves back in.
        lo, hi = max(0.0, dcm_lo), min(1.0, dcm_hi)
        return (hi, False) if lo <= hi else (0.0, False)
    lo, hi = max(lo_hard, ccm_lo), min(hi_hard, ccm_hi)
    if lo <= hi:
        return hi, True
    # The CCM interval lies wholly below or above the hard one: take the nearest end.
    return (lo_hard if ccm_hi < lo_hard else hi_hard), False


@dataclass(frozen=True, eq=False)
class ComLimiterOutput:
    """One cycle of :class:`ComLimiter`.

    Attributes:
        com_m: (3,) COM position sent on (x, y limited and filtered; z filtered).
        com_velocity_mps: (2,) horizontal velocity of ``com_m`` (backward difference).
        omega_radps: LIPM ``ω`` of the output COM height, used by every bound.
        limited: the limiter reduced the commanded velocity or clamped the target.
        velocity_scale: ``s`` of the limiter (1 = commanded velocity kept).
        guard_active: the output guard reduced the filtered motion.
        feasible: False if some bound could not be met this cycle.

    """

    com_m: Array
    com_velocity_mps: Array
    omega_radps: float
    limited: bool
    velocity_scale: float
    guard_active: bool
    feasible: bool


class ComLimiter:
    """Stateful COM filter: velocity limit (DCM/CCM in the PSR), low-pass, output guard.

    The height is filtered first, so ``ω = sqrt(g / (z_out − z_floor))`` is
    that of the COM actually sent, and the DCM/CCM bounds hold for it exactly.
    """

    def __init__(
        self,
        mode: LimitMode | str,
        cutoff_hz: float = 1.0,
        q: float = 0.5,
        gravity_mps2: float = STANDARD_GRAVITY_MPS2,
        com_height_min_m: float = 0.2,
    ) -> None:
        """Create the filter in ``mode`` with the extra COM low-pass at ``cutoff_hz``.

        ``com_height_min_m`` bounds the LIPM height from below (guards ``ω``).
        """
        self._mode = LimitMode(mode)
        self._lpf_xy = SecondOrderLowPass(cutoff_hz, q, size=2)
        self._lpf_z = SecondOrderLowPass(cutoff_hz, q, size=1)
        self._gravity_mps2 = gravity_mps2
        self._height_min_m = com_height_min_m
        self._limited_m = np.zeros(3)
        self._output_m = np.zeros(3)
        self._initialised = False

    @property
    def mode(self) -> LimitMode:
        """Current limiting variant."""
        return self._mode

    def set_mode(self, mode: LimitMode | str) -> None:
        """Switch the variant; the filter continues from the current output."""
        new_mode = LimitMode(mode)
        if new_mode != self._mode and self._initialised:
            self.reset(self._output_m)
        self._mode = new_mode

    def set_cutoff(self, cutoff_hz: float) -> None:
        """Change the extra COM low-pass cutoff (unknown-terrain mode uses 0.4 Hz)."""
        self._lpf_xy.set_cutoff(cutoff_hz)
        self._lpf_z.set_cutoff(cutoff_hz)

    @property
    def anchors_xy(self) -> tuple[Array, Array]:
        """Limited and output COM (x, y) of the last cycle: the next cycle starts from them."""
        return self._limited_m[:2].copy(), self._output_m[:2].copy()

    @property
    def output_m(self) -> Array:
        """Last output COM position (3,)."""
        return self._output_m.copy()

    def omega_at(self, com_z_m: float, floor_z_m: float) -> float:
        """``ω`` of a COM at ``com_z_m`` above a floor at ``floor_z_m`` (height bounded below)."""
        return lipm_omega(max(self._height_min_m, com_z_m - floor_z_m), self._gravity_mps2)

    def reset(self, com_m: ArrayLike) -> None:
        """Rest at ``com_m`` (3,): zero velocity, filter settled."""
        p = np.asarray(com_m, dtype=float).reshape(3)
        self._limited_m = p.copy()
        self._output_m = p.copy()
        self._lpf_xy.reset(p[:2])
        self._lpf_z.reset(p[2:])
        self._initialised = True

    def step(
        self,
        target_m: ArrayLike,
        dt_s: float,
        floor_z_m: float,
        landing_delay_s: float,
        dcm_region: ConvexPolygon,
        ccm_region: ConvexPolygon,
        com_region: ConvexPolygon,
    ) -> ComLimiterOutput:
        """Advance one cycle toward the commanded COM ``target_m`` (3,).

        ``floor_z_m`` is the floor height for the LIPM height; ``dcm_region``,
        ``ccm_region`` and ``com_region`` are the PSR hulls with the DCM, CCM
        and COM margins (nested: COM ⊂ CCM ⊂ DCM); ``landing_delay_s`` is
        ``T_d`` of the current swing height.
        """
        target = np.asarray(target_m, dtype=float).reshape(3)
        if not self._initialised:
            self.reset(target)
        px, py = float(self._output_m[0]), float(self._output_m[1])
        limited, scale, guard, feasible = False, 1.0, False, True
        if self._mode is LimitMode.NONE:
            # Filters follow the raw target, so switching to a filtered mode starts without a jump.
            self.reset(target)
            omega = self.omega_at(float(target[2]), floor_z_m)
        elif self._mode is LimitMode.LPF_ONLY:
            z = float(self._lpf_z.step(target[2:], dt_s)[0])
            xy = self._lpf_xy.step(target[:2], dt_s)
            self._limited_m = target.copy()
            self._output_m = np.array([xy[0], xy[1], z])
            omega = self.omega_at(z, floor_z_m)
        else:
            z = float(self._lpf_z.step(target[2:], dt_s)[0])
            omega = self.omega_at(z, floor_z_m)
            gx, gy = float(target[0]), float(target[1])
            if not com_region.contains((gx, gy)):
                gx, gy = com_region.nearest_point((gx, gy))
                limited = True
            sx, sy = float(self._limited_m[0]), float(self._limited_m[1])
            vx, vy = (gx - sx) / dt_s, (gy - sy) / dt_s
            regions = (dcm_region, ccm_region, com_region)
            scale, feasible = velocity_scale(
                (sx, sy), (vx, vy), dt_s, omega, landing_delay_s, *regions
            )
            limited = limited or scale < 1.0 - _SCALE_EPS
            step_s = scale * dt_s
            self._limited_m = np.array([sx + vx * step_s, sy + vy * step_s, target[2]])
            filtered = self._lpf_xy.step(self._limited_m[:2], dt_s)
            wx, wy = (float(filtered[0]) - px) / dt_s, (float(filtered[1]) - py) / dt_s
            guard_scale, guard_feasible = velocity_scale(
                (px, py), (wx, wy), dt_s, omega, landing_delay_s, *regions
            )
            guard = guard_scale < 1.0 - _SCALE_EPS
            feasible = feasible and guard_feasible
            guard_step_s = guard_scale * dt_s
            self._output_m = np.array([px + wx * guard_step_s, py + wy * guard_step_s, z])
        velocity_out = np.array([(self._output_m[0] - px) / dt_s, (self._output_m[1] - py) / dt_s])
        return ComLimiterOutput(
            com_m=self._output_m.copy(),
            com_velocity_mps=velocity_out,
            omega_radps=omega,
            limited=limited,
            velocity_scale=scale,
            guard_active=guard,
            feasible=feasible,
        )
