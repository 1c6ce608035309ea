"""Data types of the master side that mirror this issue's messages one to one.

:class:`MasterState` (``MasterState.msg``): master end-effector poses and
twists in the master frame, the same poses in the world through the
virtual-floor odometry, the odometry itself, foot stance and floor forces —
the input of the TABLIS source of the operator tracker.
:class:`MotorThermalState` (``MotorThermalState.msg``) and
:class:`VirtualOperatorState` (``VirtualOperatorState.msg``, what the
simulated operator feels). :mod:`tablis_teleop.conversions` maps them.
Units SI; arrays float64; poses :class:`~tablis_teleop.core.types.Pose`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tablis_teleop.core.types import LIMBS, Pose, StageStamp

Vec = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class MasterState:
    """Master end effectors and virtual-floor odometry at one control cycle.

    Attributes:
        poses_master: four poses in ``LIMBS`` order, master frame (z = 0 is
            the default virtual floor).
        twists_master: (4, 6) linear (m/s) and angular (rad/s) velocities,
            master axes.
        poses_world: the same poses in the world: ``odometry ∘ pose``.
        odometry: ``world_T_master`` (translation in the floor plane, yaw only).
        walked_distance_m: path length the odometry has travelled (m).
        foot_contact: (left, right) stance flags.
        floor_force_n: (left, right) virtual-floor normal force (N, ≥ 0).
        floor_height_m: (left, right) floor height in use (m, master z).

    """

    stamp_ns: int
    poses_master: tuple[Pose, ...]
    twists_master: Vec
    poses_world: tuple[Pose, ...]
    odometry: Pose
    walked_distance_m: float
    foot_contact: tuple[bool, bool]
    floor_force_n: tuple[float, float]
    floor_height_m: tuple[float, float]
    trace: tuple[StageStamp, ...] = ()

    LIMBS = LIMBS


@dataclass(frozen=True, eq=False)
class MotorThermalState:
    """Winding temperatures, currents and derated torque limits of the modelled motors."""

    stamp_ns: int
    joint_names: tuple[str, ...]
    winding_c: Vec
    housing_c: Vec
    current_a: Vec
    torque_limit_nm: Vec
    forced_air: tuple[bool, ...]


@dataclass(frozen=True, eq=False)
class VirtualOperatorState:
    """What the simulated operator wants and feels at grips and pedals (``LIMBS`` order).

    Attributes:
        intent: name of the running operator intent.
        felt_wrench: (4, 6) wrench the device applies on the operator at each
            end effector, world axes at the end-effector origin (N, N m).
        intent_poses: where the operator wants each end effector.
        device_poses: where the grip / pedal is.
        position_deviation_m: (4,) |intent − device| position.
        rotation_deviation_rad: (4,) angle of intent⁻¹ · device.

    """

    stamp_ns: int
    intent: str
    felt_wrench: Vec
    intent_poses: tuple[Pose, ...]
    device_poses: tuple[Pose, ...]
    position_deviation_m: Vec
    rotation_deviation_rad: Vec
