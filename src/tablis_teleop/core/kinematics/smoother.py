r"""Per-cycle cubic-spline joint smoother with average-speed limits (thesis 3.4.2, Eq 3.28–3.34).

Every control cycle a cubic is planned from the current state ``(q, q̇)`` to
the IK output ``(q_ref, q̇_ref = 0)`` and only its first step is output::

    a0 = q,  a1 = q̇,
    a2 = (−3q + 3q_ref − 2q̇T − q̇_ref T) / T²,
    a3 = ( 2q − 2q_ref +  q̇T + q̇_ref T) / T³,
    T_i = |q_ref,i − q_i| / V_avg,i,   T = max_i T_i   (all joints arrive together)
    q(t+Δt) = a3 Δt³ + a2 Δt² + a1 Δt + a0,   q̇(t+Δt) = 3a3 Δt² + 2a2 Δt + a1

``T`` is floored at ``Δt``, where the step lands exactly on ``q_ref``; so a
target that moves less than ``V_avg Δt`` per cycle is tracked point to point
(Fig 3.8 right), while a jump is followed at about the maximum speed along
an inexact path (Fig 3.8 left).

Each *plan* has average speed ``|Δq_i| / T ≤ V_avg,i``. Because the plan is
redone every cycle from the moving state, the executed motion of a jump
does not: from rest it accelerates until ``q̇ ≈ 1.5 V_avg`` (where the plan's
initial acceleration vanishes), cruises and stops abruptly on arrival,
arriving after ≈ 0.88 ``|Δq| / V_avg``. ``duration_rule="peak_limited"``
stretches the plan with the current speed, ``T_i = |Δq_i| / V_i · (1 +
|q̇_i| / (2 V_i))``, which equals Eq 3.32 from rest and caps the cruise speed
at ``V_avg`` (arrival ≈ 1.2 ``|Δq| / V_avg``). The thesis rule is the default.

Configurations on a Lie group (the floating base) are handled through
``difference``/``integrate`` callables: the spline runs in the tangent space
at the current configuration (:func:`whole_body_smoother`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from tablis_teleop.core.config import require
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.kinematics.robot_model import RobotModel

Vec = NDArray[np.float64]

DURATION_RULES = ("thesis", "peak_limited")


@dataclass(frozen=True)
class SmootherConfig:
    """Smoother settings.

    Attributes:
        duration_rule: ``"thesis"`` (Eq 3.32) or ``"peak_limited"`` (see module doc).
        min_duration_s: floor of ``T`` besides ``dt`` (0: land within one cycle).

    """

    duration_rule: str = "thesis"
    min_duration_s: float = 0.0

    def __post_init__(self) -> None:
        name = type(self).__name__
        require(
            self.duration_rule in DURATION_RULES,
            name,
            "duration_rule",
            self.duration_rule,
            f"one of {DURATION_RULES}",
        )
        require(self.min_duration_s >= 0.0, name, "min_duration_s", self.min_duration_s, ">= 0")


@dataclass(frozen=True, eq=False)
class SmootherState:
    """Smoother output after one step.

    Attributes:
        q: new position (configuration for a Lie group).
        qd: new velocity (tangent vector; rad/s, m/s for base translation): the
            plan's velocity at ``t + Δt``, the state of the next plan. It is 0
            while tracking point to point (each plan ends within the cycle).
        qd_average: this cycle's displacement divided by ``Δt`` (same units):
            the velocity to publish alongside ``q``.
        duration_s: the common arrival time ``T`` of this cycle's plan.

    """

    q: Vec
    qd: Vec
    qd_average: Vec
    duration_s: float


def spline_duration(
    delta: Vec, qd: Vec, v_avg: Vec, dt: float, rule: str = "thesis", min_duration_s: float = 0.0
) -> float:
    """Common arrival time ``T = max(max_i T_i, dt, min_duration_s)`` (Eq 3.32–3.33).

    Args:
        delta: ``q_ref − q`` per coordinate.
        qd: current velocity (used by ``rule="peak_limited"`` only).
        v_avg: average maximum speed per coordinate (> 0).
        dt: control period (s).
        rule: ``"thesis"`` or ``"peak_limited"``.
        min_duration_s: extra floor.

    """
    t_i = np.abs(delta) / v_avg
    if rule == "peak_limited":
        t_i *= 1.0 + 0.5 * np.abs(qd) / v_avg
    longest = float(t_i.max()) if t_i.size else 0.0
    return max(longest, dt, min_duration_s)


def spline_step(
    delta: Vec, qd: Vec, duration_s: float, dt: float, qd_ref: Vec | float = 0.0
) -> tuple[Vec, Vec]:
    """Displacement and velocity after ``dt`` along the cubic of Eq 3.28–3.31.

    With the current position as origin (``a0 = 0``), ``delta = q_ref − q``.

    Returns:
        ``(q(t+dt) − q(t), q̇(t+dt))``.

    """
    t = duration_s
    a1 = qd
    a2 = (3.0 * delta - 2.0 * qd * t - qd_ref * t) / (t * t)
    a3 = (-2.0 * delta + qd * t + qd_ref * t) / (t * t * t)
    step = ((a3 * dt + a2) * dt + a1) * dt
    velocity = (3.0 * a3 * dt + 2.0 * a2) * dt + a1
    return step, velocity


class SplineSmoother:
    """Stateful per-cycle spline smoother (``reset`` then ``step`` every cycle).

    Args:
        v_avg: average maximum speed per tangent coordinate (> 0).
        config: smoother settings.
        difference: ``difference(q, q_ref) -> tangent`` (default ``q_ref − q``).
        integrate: ``integrate(q, tangent) -> q`` (default ``q + tangent``).
        project: ``project(q, qd) -> (q, qd)`` applied after each step, e.g. to
            clip into joint limits: a plan that starts moving away from its
            target can briefly overshoot (default none).

    """

    def __init__(
        self,
        v_avg: Vec,
        config: SmootherConfig | None = None,
        difference: Callable[[Vec, Vec], Vec] | None = None,
        integrate: Callable[[Vec, Vec], Vec] | None = None,
        project: Callable[[Vec, Vec], tuple[Vec, Vec]] | None = None,
    ) -> None:
        v = np.asarray(v_avg, dtype=float).reshape(-1)
        if not (np.all(np.isfinite(v)) and np.all(v > 0.0)):
            raise ValueError("v_avg must be finite and > 0")
        self.v_avg = v
        self.config = config or SmootherConfig()
        self._difference = difference or (lambda q, q_ref: q_ref - q)
        self._integrate = integrate or (lambda q, step: q + step)
        self._project = project
        self._q: Vec | None = None
        self._qd = np.zeros_like(v)

    @property
    def q(self) -> Vec | None:
        """Current position (``None`` before :meth:`reset`)."""
        return None if self._q is None else self._q.copy()

    @property
    def qd(self) -> Vec:
        """Current velocity."""
        return self._qd.copy()

    def reset(self, q: Vec, qd: Vec | None = None) -> None:
        """Start from position ``q`` with velocity ``qd`` (default rest)."""
        self._q = np.array(q, dtype=float)
        self._qd = np.zeros_like(self.v_avg) if qd is None else np.array(qd, dtype=float)
        if self._qd.shape != self.v_avg.shape:
            raise ValueError(f"qd must have {self.v_avg.size} entries")

    def step(self, q_ref: Vec, dt: float, qd_ref: Vec | float = 0.0) -> SmootherState:
        """Advance one control period toward ``q_ref`` and return the new state.

        Args:
            q_ref: target (the IK output of this cycle).
            dt: control period (s, > 0).
            qd_ref: target end velocity (thesis: 0).

        Raises:
            InputRejected: non-finite ``q_ref``.
            ValueError: ``dt <= 0`` or :meth:`reset` not called.

        """
        if self._q is None:
            raise ValueError("call reset() before step()")
        if not dt > 0.0:
            raise ValueError(f"dt must be > 0, got {dt}")
        q_ref = np.asarray(q_ref, dtype=float)
        if not np.isfinite(q_ref).all():
            raise InputRejected("q_ref", q_ref.tolist()[:8], "non-finite")
        delta = self._difference(self._q, q_ref)
        duration = spline_duration(
            delta, self._qd, self.v_avg, dt, self.config.duration_rule, self.config.min_duration_s
        )
        previous = self._q
        if duration <= dt:
            # The plan ends within this cycle: land exactly (avoids round-off drift).
            self._q = q_ref.copy()
            self._qd = np.broadcast_to(np.asarray(qd_ref, dtype=float), self.v_avg.shape).copy()
        else:
            step, self._qd = spline_step(delta, self._qd, duration, dt, qd_ref)
            self._q = self._integrate(self._q, step)
        if self._project is not None:
            self._q, self._qd = self._project(self._q, self._qd)
        average = self._difference(previous, self._q) / dt
        return SmootherState(self._q.copy(), self._qd.copy(), average, duration)


def whole_body_smoother(robot: RobotModel, config: SmootherConfig | None = None) -> SplineSmoother:
    """Smoother over the robot's floating-base configuration (nq) with ``robot.v_avg_tangent``.

    The base pose is interpolated like the joints (its pose feeds the COM
    reference), in the tangent space at the current configuration; its
    velocity is the base twist in the base frame. Carrying that twist from
    one cycle's tangent space to the next is neglected (an O(ω Δt) effect).
    Joints are clipped into the robot's limits, their velocity zeroed there.
    """
    model = robot.model
    lower = np.asarray(robot.joint_lower_rad)
    upper = np.asarray(robot.joint_upper_rad)

    def difference(q: Vec, q_ref: Vec) -> Vec:
        return np.asarray(pin.difference(model, q, q_ref))

    def integrate(q: Vec, step: Vec) -> Vec:
        return np.asarray(pin.integrate(model, q, step))

    def project(q: Vec, qd: Vec) -> tuple[Vec, Vec]:
        theta = q[7:]
        outside = (theta < lower) | (theta > upper)
        if outside.any():
            np.clip(theta, lower, upper, out=theta)
            qd[6:][outside] = 0.0
        return q, qd

    return SplineSmoother(np.asarray(robot.v_avg_tangent), config, difference, integrate, project)
