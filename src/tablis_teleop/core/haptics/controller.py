"""The TABLIS torque controller: thesis Eq 5.1 composed from its terms, one 1 kHz cycle per call.

    τ = clip_τmax( τ_gcomp + τ_jlimit + τ_refpos
                   + Σ_limbs Jᵀ (f_slave + f_react + f_avoid + f_horizon + f_friction + f_wlimit) )

Each term is its own function in :mod:`~tablis_teleop.core.haptics.terms`
(f_slave in :mod:`~tablis_teleop.core.haptics.feedback`), clipped to its own
maximum; the sum is clipped to the joint torque limit, which is the peak
torque (2x continuous) derated by the winding temperature
(:mod:`~tablis_teleop.core.haptics.thermal`). The command never exceeds that
limit and is never non-finite.

Which term acts on which limb: f_slave on all four (the slave's hand and
foot wrenches); f_react, f_avoid, f_horizon, f_friction on the feet;
f_wlimit on all four. Every term can be switched off (``enabled``) — the
back-drivability test of thesis Fig 4.16 runs gravity compensation alone.

:meth:`HapticController.step` takes the joint state and explicit ``t``/``dt``
and returns the command with every term (``HapticState``), the master
end-effector poses with the virtual-floor odometry (``MasterState``) and the
motor temperatures. Slave wrenches and floor heights are pushed in between
cycles with :meth:`~HapticController.set_slave_wrenches` and
:meth:`~HapticController.set_floor_heights`, which raise
:class:`~tablis_teleop.core.errors.InputRejected` on bad samples.

Slave feedback freshness (issue 8): f_slave fades out when no new slave
sample has arrived for ``slave.timeout_s`` and back in when samples return
(smoothstep over ``slave.fade_s``, :mod:`~tablis_teleop.core.haptics.feedback`).
A sample's arrival is the master cycle it was pushed for; its age by the
stamps (master time − slave stamp: in a lockstep run both sims share one time
base, so this is the link's delay in sim time) is reported as
``HapticState.feedback_age_s`` and does not make it stale.

Emergency stop (:meth:`~HapticController.set_estop`, the teleoperation mode
ESTOP; ours): the master goes limp but damped. Every force term (f_slave,
the virtual floor, the foot and grip locks, the workspace walls) and the
pull to home are off; what stays is the gravity compensation (the device
carries its own weight, not the operator), the joint-limit push and a joint
damping ``-D v`` (``estop.damping_ratio_s`` x the continuous torque per
rad/s), reported in the ``tau_refpos_nm`` slot while the stop is on. The
floor contacts and odometry keep running, so the stance is known on release.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from tablis_teleop.core.config import param, require
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.haptics import terms
from tablis_teleop.core.haptics.dual_arm_coupling import (
    DualArmCouplingConfig,
    dual_arm_coupling_wrenches,
)
from tablis_teleop.core.haptics.feedback import SlaveFeedback, SlaveFeedbackConfig
from tablis_teleop.core.haptics.floor import (
    FloorHeights,
    FloorOdometry,
    FootContacts,
    VirtualFloorConfig,
    planar_pose,
)
from tablis_teleop.core.haptics.model import MasterKinematics, MasterModel
from tablis_teleop.core.haptics.thermal import (
    MotorThermalModel,
    MotorThermalParams,
    ThermalConfig,
    derating,
)
from tablis_teleop.core.haptics.types import MasterState, MotorThermalState
from tablis_teleop.core.kinematics.dual_arm import relative_pose, transform
from tablis_teleop.core.types import LIMBS, HapticState, LimbHaptics, LimbWrenches, Pose
from tablis_teleop.core.types import FloorHeights as FloorHeightsSample

Vec = NDArray[np.float64]

LEFT_FOOT, RIGHT_FOOT = LIMBS.index("left_foot"), LIMBS.index("right_foot")
LEFT_HAND, RIGHT_HAND = LIMBS.index("left_hand"), LIMBS.index("right_hand")
#: How often the motor thermal model advances (s); see ``_step_thermal``.
THERMAL_PERIOD_S = 0.01
FEET = (LEFT_FOOT, RIGHT_FOOT)


@dataclass(frozen=True)
class GravityConfig:
    """τ_gcomp ([impl] ratio 0.9)."""

    enabled: bool = param(True, "static gravity compensation")
    ratio: float = param(
        0.9, "fraction of the device weight compensated ([impl] 0.9)", lo=0.0, hi=1.2
    )


@dataclass(frozen=True)
class JointLimitConfig:
    """τ_jlimit: a spring inside ``margin_rad`` of each limit."""

    enabled: bool = param(True, "push away from the joint limits")
    margin_rad: float = param(0.15, "width of the zone before a limit (rad)", lo=0.0, hi=1.0)
    max_torque_ratio: float = param(
        0.3, "push at the limit, fraction of the torque limit", lo=0.0, hi=1.0
    )
    damping_s: float = param(0.05, "damping = stiffness x this (s)", lo=0.0, hi=1.0)


@dataclass(frozen=True)
class RefPoseConfig:
    """τ_refpos: weak pull to the home posture (optional, thesis 5.5 item 3)."""

    enabled: bool = param(True, "pull weakly to the home posture")
    stiffness_ratio_per_rad: float = param(
        0.1, "Kp, fraction of the continuous torque per rad", lo=0.0, hi=10.0
    )
    damping_ratio_s: float = param(
        0.02, "Kd, fraction of the continuous torque per rad/s", lo=0.0, hi=10.0
    )
    max_torque_ratio: float = param(0.05, "cap, fraction of the continuous torque", lo=0.0, hi=1.0)


@dataclass(frozen=True)
class FootAvoidConfig:
    """f_avoid ([impl] 0.3 m, 1000 N/m, ≤ 50 N)."""

    enabled: bool = param(True, "keep the feet apart")
    min_distance_m: float = param(
        0.3, "horizontal distance kept between the soles (m)", lo=0.0, hi=1.0
    )
    stiffness_npm: float = param(1000.0, "repulsion stiffness (N/m)", lo=0.0, hi=1e5)
    max_force_n: float = param(50.0, "largest repulsion (N)", lo=0.0, hi=1000.0)


@dataclass(frozen=True)
class FootHorizonConfig:
    """f_horizon ([impl] PD 300, 30)."""

    enabled: bool = param(True, "keep the soles level")
    stiffness_nmprad: float = param(300.0, "N m/rad", lo=0.0, hi=1e4)
    damping_nmsprad: float = param(30.0, "N m s/rad", lo=0.0, hi=1e3)
    max_torque_nm: float = param(30.0, "largest levelling torque (N m)", lo=0.0, hi=500.0)


@dataclass(frozen=True)
class FootLockConfig:
    """f_friction: relative foot position lock in double stance (gains not in the thesis)."""

    enabled: bool = param(True, "lock the feet's relative position while both are on the floor")
    stiffness_npm: float = param(2000.0, "N/m", lo=0.0, hi=1e5)
    damping_nspm: float = param(100.0, "N s/m", lo=0.0, hi=1e4)
    max_force_n: float = param(150.0, "largest lock force (N)", lo=0.0, hi=1000.0)


@dataclass(frozen=True)
class WorkspaceConfig:
    """f_wlimit ([impl] 1000 N/m, ≤ 100 N); boxes of the left limbs, right mirrored in y."""

    enabled: bool = param(True, "push end effectors back into their workspace boxes")
    stiffness_npm: float = param(1000.0, "wall stiffness (N/m)", lo=0.0, hi=1e5)
    damping_nspm: float = param(50.0, "wall damping on outward motion (N s/m)", lo=0.0, hi=1e4)
    max_force_n: float = param(100.0, "largest push back (N)", lo=0.0, hi=1000.0)
    hand_lower_m: tuple[float, ...] = param((-0.25, -0.20, 0.55), "left grip box min x y z (m)")
    hand_upper_m: tuple[float, ...] = param((0.80, 0.75, 1.75), "left grip box max x y z (m)")
    foot_lower_m: tuple[float, ...] = param((-0.50, -0.10, -0.20), "left pedal box min (m)")
    foot_upper_m: tuple[float, ...] = param((0.60, 0.55, 0.50), "left pedal box max (m)")

    def __post_init__(self) -> None:
        for lo_key, hi_key in (("hand_lower_m", "hand_upper_m"), ("foot_lower_m", "foot_upper_m")):
            lo, hi = getattr(self, lo_key), getattr(self, hi_key)
            require(
                len(lo) == 3 and len(hi) == 3,
                "WorkspaceConfig",
                hi_key,
                hi,
                "boxes need 3 numbers per corner",
            )
            require(
                all(a < b for a, b in zip(lo, hi, strict=True)),
                "WorkspaceConfig",
                hi_key,
                hi,
                f"must be above {lo_key} {lo} on every axis",
            )

    def boxes(self) -> tuple[tuple[Vec, Vec], ...]:
        """(lower, upper) per limb in ``LIMBS`` order (right side mirrored in y)."""

        def mirror(lo: tuple[float, ...], hi: tuple[float, ...]) -> tuple[Vec, Vec]:
            return np.array([lo[0], -hi[1], lo[2]]), np.array([hi[0], -lo[1], hi[2]])

        hand = (np.array(self.hand_lower_m), np.array(self.hand_upper_m))
        foot = (np.array(self.foot_lower_m), np.array(self.foot_upper_m))
        return (
            hand,
            mirror(self.hand_lower_m, self.hand_upper_m),
            foot,
            mirror(self.foot_lower_m, self.foot_upper_m),
        )


@dataclass(frozen=True)
class EstopConfig:
    """The master in the emergency stop: limp but damped (module doc; ours)."""

    damping_ratio_s: float = param(
        0.05, "joint damping, fraction of the continuous torque per rad/s", lo=0.0, hi=10.0
    )


@dataclass(frozen=True)
class HapticControllerConfig:
    """Every term of Eq 5.1 with the [impl] defaults."""

    gravity: GravityConfig = field(default_factory=GravityConfig)
    joint_limit: JointLimitConfig = field(default_factory=JointLimitConfig)
    refpos: RefPoseConfig = field(default_factory=RefPoseConfig)
    slave: SlaveFeedbackConfig = field(default_factory=SlaveFeedbackConfig)
    floor: VirtualFloorConfig = field(default_factory=VirtualFloorConfig)
    avoid: FootAvoidConfig = field(default_factory=FootAvoidConfig)
    horizon: FootHorizonConfig = field(default_factory=FootHorizonConfig)
    lock: FootLockConfig = field(default_factory=FootLockConfig)
    workspace: WorkspaceConfig = field(default_factory=WorkspaceConfig)
    thermal: ThermalConfig = field(default_factory=ThermalConfig)
    dual_arm: DualArmCouplingConfig = field(default_factory=DualArmCouplingConfig)
    estop: EstopConfig = field(default_factory=EstopConfig)


@dataclass(frozen=True)
class JointThermal:
    """Which joints have a thermal model: motor parameters (or None), gear ratio, fan."""

    params: tuple[MotorThermalParams | None, ...]
    gear_ratio: tuple[float, ...]
    forced_air: tuple[bool, ...]


class HapticOutput:
    """One control cycle's result: the command and everything it was made of.

    ``haptic`` (every term, ``HapticState``), ``master`` (end-effector poses
    and odometry, ``MasterState``) and ``thermal`` are built on first access:
    a node publishing them every few cycles does not pay for the others.
    ``wrenches`` is (6 terms, 4 limbs, 6) in ``LimbHaptics.TERMS`` x ``LIMBS``
    order, master axes.
    """

    def __init__(
        self,
        tau_total_nm: Vec,
        wrenches: Vec,
        haptic: Callable[[], HapticState],
        master: Callable[[], MasterState],
        thermal: Callable[[], MotorThermalState | None],
    ) -> None:
        self.tau_total_nm = tau_total_nm
        self.wrenches = wrenches
        self._make_haptic, self._make_master, self._make_thermal = haptic, master, thermal

    @functools.cached_property
    def haptic(self) -> HapticState:
        """Every Eq 5.1 term of this cycle."""
        return self._make_haptic()

    @functools.cached_property
    def master(self) -> MasterState:
        """Master end-effector poses, odometry and stance of this cycle."""
        return self._make_master()

    @functools.cached_property
    def thermal(self) -> MotorThermalState | None:
        """Motor temperatures and derated limits (None without a thermal model)."""
        return self._make_thermal()


def _quat_xyzw(rotation: Vec) -> Vec:
    return np.asarray(pin.Quaternion(rotation).coeffs(), dtype=np.float64)


def _yaw_rotation(yaw_rad: float) -> Vec:
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class HapticController:
    """Stateful Eq 5.1 controller of one master device (see module docstring)."""

    def __init__(
        self,
        master: MasterModel,
        config: HapticControllerConfig = HapticControllerConfig(),
        thermal: JointThermal | None = None,
    ) -> None:
        self.master = master
        self.config = config
        self.kinematics = MasterKinematics(master)
        n = master.n_joints
        self._derive_gains(config)
        self.feedback = SlaveFeedback(config.slave)
        self._dual_arm_on = False
        self._grip_coupling: np.ndarray | None = None  # frozen L_T_R of the grips (4, 4)
        self.floor_heights = FloorHeights(config.floor)
        self.contacts = FootContacts(config.floor)
        self.odometry = FloorOdometry()
        self._thermal_joints = np.zeros(0, dtype=int)
        self._thermal: MotorThermalModel | None = None
        if thermal is not None and config.thermal.enabled:
            if len(thermal.params) != n:
                raise ValueError(f"thermal data for {len(thermal.params)} joints, model has {n}")
            idx = [i for i, p in enumerate(thermal.params) if p is not None]
            self._thermal_joints = np.array(idx, dtype=int)
            self._thermal = MotorThermalModel(
                tuple(thermal.params[i] for i in idx),  # type: ignore[misc]
                tuple(thermal.forced_air[i] for i in idx),
                config.thermal,
            )
            self._thermal_gear = np.array([thermal.gear_ratio[i] for i in idx])
        self.reset()

    def _derive_gains(self, config: HapticControllerConfig) -> None:
        master = self.master
        jl = config.joint_limit
        self._jl_max = jl.max_torque_ratio * master.tau_limit_nm
        self._jl_k = self._jl_max / max(jl.margin_rad, 1e-6)
        self._jl_d = self._jl_k * jl.damping_s
        rp, cont = config.refpos, master.tau_continuous_nm
        self._ref_kp = rp.stiffness_ratio_per_rad * cont
        self._ref_kd = rp.damping_ratio_s * cont
        self._ref_max = rp.max_torque_ratio * cont
        self._estop_kd = config.estop.damping_ratio_s * cont
        self._boxes = config.workspace.boxes()

    def reconfigure(self, config: HapticControllerConfig) -> None:
        """Take a new configuration (a live parameter update), keeping the running state.

        Odometry, contacts, floor heights and temperatures carry over; the
        slave feedback restarts (fading in) only if its own settings changed.
        """
        if config.slave != self.config.slave:
            self.feedback = SlaveFeedback(config.slave)
        self.floor_heights.config = config.floor
        self.contacts.config = config.floor
        if self._thermal is not None:
            self._thermal.config = config.thermal
        self.config = config
        self._derive_gains(config)

    def reset(self) -> None:
        """Start over: no feedback, floors at 0, odometry at the origin, motors at ambient."""
        self.feedback.reset()
        # Feedback freshness across time-base jumps (module doc).
        self._t_last_s: float | None = None  # time of the last cycle
        self.floor_heights = FloorHeights(self.config.floor)
        self.contacts.reset()
        self.odometry.reset()
        self._lock_offset: Vec | None = None
        self._estop_on = False
        self.tau_limit_nm = self.master.tau_limit_nm.copy()
        self._last_gravity_nm = np.zeros(self.master.n_joints)
        n_thermal = len(self._thermal_joints)
        self._i2_dt = np.zeros(n_thermal)
        self._thermal_dt_s = 0.0
        if self._thermal is not None:
            self._thermal.reset()

    # --- inputs between cycles ---------------------------------------------------
    def set_slave_wrenches(self, sample: LimbWrenches, arrival_s: float | None = None) -> None:
        """New slave wrenches (slave world axes) arrived at master time ``arrival_s``.

        ``arrival_s`` None: pushed between cycles, it counts from the next cycle.
        Raises InputRejected if unusable.
        """
        self.feedback.update(sample, arrival_s)

    def set_floor_heights(self, sample: FloorHeightsSample) -> None:
        """New floor heights under the slave's feet; InputRejected if unusable."""
        self.floor_heights.update(sample)

    def fallback_torque(self) -> Vec:
        """Safe command when a cycle's input is unusable: the last gravity compensation only."""
        return terms.clip_torque(self._last_gravity_nm, self.tau_limit_nm)

    # --- the cycle ---------------------------------------------------------------
    def _validate_state(self, q_rad: Vec, v_radps: Vec) -> tuple[Vec, Vec]:
        n = self.master.n_joints
        q = np.asarray(q_rad, dtype=np.float64)
        v = np.asarray(v_radps, dtype=np.float64)
        if q.shape != (n,) or v.shape != (n,):
            raise InputRejected(
                "joint_state", (q.shape, v.shape), f"expected {n} positions and velocities"
            )
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            raise InputRejected("joint_state", q.tolist(), "non-finite position or velocity")
        return q, v

    def set_dual_arm(self, on: bool) -> None:
        """Task-oriented dual-arm mode on/off: couple the grips at their current relative pose."""
        self._dual_arm_on = bool(on)

    def set_estop(self, on: bool) -> None:
        """Emergency stop on/off: limp but damped while on (module doc)."""
        self._estop_on = bool(on)

    @property
    def estop(self) -> bool:
        """The emergency stop is on."""
        return self._estop_on

    def step(self, t_s: float, dt_s: float, q_rad: Vec, v_radps: Vec) -> HapticOutput:
        """One control cycle at time ``t_s`` (``dt_s`` after the previous one)."""
        if not (dt_s > 0.0 and math.isfinite(dt_s)):
            raise InputRejected("dt_s", dt_s, "must be a positive finite period")
        q, v = self._validate_state(q_rad, v_radps)
        c, master = self.config, self.master
        limbs = self.kinematics.update(q, v)
        limit = self.tau_limit_nm

        gravity = self.kinematics.gravity_torque(q)
        tau_g = (
            terms.gravity_compensation_torque(gravity, c.gravity.ratio, limit)
            if c.gravity.enabled
            else np.zeros_like(q)
        )
        self._last_gravity_nm = tau_g
        tau_jl = (
            terms.joint_limit_torque(
                q,
                v,
                master.lower_rad,
                master.upper_rad,
                c.joint_limit.margin_rad,
                self._jl_k,
                self._jl_d,
                self._jl_max,
            )
            if c.joint_limit.enabled
            else np.zeros_like(q)
        )
        tau_ref = (
            terms.reference_pose_torque(
                q, v, master.q_home_rad, self._ref_kp, self._ref_kd, self._ref_max
            )
            if c.refpos.enabled
            else np.zeros_like(q)
        )

        # Feet on the virtual floor: stance, odometry, floor reaction.
        floor_z = self.floor_heights.step(dt_s)
        feet = (limbs[LEFT_FOOT], limbs[RIGHT_FOOT])
        heights = (
            float(feet[0].position_m[2] - floor_z[0]),
            float(feet[1].position_m[2] - floor_z[1]),
        )
        contact = self.contacts.update(heights) if c.floor.enabled else (False, False)
        wrenches = np.zeros((len(LimbHaptics.TERMS), len(LIMBS), 6))
        floor_force = [0.0, 0.0]
        if c.floor.enabled:
            for k, limb_index in enumerate(FEET):
                floor_force[k] = terms.floor_reaction_force(
                    heights[k],
                    float(limbs[limb_index].twist[2]),
                    c.floor.stiffness_npm,
                    c.floor.damping_nspm,
                    c.floor.max_force_n,
                )
                wrenches[1, limb_index, 2] = floor_force[k]
        odom = self.odometry.update(
            (
                planar_pose(feet[0].position_m, feet[0].rotation),
                planar_pose(feet[1].position_m, feet[1].rotation),
            ),
            contact,
            (floor_force[0], floor_force[1]),
        )
        f_slave, age_s, stale = self.feedback.step(t_s, dt_s, odom[2])
        self._t_last_s = t_s
        wrenches[0] = f_slave
        for limb_index in FEET:
            foot = limbs[limb_index]
            if c.horizon.enabled:
                wrenches[3, limb_index, 3:] = terms.foot_horizontal_torque(
                    foot.rotation,
                    foot.twist[3:],
                    c.horizon.stiffness_nmprad,
                    c.horizon.damping_nmsprad,
                    c.horizon.max_torque_nm,
                )
        if c.avoid.enabled:
            left, right = terms.foot_avoidance_forces(
                feet[0].position_m,
                feet[1].position_m,
                c.avoid.min_distance_m,
                c.avoid.stiffness_npm,
                c.avoid.max_force_n,
            )
            wrenches[2, LEFT_FOOT, :3], wrenches[2, RIGHT_FOOT, :3] = left, right
        if c.lock.enabled and contact[0] and contact[1]:
            if self._lock_offset is None:
                # Both feet just landed: lock the offset they landed with.
                self._lock_offset = feet[0].position_m[:2] - feet[1].position_m[:2]
            left, right = terms.foot_lock_forces(
                feet[0].position_m,
                feet[1].position_m,
                feet[0].twist[:3],
                feet[1].twist[:3],
                self._lock_offset,
                c.lock.stiffness_npm,
                c.lock.damping_nspm,
                c.lock.max_force_n,
            )
            wrenches[4, LEFT_FOOT, :3], wrenches[4, RIGHT_FOOT, :3] = left, right
        else:
            self._lock_offset = None
        if self._dual_arm_on:
            # Task-oriented dual-arm mode (thesis 6.4): the grips are coupled to the relative
            # pose they had when the mode came on, equal and opposite (the f_friction slot:
            # a relative-pose lock, like the feet's in double stance).
            lh, rh = limbs[LEFT_HAND], limbs[RIGHT_HAND]
            if self._grip_coupling is None:
                self._grip_coupling = relative_pose(
                    transform(lh.position_m, lh.rotation), transform(rh.position_m, rh.rotation)
                )
            wrenches[4, LEFT_HAND], wrenches[4, RIGHT_HAND] = dual_arm_coupling_wrenches(
                lh.position_m, lh.rotation, lh.twist, rh.position_m, rh.rotation, rh.twist,
                self._grip_coupling, c.dual_arm,
            )  # fmt: skip
        else:
            self._grip_coupling = None
        if c.workspace.enabled:
            w = c.workspace
            for i, limb in enumerate(limbs):
                lower, upper = self._boxes[i]
                wrenches[5, i, :3] = terms.workspace_wall_force(
                    limb.position_m,
                    limb.twist[:3],
                    lower,
                    upper,
                    w.stiffness_npm,
                    w.damping_nspm,
                    w.max_force_n,
                )

        if self._estop_on:
            # Limp but damped: nothing pushes the operator, motion is slowed down.
            wrenches[:] = 0.0
            tau_ref = -self._estop_kd * v
        per_limb = wrenches.sum(axis=0)
        tau_fb = np.zeros_like(q)
        for i, limb in enumerate(limbs):
            tau_fb += limb.jacobian.T @ per_limb[i]
        tau_total = terms.clip_torque(tau_g + tau_jl + tau_ref + tau_fb, limit)
        self._step_thermal(dt_s, tau_total)
        stamp_ns = round(t_s * 1e9)

        def haptic() -> HapticState:
            return HapticState(
                stamp_ns=stamp_ns,
                joint_names=master.joint_names,
                tau_gcomp_nm=tau_g,
                tau_jlimit_nm=tau_jl,
                tau_refpos_nm=tau_ref,
                tau_feedback_nm=tau_fb,
                tau_total_nm=tau_total,
                limbs=tuple(
                    LimbHaptics(limb, *(wrenches[t, i] for t in range(len(LimbHaptics.TERMS))))
                    for i, limb in enumerate(LIMBS)
                ),
                feedback_age_s=float(age_s) if math.isfinite(age_s) else -1.0,
                feedback_stale=stale,
            )

        odom_now = self.odometry.pose
        walked = self.odometry.walked_distance_m
        floors = (float(floor_z[0]), float(floor_z[1]))
        thermal = self._thermal_snapshot()
        return HapticOutput(
            tau_total,
            wrenches,
            haptic,
            lambda: self._master_state(
                stamp_ns, limbs, contact, floor_force, floors, odom_now, walked
            ),
            lambda: self._thermal_state(stamp_ns, *thermal) if thermal else None,
        )

    def _step_thermal(self, dt_s: float, tau_nm: Vec) -> None:
        """Accumulate I² each cycle; advance the thermal model every ``THERMAL_PERIOD_S``.

        The winding time constant is tens of seconds, so integrating the mean
        I² over 10 ms instead of each 1 ms is exact for the losses and saves
        most of the cost; the derated limits apply from the next cycle on.
        """
        if self._thermal is None:
            return
        idx = self._thermal_joints
        current = self._thermal.current_from_torque(tau_nm[idx], self._thermal_gear)
        self._i2_dt += current * current * dt_s
        self._thermal_dt_s += dt_s
        if self._thermal_dt_s < THERMAL_PERIOD_S:
            return
        rms_current = np.sqrt(self._i2_dt / self._thermal_dt_s)
        winding = self._thermal.step(rms_current, self._thermal_dt_s)
        self._i2_dt = np.zeros_like(self._i2_dt)
        self._thermal_dt_s = 0.0
        m = self.master
        limit = m.tau_limit_nm.copy()
        limit[idx] = derating(
            winding, m.tau_limit_nm[idx], m.tau_continuous_nm[idx], self.config.thermal
        )
        self.tau_limit_nm = limit

    def _thermal_snapshot(self) -> tuple[Vec, Vec, Vec, Vec] | None:
        # The model replaces (never mutates) its arrays, so references are a snapshot.
        if self._thermal is None:
            return None
        t = self._thermal
        return t.winding_c, t.housing_c, t.current_a, self.tau_limit_nm

    def _thermal_state(self, stamp_ns: int, winding_c: Vec, housing_c: Vec, current_a: Vec,
                       limit_nm: Vec) -> MotorThermalState:  # fmt: skip
        assert self._thermal is not None
        idx, m = self._thermal_joints, self.master
        return MotorThermalState(
            stamp_ns=stamp_ns,
            joint_names=tuple(m.joint_names[i] for i in idx),
            winding_c=winding_c.copy(),
            housing_c=housing_c.copy(),
            current_a=current_a.copy(),
            torque_limit_nm=limit_nm[idx].copy(),
            forced_air=tuple(bool(f) for f in self._thermal.forced_air),
        )

    def _master_state(self, stamp_ns, limbs, contact, floor_force, floors, odom, walked):
        """MasterState of one cycle (``odom``: that cycle's world_T_master)."""
        yaw_r = _yaw_rotation(odom[2])
        c, s = yaw_r[0, 0], yaw_r[1, 0]
        poses, world, twists = [], [], np.empty((len(LIMBS), 6))
        for i, limb in enumerate(limbs):
            p = limb.position_m
            poses.append(Pose(p, _quat_xyzw(limb.rotation)))
            p_world = np.array([odom[0] + c * p[0] - s * p[1], odom[1] + s * p[0] + c * p[1], p[2]])
            world.append(Pose(p_world, _quat_xyzw(yaw_r @ limb.rotation)))
            twists[i] = limb.twist
        return MasterState(
            stamp_ns=stamp_ns,
            poses_master=tuple(poses),
            twists_master=twists,
            poses_world=tuple(world),
            odometry=Pose(np.array([odom[0], odom[1], 0.0]), _quat_xyzw(yaw_r)),
            walked_distance_m=walked,
            foot_contact=contact,
            floor_force_n=(floor_force[0], floor_force[1]),
            floor_height_m=floors,
        )
