"""Bipedal dynamics assist: the per-cycle balance filter of the slave robot (thesis ch. 3).

``BalanceAssist(config).step(t_s, dt_s, targets, zmp_ref, zmp_measured, contacts)``
turns one operator sample into targets the biped can always brake from with
both feet, in the order of the thesis control flow (3.2.2):

1. receive the operator targets (validated; unusable input raises
   :class:`~tablis_teleop.core.errors.InputRejected`, the caller keeps its
   last output); workspace limits: rotation limits, COM height, swing height,
   step reach and foot separation (crossing feet are clamped and counted).
2. force a swing-foot landing if the smoothed-command ZMP, the measured ZMP
   or the extended DCM require it (:mod:`.swing_foot`).
3. limit the foot's velocity relative to the ground while landing; lock XY and
   yaw of a foot in contact; a swing foot may not move so that the PSR leaves
   the COM behind (which would leave the COM limiter without a feasible
   velocity).
4. limit the COM velocity so the extended DCM and the CCM stay inside the
   Predicted Support Region, then the extra COM low-pass and the output guard
   (:mod:`.com_limiter`). Hands and head ride on the assisted torso (ours,
   ``limbs_follow_com``): the horizontal COM displacement the limit removed
   from the operator's torso is removed from them too, so a hand carried by
   the operator's torso does not jump ahead of the robot's.
8. the measured ZMP passed in is used for the next cycle's landing decision
   (the decision of this cycle uses the previous output's extended DCM and the
   ZMP of the smoothed command, which lags by the IK/smoother).

Steps 5-7 (IK, joint smoother, final references) are the ``ik_smoother``'s.

Guarantee (mode ``dcm_ccm_lpf``): in every output, the extended DCM is inside
the PSR by ``dcm_margin_m``, the CCM by ``ccm_margin_m`` and the COM by
``com_margin_m`` (up to rounding, ~1e-12 m), where the PSR is the hull of both
feet's safe regions at the output foot poses (the swing foot at its landing
footprint). At most one foot is off the floor; a foot held for landing never
rises.

Operator input missing: the caller calls :meth:`BalanceAssist.step_without_input`
each cycle; within ``input_timeout_s`` the last sample is held, after it the
COM returns to the middle of the two feet and both feet land (latched until
the operator stands on them again). Targets that say they are held
(``WholeBodyTargets.held_s``, the tracker's dropout) longer than
``input_timeout_s`` get the same safe stance.

Types: operator and assisted targets are :class:`~tablis_teleop.core.types.WholeBodyTargets`
(the same message travels operator_tracker → balance_assist → ik_smoother);
the assisted sample's contact intents say which robot feet are in contact.
The state is :class:`BalanceStateData`; :meth:`BalanceStateData.to_balance_state`
gives the message-shaped :class:`~tablis_teleop.core.types.BalanceState`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tablis_teleop.core.balance.com_limiter import ComLimiter, LimitMode
from tablis_teleop.core.balance.support_region import (
    ConvexPolygon,
    Point,
    SoleRect,
    foot_safe_rect,
    place_corners,
    predicted_support_region,
)
from tablis_teleop.core.balance.swing_foot import (
    LEFT,
    RIGHT,
    ForcedLandingConfig,
    SwingFootStateMachine,
    horizontal_speed_limit_mps,
    landing_speed_limit_mps,
    limit_height_step,
    limit_planar_step,
    tilt_limit_rad,
)
from tablis_teleop.core.balance.workspace import (
    ContactIntentFilter,
    Quat,
    RotationLimits,
    clamp_com_height,
    limit_reach,
    limit_rotation,
    limit_step_reach,
    limit_yaw_tilt,
    quat_conjugate,
    quat_from_yaw_tilt,
    quat_multiply,
    yaw_tilt_from_quat,
)
from tablis_teleop.core.config import param, require
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.types import (
    QUATERNION_NORM_TOLERANCE,
    BalanceState,
    ContactIntent,
    FloorHeights,
    FootMode,
    FootStateData,
    LimbWrenches,
    Pose,
    WholeBodyTargets,
)

Array = NDArray[np.float64]
Vec3 = tuple[float, float, float]

_NAME = "BalanceConfig"
# Anchor points may sit this far outside a hull without counting as "worse" (rounding).
_ANCHOR_TOL_M = 1e-12
_SWING_HOLD_BISECTIONS = 8
_POSE_FIELDS = ("com", "head", "right_hand", "left_hand", "right_foot", "left_foot")


@dataclass(frozen=True)
class BalanceConfig:
    """Every setting of the balance assist, with the thesis / [impl] defaults.

    Sole: the right foot's sole rectangle in its sole frame (x forward, y
    left); the left sole is its mirror image. Defaults are JAXON's; set the
    robot's own (e.g. Talos) in ``config/robots``. "(ours)" marks values the
    thesis does not give.
    """

    gravity_mps2: float = param(9.80665, "gravitational acceleration g", lo=1.0, hi=20.0)
    sole_x_min_m: float = param(-0.10, "right sole back edge, sole frame", lo=-0.5, hi=0.5)
    sole_x_max_m: float = param(0.13, "right sole front edge, sole frame", lo=-0.5, hi=0.5)
    sole_y_min_m: float = param(-0.08, "right sole outer edge, sole frame", lo=-0.5, hi=0.5)
    sole_y_max_m: float = param(0.06, "right sole inner edge, sole frame", lo=-0.5, hi=0.5)
    safe_inset_front_m: float = param(0.02, "safe region inset, front [impl]", lo=0.0, hi=0.2)
    safe_inset_back_m: float = param(0.01, "safe region inset, back [impl]", lo=0.0, hi=0.2)
    safe_inset_inner_m: float = param(0.02, "safe region inset, inner [impl]", lo=0.0, hi=0.2)
    safe_inset_outer_m: float = param(0.01, "safe region inset, outer [impl]", lo=0.0, hi=0.2)
    dcm_margin_m: float = param(0.001, "extended DCM inside the PSR by [impl]", lo=0.0, hi=0.1)
    ccm_margin_m: float = param(0.01, "CCM inside the PSR by [impl]", lo=0.0, hi=0.1)
    com_margin_m: float = param(0.02, "COM inside the PSR by, > CCM margin (ours)", lo=0.0, hi=0.1)
    limit_mode: str = param(
        "dcm_ccm_lpf",
        "COM limit variant (thesis Fig 3.11-3.13 ablation)",
        choices=tuple(m.value for m in LimitMode),
    )
    com_cutoff_hz: float = param(1.0, "extra COM low-pass cutoff [impl]", lo=0.01, hi=50.0)
    com_filter_q: float = param(0.5, "extra COM low-pass Q (0.5: no overshoot)", lo=0.1, hi=2.0)
    limbs_follow_com: bool = param(True, "hands and head move with the assisted COM (ours)")
    limbs_follow_com_highpass_hz: float = param(
        0.3, "the limb shift is high-passed: a steady COM lag fades from the hands", lo=0.0, hi=10.0
    )
    max_landing_speed_mps: float = param(0.4, "V_f_max, mean downward foot speed", lo=0.01, hi=5.0)
    unknown_terrain_mode: bool = param(False, "start in unknown-terrain mode (thesis 6.2)")
    unknown_terrain_landing_speed_mps: float = param(
        0.1, "V_f_max, unknown terrain", lo=0.01, hi=5.0
    )
    unknown_terrain_com_cutoff_hz: float = param(
        0.4, "COM cutoff, unknown terrain", lo=0.01, hi=50.0
    )
    forced_landing_enabled: bool = param(True, "lock / force down the swing foot by ZMP and DCM")
    swing_lock_margin_m: float = param(
        0.02, "ZMP depth in support foot to lift [impl]", lo=0.0, hi=0.1
    )
    swing_release_hysteresis_m: float = param(0.01, "ZMP lift/land band", lo=0.0, hi=0.1)
    forced_landing_zmp_persistence_s: float = param(
        0.04, "ZMP landing trigger must hold this long (ours)", lo=0.0, hi=0.5
    )
    landing_gain_per_s: float = param(4.0, "k0 of the landing limit [impl]", lo=0.1, hi=100.0)
    landing_penalty_distance_m: float = param(0.2, "penalty-1 COM distance [impl]", lo=0.0, hi=1.0)
    landing_penalty_gain_per_m: float = param(5.0, "penalty slope [impl]", lo=0.0, hi=100.0)
    landing_penalty_max: float = param(2.0, "penalty upper bound [impl]", lo=1.0, hi=10.0)
    landing_min_speed_mps: float = param(
        0.01, "downward speed always allowed [impl]", lo=0.001, hi=1.0
    )
    contact_height_m: float = param(0.005, "contact below this foot height [impl]", lo=0.0, hi=0.05)
    swing_height_offset_m: float = param(0.01, "added to a lifted foot [impl]", lo=0.0, hi=0.1)
    swing_height_max_m: float = param(0.5, "max operator swing height [impl]", lo=0.0, hi=2.0)
    swing_up_speed_max_mps: float = param(
        0.4, "swing foot rise speed limit (ours)", lo=0.01, hi=10.0
    )
    swing_horizontal_gain_per_s: float = param(
        10.0, "swing speed per m height (ours)", lo=0.1, hi=1e3
    )
    swing_horizontal_speed_max_mps: float = param(1.0, "swing speed limit (ours)", lo=0.01, hi=10.0)
    swing_yaw_rate_max_radps: float = param(3.0, "swing yaw rate limit (ours)", lo=0.01, hi=50.0)
    swing_tilt_drop_ratio: float = param(0.5, "sole corner drop / height (ours)", lo=0.01, hi=0.99)
    step_reach_max_m: float = param(0.25, "swing foot reach from support [impl]", lo=0.05, hi=2.0)
    foot_separation_min_m: float = param(0.16, "min lateral foot distance [impl]", lo=0.0, hi=1.0)
    com_height_min_offset_m: float = param(
        -0.15, "COM height min vs initial [impl]", lo=-1.0, hi=0.0
    )
    com_height_max_offset_m: float = param(0.03, "COM height max vs initial [impl]", lo=0.0, hi=1.0)
    com_height_min_m: float = param(0.2, "LIPM height floor for omega (ours)", lo=0.05, hi=2.0)
    com_tilt_limit_deg: float = param(30.0, "COM roll/pitch limit [impl]", lo=0.0, hi=90.0)
    foot_tilt_limit_deg: float = param(30.0, "foot roll/pitch limit [impl]", lo=0.0, hi=80.0)
    right_foot_yaw_min_deg: float = param(-20.0, "right foot yaw min [impl]", lo=-180.0, hi=180.0)
    right_foot_yaw_max_deg: float = param(5.0, "right foot yaw max [impl]", lo=-180.0, hi=180.0)
    hand_rotation_limit_deg: float = param(30.0, "hand rotation per axis [impl]", lo=0.0, hi=180.0)
    head_pitch_min_deg: float = param(-10.0, "head pitch min [impl]", lo=-90.0, hi=90.0)
    head_pitch_max_deg: float = param(20.0, "head pitch max [impl]", lo=-90.0, hi=90.0)
    head_yaw_limit_deg: float = param(40.0, "head yaw limit [impl]", lo=0.0, hi=180.0)
    hand_reach_max_m: float = param(
        1.2, "hand targets within this of the COM target (ours)", lo=0.1, hi=5.0
    )
    head_reach_max_m: float = param(
        1.0, "head target within this of the COM target (ours)", lo=0.1, hi=5.0
    )
    contact_lift_force_n: float = param(
        20.0, "operator foot lifted below [impl]", lo=0.0, hi=2000.0
    )
    contact_land_force_n: float = param(
        50.0, "operator foot landed above [impl]", lo=0.0, hi=2000.0
    )
    input_timeout_s: float = param(0.5, "no input this long: safe stance (ours)", lo=1e-3, hi=60.0)
    max_dt_s: float = param(0.05, "longer cycles count as this long (ours)", lo=1e-4, hi=1.0)
    floor_tolerance_m: float = param(0.01, "deeper foot targets are counted", lo=0.0, hi=1.0)

    def __post_init__(self) -> None:
        """Check ranges (also when built directly) and cross-field constraints."""
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, float):
                require(math.isfinite(value), _NAME, f.name, value, "must be finite")
                lo, hi = f.metadata.get("lo"), f.metadata.get("hi")
                require(lo is None or value >= lo, _NAME, f.name, value, f"below the minimum {lo}")
                require(hi is None or value <= hi, _NAME, f.name, value, f"above the maximum {hi}")
        modes = [m.value for m in LimitMode]
        require(
            self.limit_mode in modes, _NAME, "limit_mode", self.limit_mode, f"not one of {modes}"
        )
        extra = max(self.dcm_margin_m, self.ccm_margin_m, self.com_margin_m)
        length = (
            self.sole_x_max_m - self.sole_x_min_m - self.safe_inset_front_m - self.safe_inset_back_m
        )
        width = (
            self.sole_y_max_m
            - self.sole_y_min_m
            - self.safe_inset_inner_m
            - self.safe_inset_outer_m
        )
        # 1/omega must exceed the longest step, or the CCM would run ahead of the COM.
        longest_dt_s = math.sqrt(self.com_height_min_m / self.gravity_mps2)
        checks = (
            (length - 2.0 * extra > 1e-3, "sole_x_max_m", "sole length - insets - margins <= 1 mm"),
            (width - 2.0 * extra > 1e-3, "sole_y_max_m", "sole width - insets - margins <= 1 mm"),
            (self.ccm_margin_m >= self.dcm_margin_m, "ccm_margin_m", "must be >= dcm_margin_m"),
            (self.com_margin_m > self.ccm_margin_m, "com_margin_m", "must be > ccm_margin_m"),
            (
                self.swing_release_hysteresis_m <= self.swing_lock_margin_m,
                "swing_release_hysteresis_m",
                "must be <= swing_lock_margin_m",
            ),
            (
                self.contact_lift_force_n < self.contact_land_force_n,
                "contact_land_force_n",
                "must be > contact_lift_force_n",
            ),
            (
                self.foot_separation_min_m < self.step_reach_max_m,
                "foot_separation_min_m",
                "must be < step_reach_max_m",
            ),
            (
                self.right_foot_yaw_min_deg <= self.right_foot_yaw_max_deg,
                "right_foot_yaw_min_deg",
                "must be <= right_foot_yaw_max_deg",
            ),
            (
                self.head_pitch_min_deg <= self.head_pitch_max_deg,
                "head_pitch_min_deg",
                "must be <= max",
            ),
            (
                self.max_dt_s < longest_dt_s,
                "max_dt_s",
                f"must be < sqrt(h_min/g) = {longest_dt_s:.3f} s",
            ),
        )
        for ok, key, reason in checks:
            require(ok, _NAME, key, getattr(self, key), reason)

    @property
    def right_sole(self) -> SoleRect:
        """The right foot's sole rectangle."""
        return SoleRect(self.sole_x_min_m, self.sole_x_max_m, self.sole_y_min_m, self.sole_y_max_m)


