r"""The slave stabilizer: the robot's own balance controller (hrpsys Stabilizer's role on JAXON).

One cycle (:meth:`Stabilizer.step`, every control period ``dt``), with the
whole-body command ``q_cmd`` (its COM ``c_ref`` and ZMP ``p_ref``) and the
robot's sensors (never the simulator's ground truth):

1. **Estimate**: the posture is the measured joint angles with the pelvis
   attitude of the IMU, placed in the command's world so that the loaded
   soles sit where the command puts them (each weighted by its normal
   force). That gives the measured COM ``c``, its velocity (backward
   difference, first-order low-pass at ``com_velocity_cutoff_hz``; the
   reference COM is filtered the same way so both lag alike) and the
   measured ZMP ``p`` from the sole wrenches at the estimated sole poses.
2. **DCM feedback** with ``ω = sqrt(g / h)``, ``h`` the reference COM height
   above the lower commanded sole: ``ξ = c + ċ/ω``, ``ξ_ref = c_ref + ċ_ref/ω``
   and the desired ZMP ``p_d = p_ref + (1 + k_ξ/ω)(ξ − ξ_ref)``, clamped into
   the support polygon inset by ``zmp_margin_m``. (``p_ref = ξ_ref − ξ̇_ref/ω``
   for the LIPM, so this is the DCM tracking law under which ``ξ − ξ_ref``
   decays at the rate ``k_ξ``.)
3. **COM correction** (the IK's COM target is ``c_ref + Δc``, horizontal,
   clamped and rate limited), two parts:

   * *ZMP admittance* while the measured ZMP is inside the support (not in
     the edge band): ``Δc̈ = A (p − p_d) − 2 ω_c Δċ − ω_c² Δc`` — a ZMP
     ahead of the desired one accelerates the COM forward, which moves the
     ZMP back (``p = c − c̈/ω²``); a critically damped spring at
     ``com_return_frequency_hz`` brings the correction back to zero;
   * *inward shift* when capture is at risk: beyond a dead zone the DCM
     error moves the COM the other way, ``Δc_ξ → −K (|e| − e_0) e/|e|``
     (first-order lag): a robot tipping over a sole edge gets its COM pulled
     back inside, which enlarges the energy barrier of the tip-over.
4. **Foot compliance** (Kajita et al. 2010 damping control):
   :func:`~tablis_teleop.core.stabilizer.compliance.distribute_zmp` splits
   ``p_d`` between the feet commanded on the floor; each loaded sole's
   reference rotation yields to its ankle-moment error, the two soles'
   heights to the normal-force-difference error; a swing foot's offsets
   relax with ``swing_time_constant_s``.
5. **Placement**: a swing sole's target moves by the integral of its
   horizontal placement error (the stance leg's deflection would otherwise
   land it centimetres off), and in double support each sole yields to the
   horizontal force beyond its share, which relieves the squeeze of a closed
   chain whose soles stand slightly off the command.
6. **Attitude**: the pelvis roll/pitch error against the command (IMU)
   rotates the pelvis reference back, ``Δφ̇ = −k_φ e − Δφ / T_φ``.
7. **Hand loads** (``hand_load_compensation``; hrpsys' static balance point
   from forces): an object held in the hands moves the ZMP of the standing
   robot ahead of its own COM (a 7 kg pallet 0.3 m ahead: 2 cm). With the
   hands' vertical loads ``f_iz`` (measured, low-passed over
   ``hand_load_time_constant_s``: the walk shakes them between 0.5 and 1.5
   times the weight) at the hands' estimated positions ``r_i``, the static
   balance point lies ``s = −Σ_i (r_ixy − c_xy) f_iz / (m g − Σ_i f_iz)`` from
   the robot's COM (clamped). The DCM feedback uses ``c + s`` as the measured
   COM and the IK's COM target is ``c_ref + Δc − s``: the body leans back
   until robot and load balance over the command's ZMP. Without it the load
   is a steady ZMP error: the ankle damping yields to it and tips the body
   forward (COM 5 cm ahead, desired ZMP clamped at the toes: measured in the
   bilateral carry), and the balance assist never sees the ZMP far enough
   inside a foot to let the other one lift. Horizontal hand forces are left
   out: on a held object they are mostly its inertia, which follows the
   body's own acceleration (feeding it back would make an algebraic loop).
8. **IK**: ``ik_iterations`` Levenberg–Marquardt steps of the kinematics
   core (:class:`~tablis_teleop.core.kinematics.whole_body_ik.WholeBodyIK`,
   the same solver as ik_smoother, with the leg layout of
   :func:`leg_ik_robot`) from ``q_cmd`` plus the previous cycle's
   correction, toward: COM ``c_ref + Δc``, soles at their commanded poses
   with the offsets above, pelvis rotation with ``Δφ``, and the command's
   own torso/arm/head angles. With every correction zero the output is
   ``q_cmd`` exactly (no IK call).

A foot is *planned* when it is not commanded above the floor under it (the
detector's floor heights; without them, the lower sole) by more than
``swing_height_m``, *support* when it is also loaded (``F_z >
contact_threshold_n``). Without any support foot (or with ``enabled=False``)
the command goes out unchanged and the offsets relax.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from tablis_teleop.core.balance.support_region import convex_hull_xy
from tablis_teleop.core.config import param
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.kinematics.robot_model import (
    FEET,
    FRAME_ROWS,
    JointReferenceConfig,
    RobotModel,
    RowsConfig,
    replace_config,
)
from tablis_teleop.core.kinematics.whole_body_ik import (
    FrameTarget,
    IkConfig,
    IkTargets,
    WholeBodyIK,
)
from tablis_teleop.core.stabilizer.command_guard import EffectiveCommand
from tablis_teleop.core.stabilizer.compliance import (
    clamp_to_polygon,
    damping_step,
    desired_ankle_moment,
    distribute_zmp,
    inset_polygon,
)
from tablis_teleop.core.stabilizer.types import (
    SlaveSensors,
    StabilizerMode,
    StabilizerStateData,
    SupportState,
)
from tablis_teleop.core.stabilizer.wrench import zmp_from_wrenches
from tablis_teleop.core.types import Vec

STANDARD_GRAVITY_MPS2 = 9.80665
OFFSET_EPSILON = 1e-9


@dataclass(frozen=True)
class StabilizerConfig:
    """Gains and limits of the stabilizer (see module docstring for the laws)."""

    enabled: bool = param(True, "feedback on; false: the command passes through unchanged")
    dcm_feedback_gain_per_s: float = param(1.0, "k_xi: DCM error decay rate (1/s)", lo=0.0, hi=50.0)
    zmp_margin_m: float = param(
        0.015, "desired ZMP kept this far inside the support (m)", lo=0.0, hi=0.05
    )
    com_velocity_cutoff_hz: float = param(
        8.0, "low-pass of the estimated COM velocity (Hz)", lo=0.5, hi=100.0
    )
    com_admittance_gain_per_s2: float = param(
        30.0, "A: COM correction acceleration per m of ZMP error (1/s^2)", lo=0.0, hi=1000.0
    )
    com_return_frequency_hz: float = param(
        0.25,
        "natural frequency of the critically damped return of the COM correction (Hz)",
        lo=0.01,
        hi=10.0,
    )
    com_dcm_shift_gain: float = param(
        1.0, "K: inward COM shift per m of DCM error beyond the dead zone", lo=0.0, hi=10.0
    )
    dcm_dead_zone_m: float = param(
        0.03, "DCM error that triggers the inward COM shift (m)", lo=0.0, hi=0.5
    )
    com_dcm_shift_time_constant_s: float = param(
        0.02, "lag of the inward COM shift (s)", lo=0.001, hi=10.0
    )
    max_com_offset_m: float = param(0.06, "COM correction limit (m)", lo=0.0, hi=0.2)
    max_com_offset_speed_mps: float = param(
        0.3, "COM correction rate limit (m/s)", lo=0.001, hi=10.0
    )
    ankle_damping_nms_per_rad: float = param(
        50.0, "D of the ankle moment damping control (N m s/rad)", lo=1.0, hi=1e5
    )
    ankle_time_constant_s: float = param(
        1.0, "relaxation of the ankle offsets in support (s)", lo=0.01, hi=100.0
    )
    swing_time_constant_s: float = param(
        0.2, "relaxation of a swing foot's offsets (s)", lo=0.005, hi=100.0
    )
    max_ankle_offset_rad: float = param(0.15, "ankle offset limit (rad)", lo=0.0, hi=0.5)
    force_difference_damping_ns_per_m: float = param(
        10000.0, "D of the foot normal-force difference control (N s/m)", lo=10.0, hi=1e7
    )
    force_difference_time_constant_s: float = param(
        1.0, "relaxation of the sole heights (s)", lo=0.01, hi=100.0
    )
    max_foot_z_offset_m: float = param(0.03, "sole height offset limit (m)", lo=0.0, hi=0.1)
    swing_placement_gain_per_s: float = param(
        5.0, "swing-foot placement error integral gain (1/s)", lo=0.0, hi=100.0
    )
    foot_horizontal_damping_ns_per_m: float = param(
        20000.0, "D of the double-support horizontal sole compliance (N s/m)", lo=10.0, hi=1e8
    )
    max_foot_xy_offset_m: float = param(0.05, "horizontal sole offset limit (m)", lo=0.0, hi=0.2)
    attitude_gain_per_s: float = param(
        2.0, "k_phi: pelvis attitude feedback (1/s)", lo=0.0, hi=50.0
    )
    attitude_time_constant_s: float = param(
        1.0, "relaxation of the attitude offset (s)", lo=0.01, hi=100.0
    )
    max_attitude_offset_rad: float = param(0.1, "attitude offset limit (rad)", lo=0.0, hi=0.5)
    contact_threshold_n: float = param(25.0, "a sole carrying more is loaded (N)", lo=0.0)
    swing_height_m: float = param(
        0.01, "a sole commanded this far above the lower one swings (m)", lo=0.0, hi=0.2
    )
    hand_load_compensation: bool = param(
        False, "balance the measured hand loads: lean the COM back from a held object"
    )
    hand_load_time_constant_s: float = param(
        0.5, "low-pass of the hand loads' vertical forces (s)", lo=0.001, hi=10.0
    )
    max_hand_load_shift_m: float = param(0.05, "hand-load balance shift limit (m)", lo=0.0, hi=0.2)
    ik_iterations: int = param(1, "IK iterations per cycle", lo=1, hi=20)
    gravity_mps2: float = param(STANDARD_GRAVITY_MPS2, "gravity (m/s^2)", lo=0.1, hi=30.0)


@dataclass(frozen=True, eq=False)
class StabilizerOutput:
    """Joint command of one cycle (IK joint order) and the state for ``StabilizerState``."""

    positions_rad: Vec
    velocities_radps: Vec
    q: Vec
    state: StabilizerStateData


def leg_ik_robot(robot: RobotModel) -> RobotModel:
    """The robot with the stabilizer's IK layout: soles, COM and pelvis rotation only.

    Hands and head rows are switched off and every joint that is not on a
    leg (torso, arms, head) gets a joint-reference row of weight 1 toward
    the command's own angle, so the correction is made by the legs (and the
    floating base) while the upper body keeps its commanded posture, like
    hrpsys' Stabilizer, which modifies the legs only.
    """
    model = robot.model
    leg: set[str] = set()
    for foot in FEET:
        joint = model.frames[robot.frame_ids[foot]].parentJoint
        leg |= {str(model.names[j]) for j in model.supports[joint] if j > 1}
    others = tuple(name for name in robot.joint_names if name not in leg)
    constraints = dataclasses.replace(
        robot.config.constraints,
        left_hand=RowsConfig(FRAME_ROWS, (0.0,)),
        right_hand=RowsConfig(FRAME_ROWS, (0.0,)),
        head=RowsConfig(robot.config.constraints.head.rows, (0.0,)),
        joint_reference=JointReferenceConfig(joints=others, weight=1.0),
    )
    return replace_config(robot, constraints=constraints)


def _exp3(omega: Vec) -> Vec:
    return np.asarray(pin.exp3(np.asarray(omega, dtype=float)))


class Stabilizer:
    """Stateful stabilizer (see module docstring); ``reset`` then ``step`` every cycle."""

    def __init__(self, robot: RobotModel, config: StabilizerConfig | None = None) -> None:
        self.robot = robot
        self.config = config or StabilizerConfig()
        c = self.config
        self._model = robot.model
        self._cmd_data = self._model.createData()
        self._est_data = self._model.createData()
        self.ik_robot = leg_ik_robot(robot)
        self._ik = WholeBodyIK(self.ik_robot, IkConfig(iterations_per_cycle=c.ik_iterations))
        self._foot_ids = [robot.frame_ids[f] for f in FEET]
        self._hand_ids = [robot.frame_ids[h] for h in ("left_hand", "right_hand")]
        self._base_id = robot.frame_ids["base"]
        self._polygons_local = [np.asarray(robot.sole_polygons_m[f]) for f in FEET]
        self._inset_local = [inset_polygon(p, c.zmp_margin_m) for p in self._polygons_local]
        self._ref_idx = np.asarray(self.ik_robot.joint_reference_indices, dtype=np.int64)
        self._sensor_cache: tuple[tuple[str, ...], np.ndarray] | None = None
        self._hull_cache: tuple[bytes, Vec] | None = None
        self.reset()

    def reset(self) -> None:
        """Zero every offset and forget the filters' history."""
        self.com_offset = np.zeros(2)  # com_admittance + com_dcm_shift, clamped
        self.com_admittance = np.zeros(2)
        self.com_offset_velocity = np.zeros(2)
        self.com_dcm_shift = np.zeros(2)
        self.hand_load_shift = np.zeros(2)  # static balance point − COM from the hand loads
        self.hand_load_n = np.zeros(2)  # (left, right) low-passed vertical hand forces
        self.ankle_offset = np.zeros((2, 2))  # (foot, [roll, pitch])
        self.foot_z_difference_m = 0.0  # z_left − z_right offset
        self.foot_xy_offset = np.zeros((2, 2))  # (foot, [x, y]) sole placement offsets
        self.attitude_offset = np.zeros(2)  # pelvis [roll, pitch] offset
        self._correction = np.zeros(self.robot.nv)
        self._last_positions: Vec | None = None
        self._previous_com: Vec | None = None
        self._previous_com_ref: Vec | None = None
        self._base_offset = np.zeros(3)
        self._anchored = False
        self._com_velocity = np.zeros(3)
        self._ref_velocity = np.zeros(3)

    # ------------------------------------------------------------------ helpers

    def _joint_order(self, sensors: SlaveSensors) -> np.ndarray:
        names = sensors.joint_names
        if self._sensor_cache is not None and self._sensor_cache[0] == names:
            return self._sensor_cache[1]
        position = {n: i for i, n in enumerate(names)}
        missing = [n for n in self.robot.joint_names if n not in position]
        if missing:
            raise InputRejected("sensors.joint_names", missing[:5], "IK joints not measured")
        order = np.array([position[n] for n in self.robot.joint_names], dtype=np.int64)
        self._sensor_cache = (names, order)
        return order

    def _estimate(
        self, sensors: SlaveSensors, feet_cmd: list[pin.SE3], loads: Vec
    ) -> tuple[Vec, list[pin.SE3]]:
        """Measured COM (world of the command) and the estimated sole poses."""
        q_joint = np.asarray(sensors.positions_rad, dtype=float)[self._joint_order(sensors)]
        quat = np.asarray(sensors.imu.orientation_xyzw, dtype=float)
        q = np.concatenate([np.zeros(3), quat / np.linalg.norm(quat), q_joint])
        model, data = self._model, self._est_data
        com_local = np.array(pin.centerOfMass(model, data, q, False))
        feet_local = [pin.updateFramePlacement(model, data, fid) for fid in self._foot_ids]
        total = float(loads.sum())
        if total <= 0.0 and not self._anchored:
            # Nothing loaded yet (start-up): both soles where the command puts them.
            loads, total = np.ones(2), 2.0
        if total > 0.0:
            # The loaded soles are where the command puts them: that fixes the base position.
            offset = (
                sum(
                    w * (cmd.translation - loc.translation)
                    for w, cmd, loc in zip(loads, feet_cmd, feet_local, strict=True)
                )
                / total
            )
            self._base_offset = np.asarray(offset)
            self._anchored = True
        feet = [pin.SE3(loc.rotation, loc.translation + self._base_offset) for loc in feet_local]
        return com_local + self._base_offset, feet

    def _update_hand_load(self, sensors: SlaveSensors, com: Vec, dt: float) -> None:
        """The balance-point shift of the hand loads (module docstring, step 7).

        Uses the estimated posture of :meth:`_estimate` (its forward kinematics).
        """
        c = self.config
        if not c.hand_load_compensation:
            return
        hands = (sensors.left_hand, sensors.right_hand)
        fz = np.array([float(np.asarray(w.force_world_n, dtype=float)[2]) for w in hands])
        blend = 1.0 - math.exp(-dt / c.hand_load_time_constant_s)
        self.hand_load_n = self.hand_load_n + blend * (fz - self.hand_load_n)
        support = self.robot.mass_kg * c.gravity_mps2 - float(self.hand_load_n.sum())
        if support <= 0.0:
            # The hands hold the robot up: no standing balance to correct (a shift kept
            # from the cycles before, saturated as the support fell to 0, would stay).
            self.hand_load_shift = np.zeros(2)
            return
        moment = np.zeros(2)
        for fid, load in zip(self._hand_ids, self.hand_load_n, strict=True):
            r = pin.updateFramePlacement(self._model, self._est_data, fid).translation
            moment -= (r[:2] + self._base_offset[:2] - com[:2]) * load
        limit = c.max_hand_load_shift_m
        self.hand_load_shift = np.clip(moment / support, -limit, limit)

    # ------------------------------------------------------------------ cycle

    def step(
        self,
        sensors: SlaveSensors,
        command: EffectiveCommand,
        dt: float,
        floor_heights_m: tuple[float, float] | None = None,
    ) -> StabilizerOutput:
        """One control cycle (see module docstring).

        ``floor_heights_m``: the floor under the (left, right) sole (m, world z; the
        floor-height detector's estimate), or None when unknown: then both feet
        stand on the level of the lower commanded sole.

        Raises:
            InputRejected: sensors without the robot's IK joints.
            ValueError: ``dt <= 0`` or a non-finite floor height.

        """
        if not dt > 0.0:
            raise ValueError(f"dt must be > 0, got {dt}")
        if floor_heights_m is not None and not all(math.isfinite(h) for h in floor_heights_m):
            raise ValueError(f"floor heights must be finite, got {floor_heights_m}")
        c = self.config
        model, data = self._model, self._cmd_data
        q_cmd = np.asarray(command.q, dtype=float)
        pin.forwardKinematics(model, data, q_cmd)
        feet_cmd = [pin.updateFramePlacement(model, data, fid).copy() for fid in self._foot_ids]
        base_cmd = pin.updateFramePlacement(model, data, self._base_id).copy()
        com_cmd = np.array(pin.centerOfMass(model, data, pin.KinematicLevel.POSITION, False))

        wrenches = (sensors.left_foot, sensors.right_foot)
        fz = np.array([max(0.0, float(w.force_local_n[2])) for w in wrenches])
        loads = np.where(fz > c.contact_threshold_n, fz, 0.0)
        com, feet_est = self._estimate(sensors, feet_cmd, loads)
        if floor_heights_m is None:
            lower = min(f.translation[2] for f in feet_cmd)
            floors = [lower, lower]
        else:
            floors = [float(h) for h in floor_heights_m]
        self._update_hand_load(sensors, com, dt)
        # A sole on a detected step is not a swing foot: without the floor under each foot
        # the left sole standing on a 0.07 m step read as swinging (it is 0.07 m above the
        # lower one), and in single support on it the stabilizer had no support foot at all.
        swing = [f.translation[2] > floors[i] + c.swing_height_m for i, f in enumerate(feet_cmd)]
        planned = [not swing[i] for i in range(2)]
        support = [bool(loads[i] > 0.0 and planned[i]) for i in range(2)]
        # The LIPM height is taken over the floor the robot stands on.
        floor_z = min((floors[i] for i in range(2) if planned[i]), default=min(floors))

        com_ref = np.asarray(command.com_ref_m, dtype=float)
        zmp_ref = np.asarray(command.zmp_ref_m, dtype=float)
        if self._previous_com is None or self._previous_com_ref is None:
            self._previous_com, self._previous_com_ref = com, com_ref
        # First-order low-pass of the backward differences (same filter on both, same lag).
        blend = 1.0 - math.exp(-2.0 * math.pi * c.com_velocity_cutoff_hz * dt)
        self._com_velocity += blend * ((com - self._previous_com) / dt - self._com_velocity)
        self._ref_velocity += blend * ((com_ref - self._previous_com_ref) / dt - self._ref_velocity)
        com_velocity, ref_velocity = self._com_velocity, self._ref_velocity
        self._previous_com, self._previous_com_ref = com, com_ref
        height = max(float(com_ref[2] - floor_z), 0.05)
        omega = math.sqrt(c.gravity_mps2 / height)
        # The point the ZMP follows: the COM moved by the hand loads' balance shift.
        dcm = com + np.array([*self.hand_load_shift, 0.0]) + com_velocity / omega
        dcm_ref = com_ref + ref_velocity / omega

        # Measured ZMP at the estimated sole poses (the command's world).
        origins = [f.translation for f in feet_est]
        forces = [f.rotation @ w.force_local_n for f, w in zip(feet_est, wrenches, strict=True)]
        torques = [f.rotation @ w.torque_local_nm for f, w in zip(feet_est, wrenches, strict=True)]
        zmp, zmp_valid = zmp_from_wrenches(origins, forces, torques, c.contact_threshold_n)

        active = c.enabled and any(support)
        if sum(support) == 2:
            support_state = SupportState.DOUBLE
        elif support[0]:
            support_state = SupportState.LEFT
        elif support[1]:
            support_state = SupportState.RIGHT
        else:
            support_state = SupportState.NONE

        polygons = [self._world_polygon(self._inset_local[i], feet_cmd[i]) for i in range(2)]
        zmp_desired = zmp_ref.copy()
        dcm_error = (dcm - dcm_ref)[:2]
        if active:
            gain = 1.0 + c.dcm_feedback_gain_per_s / omega
            target = zmp_ref[:2] + gain * dcm_error
            # Feet commanded on the floor but unloaded (rocking, landing) still count: the
            # force-difference control pushes them back down.
            hull = self._support_hull(polygons, planned)
            zmp_desired[:2] = clamp_to_polygon(target, hull)
            # Measured ZMP in the edge band: the feet are tipping, not tracking.
            saturated = not zmp_valid or bool(
                np.any(np.abs(clamp_to_polygon(zmp[:2], hull) - zmp[:2]) > 1e-9)
            )
            self._update_compliance(zmp_desired, fz, planned, support, feet_cmd, wrenches, dt)
            self._update_placement(planned, support, feet_cmd, feet_est, forces, dt)
            self._update_com(zmp, zmp_desired, saturated, dcm_error, dt)
            self._update_attitude(sensors, base_cmd, dt)
        else:
            self._relax(dt, c.swing_time_constant_s)

        positions, q_out, residuals = self._solve(q_cmd, com_cmd, feet_cmd, base_cmd)
        if self._last_positions is None:
            velocities = np.asarray(command.v, dtype=float)[6:].copy()
        else:
            velocities = (positions - self._last_positions) / dt
        self._last_positions = positions
        mode = command.mode if c.enabled else StabilizerMode.PASSTHROUGH
        rotation = [np.array([*self.ankle_offset[i], 0.0]) for i in range(2)]
        state = StabilizerStateData(
            stamp_ns=int(sensors.stamp_ns),
            mode=mode,
            support=support_state,
            zmp_ref_m=zmp_ref,
            zmp_desired_m=zmp_desired,
            zmp_measured_m=zmp,
            zmp_measured_valid=zmp_valid,
            com_ref_m=com_ref,
            com_measured_m=com,
            dcm_ref_m=dcm_ref,
            dcm_measured_m=dcm,
            com_offset_m=np.array([*(self.com_offset - self.hand_load_shift), 0.0]),  # to the IK
            left_foot_rotation_offset_rad=rotation[0],
            right_foot_rotation_offset_rad=rotation[1],
            left_foot_z_offset_m=0.5 * self.foot_z_difference_m,
            right_foot_z_offset_m=-0.5 * self.foot_z_difference_m,
            ik_com_residual_m=residuals[0],
            ik_feet_residual_m=residuals[1],
        )
        return StabilizerOutput(positions, velocities, q_out, state)

    # ------------------------------------------------------------------ parts

    @staticmethod
    def _world_polygon(local: Vec, sole: pin.SE3) -> Vec:
        rotation = sole.rotation[:2, :2]
        return np.asarray(local) @ rotation.T + sole.translation[:2]

    def _support_hull(self, polygons: list[Vec], planned: list[bool]) -> Vec:
        """Hull of the planned support soles (cached: the feet rarely move)."""
        chosen = [p for p, s in zip(polygons, planned, strict=True) if s]
        if len(chosen) == 1:
            return chosen[0]
        key = polygons[0].tobytes() + polygons[1].tobytes()
        if self._hull_cache is None or self._hull_cache[0] != key:
            self._hull_cache = (key, convex_hull_xy(np.vstack(chosen)))
        return self._hull_cache[1]

    def _update_compliance(
        self,
        zmp_desired: Vec,
        fz: Vec,
        planned: list[bool],
        support: list[bool],
        feet_cmd: list[pin.SE3],
        wrenches: tuple,
        dt: float,
    ) -> None:
        c = self.config
        total = float(fz.sum())
        polygons = [self._world_polygon(self._polygons_local[i], feet_cmd[i]) for i in range(2)]
        origins = [feet_cmd[i].translation[:2] if planned[i] else None for i in range(2)]
        targets = distribute_zmp(
            zmp_desired[:2],
            total,
            origins[0],
            origins[1],
            polygons[0] if planned[0] else None,
            polygons[1] if planned[1] else None,
        )
        for i in range(2):
            target = targets[i]
            if target is None or not support[i]:
                self.ankle_offset[i] = damping_step(
                    self.ankle_offset[i],
                    0.0,
                    1.0,
                    c.swing_time_constant_s,
                    c.max_ankle_offset_rad,
                    dt,
                )
                continue
            sole = feet_cmd[i]
            cop_local = (
                sole.rotation.T @ np.array([*(target.cop_world_m - sole.translation[:2]), 0.0])
            )[:2]
            desired = desired_ankle_moment(cop_local, target.normal_force_n)
            measured = np.asarray(wrenches[i].torque_local_nm, dtype=float)[:2]
            self.ankle_offset[i] = damping_step(
                self.ankle_offset[i],
                measured - desired,
                c.ankle_damping_nms_per_rad,
                c.ankle_time_constant_s,
                c.max_ankle_offset_rad,
                dt,
            )
        if all(planned):
            assert targets[0] is not None and targets[1] is not None
            error = (fz[0] - fz[1]) - (targets[0].normal_force_n - targets[1].normal_force_n)
            self.foot_z_difference_m = float(
                damping_step(
                    self.foot_z_difference_m,
                    error,
                    c.force_difference_damping_ns_per_m,
                    c.force_difference_time_constant_s,
                    c.max_foot_z_offset_m,
                    dt,
                )
            )
        else:
            self.foot_z_difference_m = float(
                damping_step(
                    self.foot_z_difference_m,
                    0.0,
                    1.0,
                    c.swing_time_constant_s,
                    c.max_foot_z_offset_m,
                    dt,
                )
            )

    def _update_placement(
        self,
        planned: list[bool],
        support: list[bool],
        feet_cmd: list[pin.SE3],
        feet_est: list[pin.SE3],
        forces: list[Vec],
        dt: float,
    ) -> None:
        """Horizontal sole offsets: swing feet land where commanded, support feet do not fight.

        A swing foot's target moves by the integral of its placement error (the
        stance leg's deflection shifts it); in double support each sole yields
        to the horizontal force it carries beyond its share, which removes the
        squeeze of a closed chain whose soles stand slightly off the command.
        """
        c = self.config
        if all(support):
            total = forces[0][:2] + forces[1][:2]
            fz = np.array([max(forces[i][2], 0.0) for i in range(2)])
            share = fz / max(float(fz.sum()), 1e-9)
            for i in range(2):
                error = forces[i][:2] - share[i] * total
                self.foot_xy_offset[i] = damping_step(
                    self.foot_xy_offset[i],
                    error,
                    c.foot_horizontal_damping_ns_per_m,
                    math.inf,
                    c.max_foot_xy_offset_m,
                    dt,
                )
            return
        for i in range(2):
            if not planned[i] and not support[i]:
                error = (feet_cmd[i].translation - feet_est[i].translation)[:2]
                self.foot_xy_offset[i] = np.clip(
                    self.foot_xy_offset[i] + c.swing_placement_gain_per_s * error * dt,
                    -c.max_foot_xy_offset_m,
                    c.max_foot_xy_offset_m,
                )

    def _update_com(
        self, zmp: Vec, zmp_desired: Vec, saturated: bool, dcm_error: Vec, dt: float
    ) -> None:
        """COM correction: ZMP admittance while tracking, inward DCM shift when at risk."""
        c = self.config
        omega = 2.0 * math.pi * c.com_return_frequency_hz
        acceleration = -2.0 * omega * self.com_offset_velocity - omega * omega * self.com_admittance
        if not saturated:
            acceleration = acceleration + c.com_admittance_gain_per_s2 * (zmp[:2] - zmp_desired[:2])
        # Semi-implicit Euler of the critically damped return spring.
        self.com_offset_velocity = self.com_offset_velocity + acceleration * dt
        self.com_admittance = self.com_admittance + self.com_offset_velocity * dt
        norm = float(np.hypot(dcm_error[0], dcm_error[1]))
        excess = max(0.0, norm - c.dcm_dead_zone_m)
        shift = -c.com_dcm_shift_gain * excess / norm * dcm_error if norm > 0.0 else 0.0 * dcm_error
        blend = 1.0 - math.exp(-dt / c.com_dcm_shift_time_constant_s)
        self.com_dcm_shift = self.com_dcm_shift + blend * (shift - self.com_dcm_shift)
        total = self.com_admittance + self.com_dcm_shift
        limit = c.max_com_offset_m
        # Rate limit: an impact or a sensor glitch must not throw the pelvis around.
        step = c.max_com_offset_speed_mps * dt
        total = np.minimum(np.maximum(total, self.com_offset - step), self.com_offset + step)
        clipped = np.clip(total, -limit, limit)
        if np.any(clipped != total):
            # Saturated: hold the admittance part where it is (no wind-up).
            self.com_admittance = clipped - self.com_dcm_shift
            self.com_offset_velocity[:] = 0.0
        self.com_offset = clipped

    def _update_attitude(self, sensors: SlaveSensors, base_cmd: pin.SE3, dt: float) -> None:
        c = self.config
        if c.attitude_gain_per_s <= 0.0:
            return
        quat = np.asarray(sensors.imu.orientation_xyzw, dtype=float)
        measured = pin.Quaternion(quat / np.linalg.norm(quat)).toRotationMatrix()
        # Tilt error about the world's horizontal axes (yaw is the command's business).
        error = pin.log3(measured @ base_cmd.rotation.T)[:2]
        self.attitude_offset = damping_step(
            self.attitude_offset,
            -c.attitude_gain_per_s * error,
            1.0,
            c.attitude_time_constant_s,
            c.max_attitude_offset_rad,
            dt,
        )

    def _relax(self, dt: float, time_constant_s: float) -> None:
        c = self.config
        self.ankle_offset = damping_step(
            self.ankle_offset, 0.0, 1.0, time_constant_s, c.max_ankle_offset_rad, dt
        )
        self.foot_z_difference_m = float(
            damping_step(
                self.foot_z_difference_m, 0.0, 1.0, time_constant_s, c.max_foot_z_offset_m, dt
            )
        )
        self._update_com(np.zeros(3), np.zeros(3), True, np.zeros(2), dt)
        self.attitude_offset = damping_step(
            self.attitude_offset,
            0.0,
            1.0,
            c.attitude_time_constant_s,
            c.max_attitude_offset_rad,
            dt,
        )

    def _offsets_zero(self) -> bool:
        """Every correction below 1 nm / 1 nrad: round-off, the command goes out unchanged."""
        tiny = OFFSET_EPSILON
        return bool(
            np.abs(self.com_offset).max() < tiny
            and np.abs(self.ankle_offset).max() < tiny
            and abs(self.foot_z_difference_m) < tiny
            and np.abs(self.attitude_offset).max() < tiny
            and np.abs(self.foot_xy_offset).max() < tiny
            and np.abs(self.hand_load_shift).max() < tiny
        )

    def _solve(
        self, q_cmd: Vec, com_cmd: Vec, feet_cmd: list[pin.SE3], base_cmd: pin.SE3
    ) -> tuple[Vec, Vec, tuple[float, float]]:
        """Joint positions realising the corrected task-space references (IK)."""
        if not self.config.enabled or self._offsets_zero():
            self._correction[:] = 0.0
            return q_cmd[7:].copy(), q_cmd.copy(), (0.0, 0.0)
        z_offsets = (0.5 * self.foot_z_difference_m, -0.5 * self.foot_z_difference_m)
        feet = []
        for i, sole in enumerate(feet_cmd):
            rotation = sole.rotation @ _exp3(np.array([*self.ankle_offset[i], 0.0]))
            position = sole.translation + np.array([*self.foot_xy_offset[i], z_offsets[i]])
            feet.append(FrameTarget(position, rotation))
        base_rotation = _exp3(np.array([*self.attitude_offset, 0.0])) @ base_cmd.rotation
        com = com_cmd + np.array([*(self.com_offset - self.hand_load_shift), 0.0])
        targets = IkTargets(
            com_position_m=com,
            left_foot=feet[0],
            right_foot=feet[1],
            left_hand=None,
            right_hand=None,
            head=None,
            base=FrameTarget(None, base_rotation),
            joint_reference_rad=q_cmd[7 + self._ref_idx],
        )
        q_start = np.asarray(pin.integrate(self._model, q_cmd, self._correction))
        result = self._ik.solve(q_start, targets)
        self._correction = np.asarray(pin.difference(self._model, q_cmd, result.q))
        residuals = result.residuals
        feet_residual = max(residuals[f].position_m for f in FEET if f in residuals)
        com_residual = residuals["com"].position_m if "com" in residuals else 0.0
        return result.q[7:].copy(), result.q, (float(com_residual), float(feet_residual))
