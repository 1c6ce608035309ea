"""Forced swing-foot landing and landing-velocity limits (thesis 3.3, steps 2-3 of the cycle).

**Forced landing (3.3.1).** The monitored points are (a) the ZMP of the
smoothed command (after IK and the joint smoother), (b) the measured ZMP and
(c) the extended DCM. For a swing foot ``f`` with support foot ``o``:

* *lock*: ``f`` may leave the floor only while (a) and (b) are at least
  ``lock_margin_m`` (0.02 m [impl]) inside the safe region of ``o`` — the
  robot has really shifted its weight onto ``o``. Otherwise the foot is held
  on the floor (``LOCKED_FOR_LANDING``) although the operator lifts it.
* *lower now*: an airborne ``f`` is sent down at once (``LOCKED_FOR_LANDING``
  in the air: "forced to stay on / return to the floor") when (a) or (b) come
  back within ``lock_margin_m − hysteresis_m`` of the edge of ``o``, or (c)
  leaves ``o``, on the side of ``f`` (thesis: lowering only helps when the
  point swings toward the swing foot). A foot the operator puts down
  descends as ``LANDING`` and may rise again if the operator lifts it.
* *persistence* (ours): the ZMP triggers of *lower now* must hold for
  ``zmp_persistence_s`` (0.04 s) before the foot is sent down. The ZMP of
  the smoothed command is a second difference of the IK posture's COM: a
  leg that starts to move makes sub-millimetre COM transients of the IK and
  smoother that swing it by 5-10 cm for 20-40 ms (measured at the lift-off
  of the high kick on Talos), which would force every fast lift down at
  once. The extended-DCM trigger, computed from the assist's own smooth
  output, stays immediate, and so does the lock before lift-off.
* *hysteresis*: besides the two thresholds for the ZMP, a forced landing is
  latched: the foot goes all the way down and stays until the operator has put
  the foot down once (intent landed) — otherwise a foot held up by the
  operator would lift and be forced down again in a loop. The latch is also
  set at reset, so no foot lifts before the operator has stood on it.
* at most one foot is ever off the floor; if both may lift in the same cycle
  (overlapping feet), the one whose support holds the ZMP deeper lifts.

**Landing-velocity limits (3.3.2).** Downward speed falls as the foot nears
the floor [impl]::

    v_down ≤ max(v_min, min(V_f_max, k (z − z_floor))),   k = k0 · penalty,
    penalty = clip(1 + (0.2 − |y_COM − y_foot|) · 5, 1, 2)

(k0 = 4 /s, v_min = 0.01 m/s so the foot still arrives, V_f_max = 0.4 m/s, or
0.1 m/s on unknown terrain). The foot also rises at most at V_f_max (ours:
the public implementation low-passes the feet instead; without any bound a
foot lifted in one cycle makes ``T_d`` jump and the COM stop dead). The
thesis asks for the horizontal speed to fall near the floor as well
(cycloid-like vertical entry) but gives no numbers; here
``v_xy ≤ min(v_xy_max, k_xy (z − z_floor))`` with k_xy = 10 /s, 1 m/s
(our choice): proportional to the height, so the foot arrives with zero slip.
The same factor limits the yaw rate, and the tilt (angle between sole and
floor) is bounded by ``L sin θ ≤ 0.5 (z − z_floor)`` (L: farthest sole
corner), so no sole corner ever reaches below the floor and the foot lands
flat. A foot is in contact when ``z − z_floor ≤ 0.005 m`` [impl]; its XY and
yaw are then locked.

The per-foot mode enum is :class:`tablis_teleop.core.types.FootMode` (shared
with the ``FootState`` message): SUPPORT, SWING, LOCKED_FOR_LANDING, LANDING.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from tablis_teleop.core.balance.support_region import ConvexPolygon
from tablis_teleop.core.types import FootMode

__all__ = [
    "FootMode",
    "ForcedLandingConfig",
    "SwingFootStateMachine",
    "horizontal_speed_limit_mps",
    "landing_penalty",
    "landing_speed_limit_mps",
    "limit_height_step",
    "limit_planar_step",
    "tilt_limit_rad",
]

RIGHT, LEFT = 0, 1


def landing_penalty(
    lateral_com_distance_m: float,
    distance_ref_m: float = 0.2,
    gain_per_m: float = 5.0,
    penalty_max: float = 2.0,
) -> float:
    """``clip(1 + (d_ref − |d|)·gain, 1, max)``: faster landing when the COM is near the foot."""
    penalty = 1.0 + (distance_ref_m - abs(lateral_com_distance_m)) * gain_per_m
    return min(max(penalty, 1.0), penalty_max)


def landing_speed_limit_mps(
    height_m: float,
    lateral_com_distance_m: float,
    gain_per_s: float = 4.0,
    max_speed_mps: float = 0.4,
    min_speed_mps: float = 0.01,
    distance_ref_m: float = 0.2,
    penalty_gain_per_m: float = 5.0,
    penalty_max: float = 2.0,
) -> float:
    """Largest allowed downward foot speed (positive, m/s) at ``height_m`` above the floor.

    ``max(v_min, min(V_f_max, k0 · penalty · h))``; ``v_min`` wins over
    ``V_f_max`` so that a foot always keeps moving down.
    """
    k = gain_per_s * landing_penalty(
        lateral_com_distance_m, distance_ref_m, penalty_gain_per_m, penalty_max
    )
    return max(min_speed_mps, min(max_speed_mps, k * max(0.0, height_m)))


def limit_height_step(
    z_prev_m: float,
    z_target_m: float,
    z_floor_m: float,
    dt_s: float,
    down_speed_mps: float,
    up_speed_mps: float = math.inf,
) -> float:
    """Next foot height: at most ``down_speed_mps`` down, ``up_speed_mps`` up, not below the floor.

    The upward bound is ours: a foot jumping up in one cycle makes ``T_d``
    (and the extended DCM) jump, and the COM would have to stop abruptly.
    """
    z = max(z_target_m, z_prev_m - down_speed_mps * dt_s)
    z = min(z, max(z_prev_m, z_floor_m) + up_speed_mps * dt_s)
    return max(z, z_floor_m)


def horizontal_speed_limit_mps(
    height_m: float, gain_per_s: float = 10.0, max_speed_mps: float = 1.0
) -> float:
    """Horizontal swing-foot speed limit ``min(v_max, k_xy · h)`` (0 on the floor)."""
    return min(max_speed_mps, gain_per_s * max(0.0, height_m))


def limit_planar_step(
    xy_prev: tuple[float, float],
    xy_target: tuple[float, float],
    yaw_prev_rad: float,
    yaw_target_rad: float,
    dt_s: float,
    speed_limit_mps: float,
    yaw_rate_limit_radps: float,
) -> tuple[tuple[float, float], float]:
    """Move XY and yaw toward the target with bounded speed (the yaw takes the short way)."""
    dx, dy = xy_target[0] - xy_prev[0], xy_target[1] - xy_prev[1]
    dist = math.hypot(dx, dy)
    max_step = speed_limit_mps * dt_s
    if dist > max_step:
        k = max_step / dist
        dx, dy = dx * k, dy * k
    dyaw = math.remainder(yaw_target_rad - yaw_prev_rad, 2.0 * math.pi)
    max_turn = yaw_rate_limit_radps * dt_s
    dyaw = min(max(dyaw, -max_turn), max_turn)
    return (xy_prev[0] + dx, xy_prev[1] + dy), math.remainder(yaw_prev_rad + dyaw, 2.0 * math.pi)


def tilt_limit_rad(
    height_m: float, sole_reach_m: float, tilt_max_rad: float, drop_ratio: float = 0.5
) -> float:
    """Largest sole tilt at ``height_m``: ``L sin θ ≤ drop_ratio · h`` and ``θ ≤ θ_max``.

    A sole corner at distance ``L`` from the foot origin drops at most
    ``L sin θ`` below it, so with ``drop_ratio < 1`` every corner stays above
    the floor; the tilt goes continuously to zero as the foot lands.
    """
    if height_m <= 0.0:
        return 0.0
    ratio = drop_ratio * height_m / sole_reach_m
    return tilt_max_rad if ratio >= math.sin(tilt_max_rad) else min(tilt_max_rad, math.asin(ratio))


@dataclass(frozen=True)
class ForcedLandingConfig:
    """Thresholds of :class:`SwingFootStateMachine`.

    Attributes:
        lock_margin_m: a foot may lift only while the ZMPs are this far inside
            the other foot's safe region (0.02 m [impl]).
        hysteresis_m: an airborne foot is forced down when a ZMP comes within
            ``lock_margin_m − hysteresis_m`` of the support foot's edge.
        enabled: False turns locking and forced landing off (ablation); the
            one-foot-on-the-floor rule stays.
        zmp_persistence_s: a ZMP must meet the *lower now* condition this long
            (summed cycle ``dt``) before it forces the landing (0: at once).

    """

    lock_margin_m: float = 0.02
    hysteresis_m: float = 0.01
    enabled: bool = True
    zmp_persistence_s: float = 0.0


def _toward(point: np.ndarray, support_center: np.ndarray, swing_center: np.ndarray) -> bool:
    """True if ``point`` lies on the swing foot's side of the support foot."""
    return bool(np.dot(point - support_center, swing_center - support_center) > 0.0)