@dataclass(frozen=True)
class MeasuredContacts:
    """Slave-side contact feedback: force-sensor contact and floor height per foot."""

    right_in_contact: bool = True
    left_in_contact: bool = True
    right_floor_height_m: float = 0.0
    left_floor_height_m: float = 0.0

    @staticmethod
    def from_types(
        wrenches: LimbWrenches | None, floors: FloorHeights | None
    ) -> MeasuredContacts | None:
        """Combine the latest foot wrenches and floor heights (either may be None)."""
        if wrenches is None and floors is None:
            return None
        return MeasuredContacts(
            right_in_contact=True if wrenches is None else bool(wrenches.right_foot.in_contact),
            left_in_contact=True if wrenches is None else bool(wrenches.left_foot.in_contact),
            right_floor_height_m=0.0 if floors is None else float(floors.right_floor_height_m),
            left_floor_height_m=0.0 if floors is None else float(floors.left_floor_height_m),
        )


@dataclass(frozen=True)
class BalanceCounters:
    """Counters since construction (in cycles unless noted)."""

    rejected_inputs: int = 0
    feedback_rejected: int = 0
    dt_clamped: int = 0
    feet_below_floor_clamped: int = 0
    crossing_feet_clamped: int = 0
    step_reach_clamped: int = 0
    rotations_clamped: int = 0
    reach_clamped: int = 0  # hand / head targets beyond the limbs' reach
    com_height_clamped: int = 0
    com_limited: int = 0
    output_guard_active: int = 0
    infeasible: int = 0
    swing_step_held: int = 0
    forced_landings: int = 0  # events
    timed_out: int = 0


