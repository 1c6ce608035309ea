"""Data records of the slave robot side: sensors, ground truth, stabilizer state.

They mirror ``SlaveSensors``, ``SlaveGroundTruth`` and ``StabilizerState`` of
``tablis_interfaces`` one to one (:mod:`tablis_teleop.conversions` maps them).
World frame: x forward, y left, z up; SI units; quaternions (x, y, z, w).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from tablis_teleop.core.types import LIMBS, LimbWrench, LimbWrenches, Pose, StageStamp, Vec


@dataclass(frozen=True, eq=False)
class ImuSample:
    """An ideal pelvis IMU: attitude, angular velocity and specific force (pelvis frame)."""

    orientation_xyzw: Vec = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))
    angular_velocity_radps: Vec = field(default_factory=lambda: np.zeros(3))
    linear_acceleration_mps2: Vec = field(default_factory=lambda: np.zeros(3))


@dataclass(frozen=True, eq=False)
class SlaveSensors:
    """Everything the slave robot measures in one control period (see ``SlaveSensors.msg``).

    Joint arrays are indexed like ``joint_names``; the four wrenches are those
    the environment exerts on each limb, at the limb frame of the robot YAML.
    """

    stamp_ns: int
    joint_names: tuple[str, ...]
    positions_rad: Vec
    velocities_radps: Vec
    efforts_nm: Vec
    imu: ImuSample
    left_hand: LimbWrench
    right_hand: LimbWrench
    left_foot: LimbWrench
    right_foot: LimbWrench
    zmp_measured_m: Vec
    zmp_measured_valid: bool
    command_timeouts: int = 0
    rejected_commands: int = 0
    trace: tuple[StageStamp, ...] = ()

    def limb_wrenches(self) -> LimbWrenches:
        """The four wrenches as a :class:`~tablis_teleop.core.types.LimbWrenches` record."""
        return LimbWrenches(
            stamp_ns=self.stamp_ns,
            trace=self.trace,
            **{limb: getattr(self, limb) for limb in LIMBS},
        )


class FallReason(IntEnum):
    """Why the simulation declared a fall (``SlaveGroundTruth.FALL_*``)."""

    NONE = 0
    PELVIS_LOW = 1
    TILT = 2


@dataclass(frozen=True, eq=False)
class SlaveGroundTruth:
    """Simulator ground truth for evaluation only (see ``SlaveGroundTruth.msg``)."""

    stamp_ns: int
    base_pose: Pose
    base_linear_velocity_mps: Vec
    base_angular_velocity_radps: Vec
    com_m: Vec
    com_velocity_mps: Vec
    support_polygon_m: Vec  # (N, 2), counter-clockwise; empty when nothing touches
    zmp_margin_m: float
    torso_tilt_rad: float
    fallen: bool
    fall_reason: FallReason = FallReason.NONE
    fall_time_s: float = 0.0


class StabilizerMode(IntEnum):
    """``StabilizerState.MODE_*``."""

    ACTIVE = 0
    HOLDING = 1
    RESUMING = 2
    PASSTHROUGH = 3


class SupportState(IntEnum):
    """``StabilizerState.SUPPORT_*``: feet commanded on the floor and loaded."""

    NONE = 0
    LEFT = 1
    RIGHT = 2
    DOUBLE = 3


@dataclass(frozen=True, eq=False)
class StabilizerStateData:
    """One stabilizer cycle's internals (see ``StabilizerState.msg``); points in world (m)."""

    stamp_ns: int
    mode: StabilizerMode
    support: SupportState
    zmp_ref_m: Vec
    zmp_desired_m: Vec
    zmp_measured_m: Vec
    zmp_measured_valid: bool
    com_ref_m: Vec
    com_measured_m: Vec
    dcm_ref_m: Vec
    dcm_measured_m: Vec
    com_offset_m: Vec
    left_foot_rotation_offset_rad: Vec
    right_foot_rotation_offset_rad: Vec
    left_foot_z_offset_m: float
    right_foot_z_offset_m: float
    ik_com_residual_m: float = 0.0
    ik_feet_residual_m: float = 0.0
    compute_time_s: float = 0.0
    rejected_commands: int = 0
    command_misses: int = 0
    stale_holds: int = 0
    trace: tuple[StageStamp, ...] = ()

    @property
    def zmp_error_m(self) -> Vec:
        """Measured minus reference ZMP (m); zero when the measurement is invalid."""
        if not self.zmp_measured_valid:
            return np.zeros(3)
        return np.asarray(self.zmp_measured_m) - np.asarray(self.zmp_ref_m)

    @property
    def dcm_error_m(self) -> Vec:
        """Measured minus reference DCM (m)."""
        return np.asarray(self.dcm_measured_m) - np.asarray(self.dcm_ref_m)