class SwingFootStateMachine:
    """Per-foot modes (index 0 right, 1 left) with forced landing and latches.

    Per cycle call :meth:`decide` before moving the feet (it uses where the
    feet were and the monitored points of the previous output) and
    :meth:`touch_down` after (it turns descending feet that reached the floor
    into support feet).
    """

    def __init__(self, config: ForcedLandingConfig | None = None) -> None:
        """Create the machine with both feet in support (latched)."""
        self.config = config or ForcedLandingConfig()
        self._modes = [FootMode.SUPPORT, FootMode.SUPPORT]
        self._latched = [True, True]
        self._zmp_trigger_s = [0.0, 0.0]  # how long the ZMP trigger of each foot has held
        self.forced_landings = 0

    @property
    def modes(self) -> tuple[FootMode, FootMode]:
        """Current (right, left) modes."""
        return self._modes[RIGHT], self._modes[LEFT]

    @property
    def latched(self) -> tuple[bool, bool]:
        """(right, left): the foot waits for the operator to land before it may lift."""
        return self._latched[RIGHT], self._latched[LEFT]

    def reset(self, latched: bool = True) -> None:
        """Both feet in support; latched by default (operator must stand on a foot first)."""
        self._modes = [FootMode.SUPPORT, FootMode.SUPPORT]
        self._latched = [latched, latched]
        self._zmp_trigger_s = [0.0, 0.0]

    def _lift_allowed(
        self,
        other: int,
        regions: tuple[ConvexPolygon, ConvexPolygon],
        zmp_points: list[np.ndarray],
    ) -> tuple[bool, float]:
        """(allowed, depth): ZMPs at least the lock margin inside the other foot; depth for ties."""
        if not self.config.enabled:
            return True, 0.0
        depth = -math.inf
        for zmp in zmp_points:
            distance = regions[other].signed_distance(zmp)
            if distance > -self.config.lock_margin_m:
                return False, 0.0
            depth = max(depth, distance)
        return True, depth

    def _must_land(
        self,
        foot: int,
        regions: tuple[ConvexPolygon, ConvexPolygon],
        zmp_points: list[np.ndarray],
        extended_dcm_xy: np.ndarray | None,
        dt_s: float = 0.0,
    ) -> bool:
        """Forced-landing trigger for the airborne ``foot`` (ZMPs after the persistence)."""
        if not self.config.enabled:
            return False
        other = 1 - foot
        support, swing = regions[other], regions[foot]
        c_support, c_swing = support.centroid, swing.centroid
        release = -(self.config.lock_margin_m - self.config.hysteresis_m)
        zmp_out = any(
            support.signed_distance(zmp) > release and _toward(zmp, c_support, c_swing)
            for zmp in zmp_points
        )
        self._zmp_trigger_s[foot] = self._zmp_trigger_s[foot] + dt_s if zmp_out else 0.0
        if zmp_out and self._zmp_trigger_s[foot] >= self.config.zmp_persistence_s - 1e-12:
            return True
        return (
            extended_dcm_xy is not None
            and support.signed_distance(extended_dcm_xy) > 0.0
            and _toward(extended_dcm_xy, c_support, c_swing)
        )

    def decide(
        self,
        operator_lifted: tuple[bool, bool],
        on_floor: tuple[bool, bool],
        regions: tuple[ConvexPolygon, ConvexPolygon],
        zmp_ref_xy: ArrayLike,
        zmp_measured_xy: ArrayLike | None,
        extended_dcm_xy: ArrayLike | None,
        measured_contact: tuple[bool, bool] | None = None,
        land_all: bool = False,
        dt_s: float = 0.0,
    ) -> tuple[FootMode, FootMode]:
        """Choose this cycle's modes.

        Args:
            operator_lifted: operator intent per foot (True = lifted).
            on_floor: the robot foot was in contact at the end of last cycle.
            regions: safe regions (world XY) of the (right, left) feet.
            zmp_ref_xy: ZMP of the smoothed command.
            zmp_measured_xy: measured ZMP, or None when not available.
            extended_dcm_xy: extended DCM of the previous output, or None.
            measured_contact: force-sensor contact per foot, or None; a foot
                lifts only if the other one is seen in contact.
            land_all: put every foot down and latch it (operator input lost).
            dt_s: cycle length, for the persistence of the ZMP triggers.

        """
        zmp_points = [np.asarray(zmp_ref_xy, dtype=float)[:2]]
        if zmp_measured_xy is not None:
            zmp_points.append(np.asarray(zmp_measured_xy, dtype=float)[:2])
        dcm_xy = None if extended_dcm_xy is None else np.asarray(extended_dcm_xy, dtype=float)[:2]
        previous = list(self._modes)
        new = list(previous)
        lift_depth: dict[int, float] = {}
        supporting = [
            on_floor[f] and previous[f] in (FootMode.SUPPORT, FootMode.LOCKED_FOR_LANDING)
            for f in (RIGHT, LEFT)
        ]
        for foot in (RIGHT, LEFT):
            other = 1 - foot
            if not operator_lifted[foot]:
                self._latched[foot] = False
            if land_all:
                self._latched[foot] = True
            wants_lift = operator_lifted[foot] and not self._latched[foot]
            mode = previous[foot]
            if mode == FootMode.SUPPORT and not on_floor[foot]:
                continue  # the floor moved down under a support foot: it follows, XY locked
            if mode == FootMode.LOCKED_FOR_LANDING and not on_floor[foot]:
                continue  # forced landing in progress: all the way down, whatever the operator does
            if supporting[foot]:
                self._zmp_trigger_s[foot] = 0.0
                if not operator_lifted[foot] or land_all:
                    new[foot] = FootMode.SUPPORT
                    continue
                other_ok = supporting[other] and (
                    measured_contact is None or measured_contact[other]
                )
                allowed, depth = self._lift_allowed(other, regions, zmp_points)
                if wants_lift and other_ok and allowed:
                    new[foot] = FootMode.SWING
                    lift_depth[foot] = depth
                else:
                    new[foot] = FootMode.LOCKED_FOR_LANDING
                continue
            # SWING or LANDING, in the air.
            must_land = (
                land_all
                or not supporting[other]  # never two feet in the air
                or self._must_land(foot, regions, zmp_points, dcm_xy, dt_s)
            )
            if must_land and operator_lifted[foot]:
                if mode == FootMode.SWING:
                    self.forced_landings += 1
                self._latched[foot] = True
                new[foot] = FootMode.LOCKED_FOR_LANDING
            elif must_land or not wants_lift:
                new[foot] = FootMode.LANDING
            else:
                new[foot] = FootMode.SWING
        if len(lift_depth) == 2:
            # Both would lift (overlapping feet): the one whose support holds the ZMP deeper goes.
            stays = RIGHT if lift_depth[RIGHT] > lift_depth[LEFT] else LEFT
            new[stays] = FootMode.LOCKED_FOR_LANDING
        self._modes = new
        return self.modes

    def touch_down(
        self, in_contact: tuple[bool, bool], operator_lifted: tuple[bool, bool]
    ) -> tuple[FootMode, FootMode]:
        """Descending feet (LANDING, airborne LOCKED_FOR_LANDING) that touched become support.

        A foot that touched while the operator still holds it up stays
        ``LOCKED_FOR_LANDING`` (held on the floor).
        """
        for foot in (RIGHT, LEFT):
            mode = self._modes[foot]
            if in_contact[foot] and mode in (FootMode.LANDING, FootMode.LOCKED_FOR_LANDING):
                lifted = operator_lifted[foot]
                self._modes[foot] = FootMode.LOCKED_FOR_LANDING if lifted else FootMode.SUPPORT
        return self.modes