@dataclass(frozen=True, eq=False)
class BalanceStateData:
    """Everything the assist knows after one cycle (world frame; XY on the floor).

    Margins are distances *inside* the PSR (positive inside, negative outside).
    """

    t_s: float
    limit_mode: str
    psr_polygon_xy: Array  # (N, 2) hull of both feet's safe regions, counter-clockwise
    dcm_region_xy: Array  # PSR with the DCM margin (what the extended DCM is kept in)
    ccm_region_xy: Array  # PSR with the CCM margin (what the CCM is kept in)
    com_region_xy: Array  # PSR with the COM margin (what the COM is kept in)
    foot_regions_xy: tuple[Array, Array]  # (right, left) safe regions, (4, 2)
    com_input_xy: Array  # operator COM after the workspace limits
    com_m: Array  # (3,) assisted COM
    com_velocity_mps: Array  # (2,) assisted COM velocity (backward difference)
    dcm_xy: Array
    extended_dcm_xy: Array
    ccm_xy: Array
    zmp_ref_xy: Array  # ZMP used for the landing decision
    zmp_ref_is_estimate: bool  # no smoothed-command ZMP given: own LIPM estimate used
    zmp_measured_xy: Array | None
    omega_radps: float
    landing_delay_s: float
    floor_height_m: tuple[float, float]  # (right, left)
    foot_height_m: tuple[float, float]  # sole height above its floor
    foot_modes: tuple[FootMode, FootMode]
    foot_in_contact: tuple[bool, bool]
    operator_foot_lifted: tuple[bool, bool]
    measured_contact: tuple[bool, bool] | None
    com_limited: bool
    com_velocity_scale: float
    output_guard_active: bool
    feasible: bool
    dcm_margin_m: float
    ccm_margin_m: float
    input_timed_out: bool
    counters: BalanceCounters

    def to_balance_state(self, stamp_ns: int) -> BalanceState:
        """Message-shaped state (points get z = the lower floor height)."""
        z = min(self.floor_height_m)

        def point(xy: Array) -> Array:
            return np.array([xy[0], xy[1], z])

        feet = [
            FootStateData(
                mode=self.foot_modes[i],
                height_above_floor_m=self.foot_height_m[i],
                floor_height_m=self.floor_height_m[i],
                measured_contact=True
                if self.measured_contact is None
                else self.measured_contact[i],
            )
            for i in (RIGHT, LEFT)
        ]
        zmp_measured = self.zmp_measured_xy
        return BalanceState(
            stamp_ns=stamp_ns,
            com_m=self.com_m.copy(),
            com_velocity_mps=np.array([self.com_velocity_mps[0], self.com_velocity_mps[1], 0.0]),
            dcm_m=point(self.dcm_xy),
            extended_dcm_m=point(self.extended_dcm_xy),
            ccm_m=point(self.ccm_xy),
            zmp_ref_m=point(self.zmp_ref_xy),
            zmp_measured_m=np.zeros(3) if zmp_measured is None else point(zmp_measured),
            zmp_measured_valid=zmp_measured is not None,
            support_region_m=self.psr_polygon_xy.copy(),
            omega_radps=self.omega_radps,
            landing_delay_s=self.landing_delay_s,
            dcm_margin_m=self.dcm_margin_m,
            ccm_margin_m=self.ccm_margin_m,
            com_velocity_limited=self.com_limited,
            left_foot=feet[LEFT],
            right_foot=feet[RIGHT],
            rejected_inputs=self.counters.rejected_inputs,
        )


@dataclass
class _Foot:
    """Assisted pose of one foot: position, yaw and tilt (swing-twist form)."""

    xy: tuple[float, float]
    z: float
    yaw: float
    tilt: tuple[float, float]


@dataclass(frozen=True)
class _Input:
    """One validated operator sample as plain floats (unit quaternions)."""

    source: WholeBodyTargets
    positions: tuple[Vec3, ...]  # in _POSE_FIELDS order
    quats: tuple[Quat, ...]
    forces_n: tuple[float, float]  # (right, left)
    intents: tuple[ContactIntent, ContactIntent]


def _pose_index(name: str) -> int:
    return _POSE_FIELDS.index(name)


