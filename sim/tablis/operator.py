"""The virtual operator: hands and feet that follow an intent through a human-like impedance.

The operator is not a multibody: each hand or foot is a spring-damper
between the intent target and the grip/pedal it holds (the feet are bound
to the pedals), plus the operator's own push (the intent's feed-forward
wrench)::

    F = K (x_d − x) + D (ẋ_d − ẋ) + F_ff
    M = K_r log(R_d Rᵀ) + D_r (ω_d − ω) + M_ff          (world axes, at the grip/pedal)

``(F, M)`` is what the operator applies on the device; the device pushes
back with ``−(F, M)`` — what the operator *feels* (the force a sensor between
hand and grip would read, thesis Fig 4.16). The operator also records how far
it is pushed off its intent. Target velocities are central differences of
the intent. Default gains are of human limb endpoint impedance (hands ~1
kN/m, legs a few kN/m, damping ratio ~0.3-0.7); the back-drivability test
uses a stiff grip so the motion is imposed like a hand shaking the leg.

The operator walks on the floor it feels: :meth:`VirtualOperator.follow_floor`
raises each foot's target z (stance and swing) by that foot's virtual-floor
height, rate-limited (the master's floor jumps when the slave detects a
step), as a human would rest the foot on the raised floor instead of
pressing it into it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from sim.tablis.intents import LEFT_FOOT, RIGHT_FOOT, Intent, LimbTargets
from sim.tablis.world import EndEffectorState
from tablis_teleop.core.config import param
from tablis_teleop.core.haptics.terms import clip_norm
from tablis_teleop.core.haptics.types import VirtualOperatorState
from tablis_teleop.core.types import LIMBS, Pose

Vec = NDArray[np.float64]


@dataclass(frozen=True)
class ImpedanceConfig:
    """One limb's endpoint impedance."""

    stiffness_npm: float = param(1000.0, "N/m", lo=0.0, hi=1e6)
    damping_nspm: float = param(50.0, "N s/m", lo=0.0, hi=1e5)
    rot_stiffness_nmprad: float = param(10.0, "N m/rad", lo=0.0, hi=1e4)
    rot_damping_nmsprad: float = param(0.5, "N m s/rad", lo=0.0, hi=1e3)
    max_force_n: float = param(400.0, "strongest push (N)", lo=0.0, hi=5000.0)
    max_torque_nm: float = param(30.0, "strongest twist (N m)", lo=0.0, hi=500.0)


@dataclass(frozen=True)
class OperatorConfig:
    """Impedances of hands and feet (defaults: a relaxed seated operator)."""

    hand: ImpedanceConfig = field(
        default_factory=lambda: ImpedanceConfig(800.0, 40.0, 10.0, 0.5, 200.0, 20.0)
    )
    foot: ImpedanceConfig = field(
        default_factory=lambda: ImpedanceConfig(3000.0, 150.0, 60.0, 2.0, 800.0, 60.0)
    )
    velocity_step_s: float = param(
        1e-3, "central-difference step for target velocities (s)", lo=1e-5, hi=0.1
    )


#: A stiff hand on a sensor handle, for shaking the leg (thesis Fig 4.16).
SHAKING_HAND = ImpedanceConfig(20000.0, 400.0, 500.0, 10.0, 2000.0, 200.0)


class VirtualOperator:
    """Applies the operator's wrenches on the device from an intent (see module docstring)."""

    def __init__(self, intent: Intent, config: OperatorConfig = OperatorConfig()) -> None:
        self.intent = intent
        self.config = config
        self._impedances = (config.hand, config.hand, config.foot, config.foot)
        n = len(LIMBS)
        self.felt_wrench = np.zeros((n, 6))
        self.position_deviation_m = np.zeros(n)
        self.rotation_deviation_rad = np.zeros(n)
        self.targets: LimbTargets | None = None
        #: Added to the (left, right) foot target z: the floor the foot feels (m).
        self.floor_offset_m = np.zeros(2)

    def follow_floor(self, floor_height_m: Vec, max_step_m: float) -> None:
        """Move the feet's floor offsets toward ``floor_height_m`` by at most ``max_step_m``."""
        delta = np.asarray(floor_height_m, dtype=np.float64) - self.floor_offset_m
        self.floor_offset_m = self.floor_offset_m + np.clip(delta, -max_step_m, max_step_m)

    def _targets(self, t_s: float) -> LimbTargets:
        """The intent's targets with each foot raised by its floor offset."""
        out = self.intent.targets(t_s)
        if not self.floor_offset_m.any():
            return out
        position = out.position_m.copy()
        position[[LEFT_FOOT, RIGHT_FOOT], 2] += self.floor_offset_m
        return LimbTargets(position, out.rotation, out.feedforward_wrench, out.stance)

    def wrenches(self, t_s: float, ee: tuple[EndEffectorState, ...]) -> Vec:
        """(4, 6) wrenches the operator applies on grips and pedals at ``t_s`` (world axes)."""
        h = self.config.velocity_step_s
        now, before, after = (
            self._targets(t_s),
            self._targets(t_s - h),
            self._targets(t_s + h),
        )
        self.targets = now
        out = np.empty((len(LIMBS), 6))
        for i, (imp, state) in enumerate(zip(self._impedances, ee, strict=True)):
            velocity_d = (after.position_m[i] - before.position_m[i]) / (2 * h)
            omega_d = pin.log3(after.rotation[i] @ before.rotation[i].T) / (2 * h)
            error = now.position_m[i] - state.position_m
            rot_error = pin.log3(now.rotation[i] @ state.rotation.T)
            force = (
                imp.stiffness_npm * error
                + imp.damping_nspm * (velocity_d - state.linear_mps)
                + now.feedforward_wrench[i, :3]
            )
            torque = (
                imp.rot_stiffness_nmprad * rot_error
                + imp.rot_damping_nmsprad * (omega_d - state.angular_radps)
                + now.feedforward_wrench[i, 3:]
            )
            out[i, :3] = clip_norm(force, imp.max_force_n)
            out[i, 3:] = clip_norm(torque, imp.max_torque_nm)
            self.position_deviation_m[i] = float(np.linalg.norm(error))
            self.rotation_deviation_rad[i] = float(np.linalg.norm(rot_error))
        self.felt_wrench = -out
        return out

    def state(self, stamp_ns: int, ee: tuple[EndEffectorState, ...]) -> VirtualOperatorState | None:
        """What the operator wants and feels after the last :meth:`wrenches` (None before)."""
        targets = self.targets
        if targets is None:
            return None
        intent_poses = tuple(
            Pose(
                targets.position_m[i].copy(),
                np.asarray(pin.Quaternion(targets.rotation[i]).coeffs()),
            )
            for i in range(len(LIMBS))
        )
        return VirtualOperatorState(
            stamp_ns=stamp_ns,
            intent=self.intent.name,
            felt_wrench=self.felt_wrench.copy(),
            intent_poses=intent_poses,
            device_poses=tuple(Pose(e.position_m, e.quaternion_xyzw) for e in ee),
            position_deviation_m=self.position_deviation_m.copy(),
            rotation_deviation_rad=self.rotation_deviation_rad.copy(),
        )
