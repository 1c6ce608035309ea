"""The master device as the haptics core sees it: a fixed-base Pinocchio model plus limits.

:class:`MasterModel` is built by whoever owns the device description (for
TABLIS: ``sim/tablis/model.py`` from ``sim/tablis/tablis.yaml``); the core only
needs the kinematic tree, the four end-effector frames in
:data:`~tablis_teleop.core.types.LIMBS` order, the home posture and the joint
torque limits. Every joint is a 1-DOF revolute joint, so ``q`` and ``v`` have
the same size and index the same joints as :attr:`MasterModel.joint_names`.

:class:`MasterKinematics` evaluates, for one ``(q, v)``, everything the torque
terms of thesis Eq 5.1 need: end-effector placements, 6 x n Jacobians in the
``LOCAL_WORLD_ALIGNED`` convention (the twist of the end-effector frame
origin, in master-frame axes, so ``τ = Jᵀ [f; τ_ee]`` maps a wrench applied
at the end effector, in master axes, to joint torques) and twists
``J v``, and the static gravity torque ``g(q)`` (RNEA with v = a = 0).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.types import LIMBS

Vec = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class MasterModel:
    """A fixed-base master device (see module docstring).

    Attributes:
        model: Pinocchio model, root fixed to the universe (master frame).
        ee_frames: frame names of the end effectors in ``LIMBS`` order
            (left hand, right hand, left foot, right foot).
        q_home_rad: home posture (n,).
        tau_limit_nm: torque limit the command never exceeds (n,), the peak torque.
        tau_continuous_nm: thermally continuous torque (n,).
        joint_names: derived from ``model`` (Pinocchio order).

    """

    model: pin.Model
    ee_frames: tuple[str, ...]
    q_home_rad: Vec
    tau_limit_nm: Vec
    tau_continuous_nm: Vec
    joint_names: tuple[str, ...] = field(init=False)

    def __post_init__(self) -> None:
        m = self.model
        source = f"master model {m.name}"
        if m.nq != m.nv:
            raise ConfigError(
                source, "joints", m.nq, "every joint must be 1-DOF revolute (nq == nv)"
            )
        names = tuple(m.names[1:])
        object.__setattr__(self, "joint_names", names)
        if len(self.ee_frames) != len(LIMBS):
            raise ConfigError(source, "ee_frames", self.ee_frames, f"need one per {LIMBS}")
        for limb, frame in zip(LIMBS, self.ee_frames, strict=True):
            if not m.existFrame(frame):
                raise ConfigError(source, f"ee_frames.{limb}", frame, "no such frame")
        for key in ("q_home_rad", "tau_limit_nm", "tau_continuous_nm"):
            value = np.asarray(getattr(self, key), dtype=np.float64)
            if value.shape != (m.nv,) or not np.all(np.isfinite(value)):
                raise ConfigError(source, key, value.shape, f"expected {m.nv} finite values")
            object.__setattr__(self, key, value)
        if np.any(self.tau_limit_nm <= 0.0):
            raise ConfigError(source, "tau_limit_nm", self.tau_limit_nm.tolist(), "must be > 0")

    @property
    def n_joints(self) -> int:
        """Number of joints (= nq = nv)."""
        return int(self.model.nv)

    @property
    def lower_rad(self) -> Vec:
        """Lower joint position limits (n,)."""
        return np.asarray(self.model.lowerPositionLimit, dtype=np.float64)

    @property
    def upper_rad(self) -> Vec:
        """Upper joint position limits (n,)."""
        return np.asarray(self.model.upperPositionLimit, dtype=np.float64)

    def joint_index(self, name: str) -> int:
        """Index of joint ``name`` into q, v and torque vectors."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise KeyError(f"no joint {name!r} in {self.model.name}") from None


@dataclass(frozen=True, eq=False)
class LimbKinematics:
    """One end effector at one instant (master frame, SI units).

    Attributes:
        position_m: frame origin (3,).
        rotation: 3 x 3 rotation matrix, frame axes in master axes.
        twist: (6,) linear (m/s) and angular (rad/s) velocity, master axes.
        jacobian: (6, n) ``LOCAL_WORLD_ALIGNED`` Jacobian; ``twist = jacobian @ v``.

    """

    position_m: Vec
    rotation: Vec
    twist: Vec
    jacobian: Vec


class MasterKinematics:
    """Evaluates end-effector kinematics and static gravity for one ``(q, v)``."""

    def __init__(self, master: MasterModel) -> None:
        self.master = master
        self._data = master.model.createData()
        self._frame_ids = tuple(master.model.getFrameId(f) for f in master.ee_frames)

    def update(self, q_rad: Vec, v_radps: Vec) -> tuple[LimbKinematics, ...]:
        """End-effector kinematics of the four limbs (``LIMBS`` order) at ``(q, v)``."""
        model, data = self.master.model, self._data
        pin.computeJointJacobians(model, data, q_rad)
        pin.updateFramePlacements(model, data)
        out = []
        for frame_id in self._frame_ids:
            jac = pin.getFrameJacobian(model, data, frame_id, pin.LOCAL_WORLD_ALIGNED)
            placement = data.oMf[frame_id]
            out.append(
                LimbKinematics(
                    placement.translation.copy(), placement.rotation.copy(), jac @ v_radps, jac
                )
            )
        return tuple(out)

    def gravity_torque(self, q_rad: Vec) -> Vec:
        """Joint torques that hold the device still against gravity, ``g(q)`` (N m)."""
        return pin.computeGeneralizedGravity(self.master.model, self._data, q_rad).copy()