_COM, _HEAD, _RHAND, _LHAND, _RFOOT, _LFOOT = (_pose_index(n) for n in _POSE_FIELDS)


def _optional_xy(value: ArrayLike | None) -> tuple[float, float] | None:
    """First two entries of ``value`` if they are finite, else None."""
    if value is None:
        return None
    try:
        x, y = float(value[0]), float(value[1])  # type: ignore[index]
    except (TypeError, ValueError, IndexError):
        return None
    return (x, y) if math.isfinite(x) and math.isfinite(y) else None


def _floats(values: ArrayLike) -> list[float]:
    if isinstance(values, np.ndarray) and values.dtype == np.float64:
        return values.ravel().tolist()
    return np.asarray(values, dtype=float).ravel().tolist()


def _unpack(targets: WholeBodyTargets) -> _Input:
    """Validate and convert; raises :class:`InputRejected` naming the bad field.

    The checks are those of ``WholeBodyTargets.validated`` done on plain floats
    (the shared method costs more than the rest of the cycle); on a failure the
    shared method runs to name the field.
    """
    try:
        poses = [getattr(targets, name) for name in _POSE_FIELDS]
        flat = [_floats(p.position_m) for p in poses]
        quats_raw = [_floats(p.quaternion_xyzw) for p in poses]
        forces = (float(targets.right_foot_force_n), float(targets.left_foot_force_n))
        held_s = float(targets.held_s)
        intents = (
            ContactIntent(targets.right_contact_intent),
            ContactIntent(targets.left_contact_intent),
        )
    except (AttributeError, TypeError, ValueError) as exc:
        raise InputRejected("operator_targets", repr(targets)[:80], f"malformed: {exc}") from exc
    ok = all(len(p) == 3 for p in flat) and all(len(q) == 4 for q in quats_raw)
    positions: list[Vec3] = []
    quats: list[Quat] = []
    if ok:
        for p, q in zip(flat, quats_raw, strict=True):
            norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
            if not (
                all(math.isfinite(v) for v in p)
                and math.isfinite(norm)
                and abs(norm - 1.0) <= QUATERNION_NORM_TOLERANCE
            ):
                ok = False
                break
            positions.append((p[0], p[1], p[2]))
            quats.append((q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm))
    ok = ok and all(math.isfinite(f) and f >= 0.0 for f in forces)
    ok = ok and math.isfinite(held_s) and held_s >= 0.0
    if not ok:
        targets.validated()  # raises with the field named
        raise InputRejected("operator_targets", None, "pose arrays have the wrong size")
    return _Input(targets, tuple(positions), tuple(quats), forces, intents)


