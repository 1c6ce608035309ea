"""Link poses of a robot from its joint positions and base pose (forward kinematics).

For every link (URDF body frame) of a Pinocchio model, the pose in the
world is ``world_T_link = transform_base_to_world * base_T_link(q)``, with
``base_T_link`` from :func:`pinocchio.framesForwardKinematics`. The model is
one the project already loads (:func:`~tablis_teleop.core.kinematics.robot_model.load_robot`
for the slave, the TABLIS master model of ``sim/tablis/model.py``); a
floating-base model (``JointModelFreeFlyer``, ``nq = 7 + n``) takes the base
pose as its first seven configuration entries, a fixed-base one is moved by
the base pose afterwards.

Joint positions come by name (the order of a sensor message's
``joint_names``); joints the model does not have (the slave's locked
grippers) are ignored, model joints that are not given keep the reference
posture's value. Non-finite input raises :class:`~tablis_teleop.core.errors.InputRejected`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from tablis_teleop.core.errors import InputRejected

Vec = NDArray[np.float64]
IDENTITY_QUATERNION_XYZW = (0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True)
class LinkPoses:
    """Poses of every link in the world at one instant.

    Attributes:
        names: link names (URDF body frames) in model order.
        parents: index into ``names`` of each link's parent link (-1 for the root).
        positions_m: (N, 3) link origins in the world (m).
        quaternions_xyzw: (N, 4) link orientations, link -> world (unit quaternions).

    """

    names: tuple[str, ...]
    parents: tuple[int, ...]
    positions_m: Vec
    quaternions_xyzw: Vec

    def position_of(self, name: str) -> Vec:
        """World position (m) of link ``name``."""
        return self.positions_m[self.names.index(name)]

    def segments_m(self) -> Vec:
        """(M, 2, 3) parent-origin -> child-origin segments: the stick figure (m)."""
        pairs = [(p, i) for i, p in enumerate(self.parents) if p >= 0]
        if not pairs:
            return np.zeros((0, 2, 3))
        idx = np.asarray(pairs)
        return np.stack([self.positions_m[idx[:, 0]], self.positions_m[idx[:, 1]]], axis=1)


def _finite(field: str, values: Vec) -> Vec:
    if not np.all(np.isfinite(values)):
        raise InputRejected(field, values.tolist(), "non-finite value")
    return values


class LinkPoseSolver:
    """Forward kinematics of all links of ``model`` (see module docstring).

    Args:
        model: Pinocchio model, floating base (free flyer as joint 1) or fixed base.
        reference_q: configuration used for joints that are not given (default neutral).

    """

    def __init__(self, model: pin.Model, reference_q: Vec | None = None) -> None:
        self.model = model
        self.data = model.createData()
        self.floating = model.njoints > 1 and model.joints[1].shortname() == "JointModelFreeFlyer"
        q0 = pin.neutral(model) if reference_q is None else np.asarray(reference_q, dtype=float)
        if q0.shape != (model.nq,):
            raise ValueError(f"reference_q has shape {q0.shape}, the model needs ({model.nq},)")
        self.reference_q = q0.copy()
        first_joint = 2 if self.floating else 1
        self._q_index = {
            str(model.names[j]): int(model.joints[j].idx_q)
            for j in range(first_joint, model.njoints)
            if model.joints[j].nq == 1
        }
        bodies = [i for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY]
        self.frame_ids = tuple(bodies)
        self.names = tuple(str(model.frames[i].name) for i in bodies)
        # A link's parent: the nearest body frame up its chain of frames (joints and
        # fixed frames in between), -1 for the root.
        position_of = {frame_id: k for k, frame_id in enumerate(bodies)}
        parents = []
        for frame_id in bodies:
            up = int(model.frames[frame_id].parentFrame)
            while up not in position_of and up != int(model.frames[up].parentFrame):
                up = int(model.frames[up].parentFrame)
            parents.append(position_of.get(up, -1) if up != frame_id else -1)
        self.parents = tuple(parents)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The 1-DOF joints this model takes by name."""
        return tuple(self._q_index)

    def configuration(self, joint_names: Sequence[str], positions_rad: Sequence[float]) -> Vec:
        """The reference configuration with the given joints set (unknown names ignored)."""
        values = _finite("positions_rad", np.asarray(positions_rad, dtype=float))
        if len(joint_names) != values.shape[0]:
            raise InputRejected(
                "joint_names", len(joint_names), f"{values.shape[0]} positions for this many names"
            )
        q = self.reference_q.copy()
        for name, value in zip(joint_names, values, strict=True):
            index = self._q_index.get(name)
            if index is not None:
                q[index] = value
        return q

    def poses(
        self,
        joint_names: Sequence[str],
        positions_rad: Sequence[float],
        base_position_m: Sequence[float] = (0.0, 0.0, 0.0),
        base_quaternion_xyzw: Sequence[float] = IDENTITY_QUATERNION_XYZW,
    ) -> LinkPoses:
        """World poses of every link for these joint positions and this base pose."""
        q = self.configuration(joint_names, positions_rad)
        base_p = _finite("base_position_m", np.asarray(base_position_m, dtype=float))
        base_q = _finite("base_quaternion_xyzw", np.asarray(base_quaternion_xyzw, dtype=float))
        norm = float(np.linalg.norm(base_q))
        if norm < 1e-9:
            raise InputRejected("base_quaternion_xyzw", base_q.tolist(), "zero quaternion")
        base_q = base_q / norm
        transform_base_to_world = pin.XYZQUATToSE3(np.concatenate([base_p, base_q]))
        if self.floating:
            q[:7] = pin.SE3ToXYZQUAT(transform_base_to_world)
            transform_base_to_world = pin.SE3.Identity()
        pin.framesForwardKinematics(self.model, self.data, q)
        positions = np.empty((len(self.frame_ids), 3))
        quaternions = np.empty((len(self.frame_ids), 4))
        for k, frame_id in enumerate(self.frame_ids):
            xyzquat = pin.SE3ToXYZQUAT(transform_base_to_world * self.data.oMf[frame_id])
            positions[k] = xyzquat[:3]
            quaternions[k] = xyzquat[3:]
        return LinkPoses(self.names, self.parents, positions, quaternions)