class BalanceAssist:
    """The per-cycle balance filter (see the module docstring for the order and guarantees)."""

    def __init__(self, config: BalanceConfig | None = None) -> None:
        """Create the filter; the first :meth:`step` (or :meth:`reset`) sets the initial pose."""
        self.config = cfg = config or BalanceConfig()
        right = cfg.right_sole
        insets = (
            cfg.safe_inset_front_m,
            cfg.safe_inset_back_m,
            cfg.safe_inset_inner_m,
            cfg.safe_inset_outer_m,
        )
        self._local_corners: dict[str, tuple[list[Point], list[Point]]] = {}
        margins = (
            ("safe", 0.0),
            ("dcm", cfg.dcm_margin_m),
            ("ccm", cfg.ccm_margin_m),
            ("com", cfg.com_margin_m),
        )
        for name, extra in margins:
            rects = [foot_safe_rect(right, side == LEFT, *insets, extra) for side in (RIGHT, LEFT)]
            lists = [[(x, y) for x, y in r.corners().tolist()] for r in rects]
            self._local_corners[name] = (lists[0], lists[1])
        corners = right.corners()
        self._sole_reach_m = float(np.max(np.hypot(corners[:, 0], corners[:, 1])))
        tilt = (-cfg.foot_tilt_limit_deg, cfg.foot_tilt_limit_deg)
        self._foot_limits = (
            RotationLimits.from_degrees(
                (cfg.right_foot_yaw_min_deg, cfg.right_foot_yaw_max_deg), tilt, tilt
            ),
            RotationLimits.from_degrees(
                (-cfg.right_foot_yaw_max_deg, -cfg.right_foot_yaw_min_deg), tilt, tilt
            ),
        )
        com_tilt = (-cfg.com_tilt_limit_deg, cfg.com_tilt_limit_deg)
        self._com_limits = RotationLimits.from_degrees(None, com_tilt, com_tilt)
        hand = (-cfg.hand_rotation_limit_deg, cfg.hand_rotation_limit_deg)
        self._hand_limits = RotationLimits.from_degrees(hand, hand, hand)
        self._head_limits = RotationLimits.from_degrees(
            (-cfg.head_yaw_limit_deg, cfg.head_yaw_limit_deg),
            (0.0, 0.0),
            (cfg.head_pitch_min_deg, cfg.head_pitch_max_deg),
        )
        self._foot_tilt_max_rad = math.radians(cfg.foot_tilt_limit_deg)
        self._limit_mode = LimitMode(cfg.limit_mode)
        self._unknown_terrain = cfg.unknown_terrain_mode
        self._com = ComLimiter(
            self._limit_mode,
            self._com_cutoff_hz(),
            cfg.com_filter_q,
            cfg.gravity_mps2,
            cfg.com_height_min_m,
        )
        self._feet_machine = SwingFootStateMachine(
            ForcedLandingConfig(
                cfg.swing_lock_margin_m,
                cfg.swing_release_hysteresis_m,
                cfg.forced_landing_enabled,
                cfg.forced_landing_zmp_persistence_s,
            )
        )
        self._intent = (
            ContactIntentFilter(cfg.contact_lift_force_n, cfg.contact_land_force_n),
            ContactIntentFilter(cfg.contact_lift_force_n, cfg.contact_land_force_n),
        )
        self._counters = {f.name: 0 for f in dataclasses.fields(BalanceCounters)}
        self._regions_key: tuple | None = None
        self._checked_hulls: dict[tuple, ConvexPolygon] = {}
        self.reset()

    # ----------------------------------------------------------------- settings
    def _com_cutoff_hz(self) -> float:
        cfg = self.config
        return cfg.unknown_terrain_com_cutoff_hz if self._unknown_terrain else cfg.com_cutoff_hz

    def _max_landing_speed_mps(self) -> float:
        cfg = self.config
        if self._unknown_terrain:
            return cfg.unknown_terrain_landing_speed_mps
        return cfg.max_landing_speed_mps

    @property
    def limit_mode(self) -> LimitMode:
        """Current COM limiting variant."""
        return self._limit_mode

    @property
    def unknown_terrain_mode(self) -> bool:
        """True while the slower unknown-terrain landing speed and COM cutoff are used."""
        return self._unknown_terrain

    @property
    def last_state(self) -> BalanceStateData | None:
        """State of the last successful cycle."""
        return self._last_state

    @property
    def counters(self) -> BalanceCounters:
        """Counters so far (also in every state; this one includes rejected inputs since)."""
        return BalanceCounters(**self._counters)

    def set_limit_mode(self, mode: LimitMode | str) -> None:
        """Switch the ablation variant at run time (the COM continues from its output)."""
        self._limit_mode = LimitMode(mode)
        self._com.set_mode(self._limit_mode)

    def set_unknown_terrain_mode(self, enabled: bool) -> None:
        """Unknown-terrain mode (thesis 6.2): V_f_max 0.4 → 0.1 m/s, COM cutoff 1.0 → 0.4 Hz."""
        self._unknown_terrain = bool(enabled)
        self._com.set_cutoff(self._com_cutoff_hz())

    def set_terrain_parameters(
        self,
        max_landing_speed_mps: float,
        com_cutoff_hz: float,
        unknown_terrain_landing_speed_mps: float | None = None,
        unknown_terrain_com_cutoff_hz: float | None = None,
    ) -> None:
        """Change ``V_f_max`` and the extra COM low-pass cutoff at run time.

        Normal and unknown-terrain values; None keeps one. The COM filter keeps
        its state (no jump).

        Raises:
            ConfigError: if a value is out of its :class:`BalanceConfig` range.

        """
        cfg = self.config
        self.config = dataclasses.replace(
            cfg,
            max_landing_speed_mps=max_landing_speed_mps,
            com_cutoff_hz=com_cutoff_hz,
            unknown_terrain_landing_speed_mps=cfg.unknown_terrain_landing_speed_mps
            if unknown_terrain_landing_speed_mps is None
            else unknown_terrain_landing_speed_mps,
            unknown_terrain_com_cutoff_hz=cfg.unknown_terrain_com_cutoff_hz
            if unknown_terrain_com_cutoff_hz is None
            else unknown_terrain_com_cutoff_hz,
        )
        self._com.set_cutoff(self._com_cutoff_hz())

    # ------------------------------------------------------------------- set-up
    def reset(
        self, initial: WholeBodyTargets | None = None, contacts: MeasuredContacts | None = None
    ) -> None:
        """Start over: stand at ``initial`` (both feet down), or at the next input if None.

        Counters are kept.

        Raises:
            InputRejected: if ``initial`` is unusable.

        """
        self._initialised = False
        self._last_t_s: float | None = None
        self._last_input: _Input | None = None
        self._last_input_t_s = -math.inf
        self._last_state: BalanceStateData | None = None
        self._last_output: WholeBodyTargets | None = None
        self._limb_shift_raw = np.zeros(2)  # last raw torso shift (m), for the high-pass
        self._limb_shift = np.zeros(2)  # its high-passed value applied to hands and head
        if initial is not None:
            self._initialise(_unpack(initial), contacts)

    def _initialise(self, sample: _Input, contacts: MeasuredContacts | None) -> None:
        self._floor = (
            (0.0, 0.0)
            if contacts is None
            else (float(contacts.right_floor_height_m), float(contacts.left_floor_height_m))
        )
        com_q, _ = limit_rotation(sample.quats[_COM], self._com_limits)
        com_yaw = yaw_tilt_from_quat(com_q)[0]
        feet = []
        for side, index in ((RIGHT, _RFOOT), (LEFT, _LFOOT)):
            yaw, *_ = limit_yaw_tilt(sample.quats[index], self._foot_limits[side], com_yaw)
            x, y, _ = sample.positions[index]
            feet.append(_Foot((x, y), self._floor[side], yaw, (0.0, 0.0)))
        self._feet = feet
        self._regions_key = None
        regions = self._regions()
        com = np.array(sample.positions[_COM], dtype=float)
        com[:2] = regions["com_hull"].nearest_point(com[:2])
        self._initial_com_z_m = float(com[2])
        self._com_q = com_q
        self._com.reset(com)
        inverse_com = quat_conjugate(com_q)
        self._hand_neutral = (
            quat_multiply(inverse_com, sample.quats[_RHAND]),
            quat_multiply(inverse_com, sample.quats[_LHAND]),
        )
        self._head_neutral = quat_multiply(inverse_com, sample.quats[_HEAD])
        self._feet_machine.reset(latched=True)
        for intent in self._intent:
            intent.reset(False)
        self._on_floor = (True, True)
        self._extended_dcm_xy = (float(com[0]), float(com[1]))
        self._velocity_prev = (0.0, 0.0)
        self._zmp_estimate_xy = (float(com[0]), float(com[1]))
        self._initialised = True

    # -------------------------------------------------------------- validation
    def _reject(self, field: str, value: object, reason: str) -> InputRejected:
        self._counters["rejected_inputs"] += 1
        return InputRejected(field, value, reason)

    def _check_time(self, t_s: float, dt_s: float) -> float:
        if not (isinstance(t_s, int | float) and math.isfinite(t_s)):
            raise self._reject("t_s", t_s, "non-finite time")
        if not (isinstance(dt_s, int | float) and math.isfinite(dt_s) and dt_s >= 1e-6):
            raise self._reject("dt_s", dt_s, "dt must be finite and >= 1e-6 s")
        if self._last_t_s is not None and t_s <= self._last_t_s:
            raise self._reject("t_s", t_s, f"not after the previous cycle at {self._last_t_s}")
        if dt_s > self.config.max_dt_s:
            self._counters["dt_clamped"] += 1
            return self.config.max_dt_s
        return float(dt_s)

    # ------------------------------------------------------------------ cycles
    def step(
        self,
        t_s: float,
        dt_s: float,
        operator_targets: WholeBodyTargets,
        smoothed_zmp_ref: ArrayLike | None,
        measured_zmp: ArrayLike | None = None,
        measured_contacts: MeasuredContacts | None = None,
    ) -> tuple[WholeBodyTargets, BalanceStateData]:
        """One control cycle with a fresh operator sample.

        Args:
            t_s: time of this cycle (s); must increase strictly.
            dt_s: cycle length (s); longer than ``max_dt_s`` is clamped (counted).
            operator_targets: operator intent in the robot's world frame. The
                contact intents are used when not UNKNOWN, otherwise the foot
                forces through the 20 N / 50 N hysteresis.
            smoothed_zmp_ref: ZMP (x, y[, z]) of the smoothed command from the
                IK/smoother; None (or non-finite: counted) uses the LIPM ZMP of
                this filter's own output instead.
            measured_zmp: ZMP from the foot force sensors, or None.
            measured_contacts: force-sensor contact and floor heights, or None
                (floor at z = 0, contact not checked).

        Returns:
            ``(assisted_targets, state)``.

        Raises:
            InputRejected: non-finite or out-of-order time, unusable targets.
                Nothing changes; the caller holds its last output.

        """
        dt = self._check_time(t_s, dt_s)
        try:
            sample = _unpack(operator_targets)
        except InputRejected:
            self._counters["rejected_inputs"] += 1
            raise
        if not self._initialised:
            self._initialise(sample, measured_contacts)
        self._last_input = sample
        self._last_input_t_s = float(t_s)
        # Targets the tracker holds for lack of operator input count like no input: the
        # same safe stance, centred between the robot's feet (the tracker only knows the
        # operator's, which differ after a stop mid-swing).
        held = float(operator_targets.held_s) > self.config.input_timeout_s
        return self._cycle(
            float(t_s), dt, sample, smoothed_zmp_ref, measured_zmp, measured_contacts, held
        )

    def step_without_input(
        self,
        t_s: float,
        dt_s: float,
        smoothed_zmp_ref: ArrayLike | None,
        measured_zmp: ArrayLike | None = None,
        measured_contacts: MeasuredContacts | None = None,
    ) -> tuple[WholeBodyTargets, BalanceStateData]:
        """One cycle without a fresh operator sample.

        Within ``input_timeout_s`` of the last sample it is held; after that
        the COM goes to the middle of the two feet, both feet land and stay
        latched until the operator stands on them again.

        Raises:
            InputRejected: bad time, or no operator sample was ever received.

        """
        dt = self._check_time(t_s, dt_s)
        if self._last_input is None or not self._initialised:
            raise self._reject("operator_targets", None, "no operator input received yet")
        timed_out = float(t_s) - self._last_input_t_s > self.config.input_timeout_s
        return self._cycle(
            float(t_s),
            dt,
            self._last_input,
            smoothed_zmp_ref,
            measured_zmp,
            measured_contacts,
            timed_out,
        )

    # ----------------------------------------------------------------- helpers
    def _regions(self) -> dict[str, ConvexPolygon]:
        """Foot safe regions and the four PSR hulls at the current foot poses (cached)."""
        key = tuple((f.xy, f.yaw) for f in self._feet)
        if key != self._regions_key:
            placed = {
                name: [
                    place_corners(corners[i], f.xy[0], f.xy[1], f.yaw)
                    for i, f in enumerate(self._feet)
                ]
                for name, corners in self._local_corners.items()
            }
            com_hull = self._checked_hulls.get(key)
            self._regions_cache = {
                "right": ConvexPolygon(placed["safe"][RIGHT]),
                "left": ConvexPolygon(placed["safe"][LEFT]),
                "psr": predicted_support_region(placed["safe"]),
                "dcm_hull": predicted_support_region(placed["dcm"]),
                "ccm_hull": predicted_support_region(placed["ccm"]),
                "com_hull": com_hull or predicted_support_region(placed["com"]),
            }
            self._regions_key = key
        self._checked_hulls.clear()
        return self._regions_cache

    def _com_hull_with(self, side: int, xy: tuple[float, float], yaw: float) -> ConvexPolygon:
        """COM hull with foot ``side`` at ``(xy, yaw)``; kept for the rebuild of this cycle."""
        corners = self._local_corners["com"]
        other = self._feet[1 - side]
        hull = predicted_support_region(
            [
                place_corners(corners[side], xy[0], xy[1], yaw),
                place_corners(corners[1 - side], other.xy[0], other.xy[1], other.yaw),
            ]
        )
        poses = (
            [(other.xy, other.yaw), (xy, yaw)]
            if side == LEFT
            else [(xy, yaw), (other.xy, other.yaw)]
        )
        self._checked_hulls[tuple(poses)] = hull
        return hull

    def _hold_swing_step(
        self, side: int, start: _Foot, xy: tuple[float, float], yaw: float
    ) -> tuple[tuple[float, float], float, bool]:
        """Shorten a swing foot's planar step so the PSR keeps the COM anchors (bisection).

        Anchors are the limiter's and the output's COM of the last cycle: the
        COM limiter needs them inside the COM hull to have a feasible velocity.
        An anchor already outside (after a mode switch) may not get worse.
        """
        old_hull = self._regions_cache["com_hull"]
        anchors = [(float(a[0]), float(a[1])) for a in self._com.anchors_xy]
        allowed = [
            _ANCHOR_TOL_M
            if old_hull.worst_plane(a) <= 0.0
            else max(0.0, old_hull.signed_distance(a)) + _ANCHOR_TOL_M
            for a in anchors
        ]

        def ok(hull: ConvexPolygon) -> bool:
            for a, limit in zip(anchors, allowed, strict=True):
                if hull.worst_plane(a) <= 0.0:
                    continue  # inside: always allowed
                if hull.signed_distance(a) > limit:
                    return False
            return True

        if ok(self._com_hull_with(side, xy, yaw)):
            return xy, yaw, False
        dyaw = math.remainder(yaw - start.yaw, 2.0 * math.pi)
        dx, dy = xy[0] - start.xy[0], xy[1] - start.xy[1]
        lo, hi = 0.0, 1.0
        for _ in range(_SWING_HOLD_BISECTIONS):
            mid = 0.5 * (lo + hi)
            cand = (start.xy[0] + mid * dx, start.xy[1] + mid * dy)
            if ok(self._com_hull_with(side, cand, start.yaw + mid * dyaw)):
                lo = mid
            else:
                hi = mid
        held_xy = (start.xy[0] + lo * dx, start.xy[1] + lo * dy)
        return held_xy, math.remainder(start.yaw + lo * dyaw, 2.0 * math.pi), True

    def _operator_lifted(self, sample: _Input, dt: float) -> tuple[bool, bool]:
        lifted = []
        for side in (RIGHT, LEFT):
            intent = sample.intents[side]
            if intent == ContactIntent.UNKNOWN:
                lifted.append(self._intent[side].step(sample.forces_n[side], dt))
            else:
                self._intent[side].reset(intent == ContactIntent.LIFTED)
                lifted.append(intent == ContactIntent.LIFTED)
        return lifted[0], lifted[1]

    # --------------------------------------------------------------- one cycle
    def _cycle(
        self,
        t_s: float,
        dt: float,
        sample: _Input,
        smoothed_zmp_ref: ArrayLike | None,
        measured_zmp: ArrayLike | None,
        contacts: MeasuredContacts | None,
        timed_out: bool,
    ) -> tuple[WholeBodyTargets, BalanceStateData]:
        cfg, counters = self.config, self._counters
        # Feedback is optional: a bad value is dropped (counted) rather than failing the cycle.
        zmp_ref = _optional_xy(smoothed_zmp_ref)
        counters["feedback_rejected"] += smoothed_zmp_ref is not None and zmp_ref is None
        zmp_meas = _optional_xy(measured_zmp)
        counters["feedback_rejected"] += measured_zmp is not None and zmp_meas is None
        measured_contact = None
        if contacts is not None:
            floors = (contacts.right_floor_height_m, contacts.left_floor_height_m)
            if all(isinstance(f, int | float) and math.isfinite(f) for f in floors):
                self._floor = (float(floors[0]), float(floors[1]))
            else:
                counters["feedback_rejected"] += 1
            measured_contact = (bool(contacts.right_in_contact), bool(contacts.left_in_contact))
        counters["timed_out"] += timed_out
        zmp_is_estimate = zmp_ref is None
        if zmp_ref is None:
            zmp_ref = self._zmp_estimate_xy
        floor = self._floor
        regions = self._regions()

        # 1. Operator intent and workspace limits.
        lifted = (False, False) if timed_out else self._operator_lifted(sample, dt)
        previous = self._last_output
        if timed_out and previous is not None:
            com_q = self._com_q
            com_yaw = yaw_tilt_from_quat(com_q)[0]
            rhand = (previous.right_hand.position_m, _quat(previous.right_hand))
            lhand = (previous.left_hand.position_m, _quat(previous.left_hand))
            head = (previous.head.position_m, _quat(previous.head))
            com_target = self._com.output_m
            mid = 0.5 * (regions["right"].centroid + regions["left"].centroid)
            com_target[0], com_target[1] = mid[0], mid[1]
        else:
            com_yaw, com_tx, com_ty, c0 = limit_yaw_tilt(sample.quats[_COM], self._com_limits)
            com_q = quat_from_yaw_tilt(com_yaw, com_tx, com_ty) if c0 else sample.quats[_COM]
            rhand_q, c1 = limit_rotation(
                sample.quats[_RHAND],
                self._hand_limits,
                quat_multiply(com_q, self._hand_neutral[RIGHT]),
            )
            lhand_q, c2 = limit_rotation(
                sample.quats[_LHAND],
                self._hand_limits,
                quat_multiply(com_q, self._hand_neutral[LEFT]),
            )
            head_q, c3 = limit_rotation(
                sample.quats[_HEAD], self._head_limits, quat_multiply(com_q, self._head_neutral)
            )
            counters["rotations_clamped"] += c0 + c1 + c2 + c3
            com_target = np.array(sample.positions[_COM], dtype=float)
            com_target[2], z_clamped = clamp_com_height(
                float(com_target[2]),
                self._initial_com_z_m,
                cfg.com_height_min_offset_m,
                cfg.com_height_max_offset_m,
            )
            counters["com_height_clamped"] += z_clamped
            center = tuple(sample.positions[_COM])
            rhand_p, r1 = limit_reach(tuple(sample.positions[_RHAND]), center, cfg.hand_reach_max_m)
            lhand_p, r2 = limit_reach(tuple(sample.positions[_LHAND]), center, cfg.hand_reach_max_m)
            head_p, r3 = limit_reach(tuple(sample.positions[_HEAD]), center, cfg.head_reach_max_m)
            counters["reach_clamped"] += r1 + r2 + r3
            rhand, lhand, head = (rhand_p, rhand_q), (lhand_p, lhand_q), (head_p, head_q)
        self._com_q = com_q

        # Operator foot targets: yaw relative to the COM heading, tilt, height above the floor.
        foot_targets = []
        for side, index in ((RIGHT, _RFOOT), (LEFT, _LFOOT)):
            yaw, tx, ty, clamped = limit_yaw_tilt(
                sample.quats[index], self._foot_limits[side], com_yaw
            )
            counters["rotations_clamped"] += clamped
            x, y, z = sample.positions[index]
            counters["feet_below_floor_clamped"] += z < floor[side] - cfg.floor_tolerance_m
            height = min(max(0.0, z - floor[side]), cfg.swing_height_max_m)
            foot_targets.append(((x, y), height, yaw, (tx, ty)))

        # 2. Forced swing-foot landing (ZMP of the smoothed command, measured ZMP, extended DCM).
        modes = self._feet_machine.decide(
            lifted,
            self._on_floor,
            (regions["right"], regions["left"]),
            zmp_ref,
            zmp_meas,
            self._extended_dcm_xy,
            measured_contact,
            timed_out,
            dt,
        )
        counters["forced_landings"] = self._feet_machine.forced_landings

        # 3. Foot motion under the landing-velocity limits; contact feet hold XY and yaw.
        com_prev = self._com.output_m
        v_land_max = self._max_landing_speed_mps()
        cos_h, sin_h = math.cos(com_yaw), math.sin(com_yaw)
        new_feet = []
        for side in (RIGHT, LEFT):
            foot, mode, other = self._feet[side], modes[side], self._feet[1 - side]
            lateral = -sin_h * (com_prev[0] - foot.xy[0]) + cos_h * (com_prev[1] - foot.xy[1])
            down_speed = landing_speed_limit_mps(
                foot.z - floor[side],
                lateral,
                cfg.landing_gain_per_s,
                v_land_max,
                cfg.landing_min_speed_mps,
                cfg.landing_penalty_distance_m,
                cfg.landing_penalty_gain_per_m,
                cfg.landing_penalty_max,
            )
            airborne = mode == FootMode.SWING or (
                mode in (FootMode.LANDING, FootMode.LOCKED_FOR_LANDING) and not self._on_floor[side]
            )
            if not airborne:
                z = limit_height_step(foot.z, floor[side], floor[side], dt, down_speed)
                new_feet.append(_Foot(foot.xy, z, foot.yaw, (0.0, 0.0)))
                continue
            t_xy, t_height, t_yaw, t_tilt = foot_targets[side]
            z_goal = floor[side] + (
                t_height + cfg.swing_height_offset_m if mode == FootMode.SWING else 0.0
            )
            z = limit_height_step(
                foot.z, z_goal, floor[side], dt, down_speed, cfg.swing_up_speed_max_mps
            )
            height = z - floor[side]
            if timed_out:
                goal_xy, goal_yaw = foot.xy, foot.yaw
            else:
                goal_xy, reach_c, cross_c = limit_step_reach(
                    t_xy,
                    other.xy,
                    other.yaw,
                    side == LEFT,
                    cfg.step_reach_max_m,
                    cfg.foot_separation_min_m,
                )
                counters["step_reach_clamped"] += reach_c
                counters["crossing_feet_clamped"] += cross_c
                goal_yaw = t_yaw
            speed = horizontal_speed_limit_mps(
                height, cfg.swing_horizontal_gain_per_s, cfg.swing_horizontal_speed_max_mps
            )
            yaw_rate = cfg.swing_yaw_rate_max_radps * speed / cfg.swing_horizontal_speed_max_mps
            xy, yaw = limit_planar_step(foot.xy, goal_xy, foot.yaw, goal_yaw, dt, speed, yaw_rate)
            if self._limit_mode is LimitMode.DCM_CCM_LPF and (xy != foot.xy or yaw != foot.yaw):
                xy, yaw, held = self._hold_swing_step(side, foot, xy, yaw)
                counters["swing_step_held"] += held
            tilt_max = tilt_limit_rad(
                height, self._sole_reach_m, self._foot_tilt_max_rad, cfg.swing_tilt_drop_ratio
            )
            tilt_norm = math.hypot(t_tilt[0], t_tilt[1])
            k = 1.0 if tilt_norm <= tilt_max else tilt_max / tilt_norm
            new_feet.append(_Foot(xy, z, yaw, (t_tilt[0] * k, t_tilt[1] * k)))
        self._feet = new_feet
        touching = []
        for side in (RIGHT, LEFT):
            near = new_feet[side].z - floor[side] <= cfg.contact_height_m
            felt = (
                measured_contact is not None
                and measured_contact[side]
                and modes[side] in (FootMode.LANDING, FootMode.LOCKED_FOR_LANDING)
            )
            # A swing foot is lifting off (or held up): never in contact, even near the floor.
            touching.append(modes[side] != FootMode.SWING and (near or felt))
        contact = (touching[0], touching[1])
        modes = self._feet_machine.touch_down(contact, lifted)
        self._on_floor = contact

        # 4. COM velocity limit in the updated PSR, extra low-pass, output guard.
        regions = self._regions()
        heights = (new_feet[RIGHT].z - floor[RIGHT], new_feet[LEFT].z - floor[LEFT])
        landing_delay = max(0.0, heights[0], heights[1]) / v_land_max
        result = self._com.step(
            com_target,
            dt,
            min(floor),
            landing_delay,
            regions["dcm_hull"],
            regions["ccm_hull"],
            regions["com_hull"],
        )
        omega = result.omega_radps
        counters["com_limited"] += result.limited
        counters["output_guard_active"] += result.guard_active
        counters["infeasible"] += not result.feasible
        px, py = float(result.com_m[0]), float(result.com_m[1])
        vx, vy = float(result.com_velocity_mps[0]), float(result.com_velocity_mps[1])
        reach = 1.0 / omega + landing_delay
        ext_dcm = (px + vx * reach, py + vy * reach)
        # Own LIPM ZMP p - p''/w^2 (backward differences) for cycles without a smoothed ZMP.
        ax, ay = (vx - self._velocity_prev[0]) / dt, (vy - self._velocity_prev[1]) / dt
        self._zmp_estimate_xy = (px - ax / (omega * omega), py - ay / (omega * omega))
        self._velocity_prev = (vx, vy)
        self._extended_dcm_xy = ext_dcm
        self._last_t_s = t_s

        # The torso displacement the COM limit removed from the operator's (horizontal).
        operator_com = sample.positions[_COM]
        raw = np.array([result.com_m[0] - operator_com[0], result.com_m[1] - operator_com[1]])
        if cfg.limbs_follow_com and timed_out:
            # The safe stance holds the hands where they were and moves the COM under them;
            # the high-pass input follows, so the hands do not jump by that move on return.
            self._limb_shift_raw = raw
        elif cfg.limbs_follow_com:
            # Hands and head ride on the assisted torso: the operator's torso displacement the
            # COM limit removed is removed from them too (horizontal part; the height clamp is
            # a workspace limit the hands may reach past). Without it, hands carried by a
            # jumping operator torso jump; the smoother then slows every joint to the arm's
            # pace (T = max_i T_i), the IK posture's COM lags the assisted COM by 1-2 cm and
            # catches up with a ZMP spike 0.3-0.5 m outside the feet (Fig 3.11 sweep).
            # High-passed (first order, limbs_follow_com_highpass_hz; 0 = none): while walking
            # the assisted COM trails the operator's by a steady offset, which must not drag the
            # hands behind the operator's; a square-wave edge still carries them with the torso.
            fc = cfg.limbs_follow_com_highpass_hz
            if fc > 0.0:
                decay = 1.0 / (1.0 + 2.0 * math.pi * fc * dt)
                self._limb_shift = decay * (self._limb_shift + raw - self._limb_shift_raw)
            else:
                self._limb_shift = raw
            self._limb_shift_raw = raw
            shift = np.array([self._limb_shift[0], self._limb_shift[1], 0.0])
            rhand = (np.asarray(rhand[0], dtype=float) + shift, rhand[1])
            lhand = (np.asarray(lhand[0], dtype=float) + shift, lhand[1])
            head = (np.asarray(head[0], dtype=float) + shift, head[1])
        output = self._assemble_output(
            sample.source, result.com_m, com_q, head, rhand, lhand, contact
        )
        self._last_output = output
        psr = regions["psr"]
        ccm = (px - vx / omega, py - vy / omega)
        state = BalanceStateData(
            t_s=t_s,
            limit_mode=self._limit_mode.value,
            psr_polygon_xy=psr.vertices,
            dcm_region_xy=regions["dcm_hull"].vertices,
            ccm_region_xy=regions["ccm_hull"].vertices,
            com_region_xy=regions["com_hull"].vertices,
            foot_regions_xy=(regions["right"].vertices, regions["left"].vertices),
            com_input_xy=com_target[:2].copy(),
            com_m=result.com_m,
            com_velocity_mps=result.com_velocity_mps,
            dcm_xy=np.array([px + vx / omega, py + vy / omega]),
            extended_dcm_xy=np.array(ext_dcm),
            ccm_xy=np.array(ccm),
            zmp_ref_xy=np.array(zmp_ref),
            zmp_ref_is_estimate=zmp_is_estimate,
            zmp_measured_xy=None if zmp_meas is None else np.array(zmp_meas),
            omega_radps=omega,
            landing_delay_s=landing_delay,
            floor_height_m=floor,
            foot_height_m=heights,
            foot_modes=modes,
            foot_in_contact=contact,
            operator_foot_lifted=lifted,
            measured_contact=measured_contact,
            com_limited=result.limited,
            com_velocity_scale=result.velocity_scale,
            output_guard_active=result.guard_active,
            feasible=result.feasible,
            dcm_margin_m=-psr.signed_distance(ext_dcm),
            ccm_margin_m=-psr.signed_distance(ccm),
            input_timed_out=timed_out,
            counters=BalanceCounters(**counters),
        )
        self._last_state = state
        return output, state

    def _assemble_output(
        self,
        source: WholeBodyTargets,
        com_m: Array,
        com_q: Quat,
        head: tuple[ArrayLike, Quat],
        rhand: tuple[ArrayLike, Quat],
        lhand: tuple[ArrayLike, Quat],
        contact: tuple[bool, bool],
    ) -> WholeBodyTargets:
        feet = []
        for side in (RIGHT, LEFT):
            foot = self._feet[side]
            q = quat_from_yaw_tilt(foot.yaw, foot.tilt[0], foot.tilt[1])
            feet.append(Pose(np.array([foot.xy[0], foot.xy[1], foot.z]), np.array(q)))
        landed, up = ContactIntent.LANDED, ContactIntent.LIFTED
        return WholeBodyTargets(
            stamp_ns=source.stamp_ns,
            seq=source.seq,
            com=Pose(com_m.copy(), np.array(com_q)),
            head=Pose(np.array(head[0], dtype=float), np.array(head[1])),
            left_hand=Pose(np.array(lhand[0], dtype=float), np.array(lhand[1])),
            right_hand=Pose(np.array(rhand[0], dtype=float), np.array(rhand[1])),
            left_foot=feet[LEFT],
            right_foot=feet[RIGHT],
            left_foot_force_n=source.left_foot_force_n,
            right_foot_force_n=source.right_foot_force_n,
            left_contact_intent=landed if contact[LEFT] else up,
            right_contact_intent=landed if contact[RIGHT] else up,
            trace=source.trace,
            held_s=source.held_s,
        )


def _quat(pose: Pose) -> Quat:
    q = pose.quaternion_xyzw
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))
