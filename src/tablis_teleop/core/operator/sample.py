"""One operator measurement: six tracked poses and both vertical foot forces.

The six trackers of the thesis' unilateral system (3.6.2, VIVE): head, waist
(taken as the COM, the body's centre of mass is near the navel), both hands,
both feet. Poses are in the operator's world frame (z up, x forward at
calibration), positions in m, orientations as unit quaternions (x, y, z, w).

A sample stores its poses as one ``(6, 7)`` array ``[x y z qx qy qz qw]`` in
:data:`TRACKERS` order, so validation, swapping and jump checks are a few
vectorised numpy operations per control cycle (500 Hz).

The quaternion helpers here are the few the operator cores need (Hamilton
product, inverse, slerp, roll-pitch-yaw, yaw extraction); all take and return
(x, y, z, w) arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.types import QUATERNION_NORM_TOLERANCE, Pose

Vec = NDArray[np.float64]

#: Tracker names, in the row order of :attr:`OperatorSample.poses`.
TRACKERS = ("head", "waist", "left_hand", "right_hand", "left_foot", "right_foot")
HEAD, WAIST, LEFT_HAND, RIGHT_HAND, LEFT_FOOT, RIGHT_FOOT = range(6)
#: Standard gravity (m/s²), for body weight from mass.
GRAVITY_MPS2 = 9.80665


@dataclass(frozen=True, eq=False)
class OperatorSample:
    """Poses of the six trackers and the two vertical sole forces at time ``t_s``.

    Attributes:
        t_s: measurement time (s) on the source's time line (scenario time,
            or playback time of a recording); strictly increasing for new data.
        poses: ``(6, 7)`` rows ``[x, y, z, qx, qy, qz, qw]`` (m, unit quaternion)
            in :data:`TRACKERS` order.
        left_foot_force_n: vertical force under the operator's left sole (N, >= 0).
        right_foot_force_n: vertical force under the right sole (N, >= 0).

    """

    t_s: float
    poses: Vec
    left_foot_force_n: float
    right_foot_force_n: float

    def pose(self, tracker: str) -> Pose:
        """The pose of ``tracker`` (one of :data:`TRACKERS`) as a core :class:`Pose`."""
        row = self.poses[TRACKERS.index(tracker)]
        return Pose(row[:3].copy(), row[3:].copy())

    def validated(self) -> OperatorSample:
        """Return self, or raise :class:`InputRejected` naming the first unusable value.

        Rejected: non-finite time, positions or quaternions; quaternions whose
        norm is off 1 by more than the project tolerance; negative or
        non-finite foot forces.
        """
        if not np.isfinite(self.t_s):
            raise InputRejected("t_s", self.t_s, "non-finite time")
        p = self.poses
        norms = np.sqrt(np.einsum("ij,ij->i", p[:, 3:], p[:, 3:]))
        finite = np.isfinite(p).all(axis=1)
        bad_norm = np.abs(norms - 1.0) > QUATERNION_NORM_TOLERANCE
        if not finite.all() or bad_norm.any():
            for i, name in enumerate(TRACKERS):
                if not np.isfinite(p[i, :3]).all():
                    raise InputRejected(f"{name}.position", p[i, :3].tolist(), "non-finite")
                if not np.isfinite(p[i, 3:]).all():
                    raise InputRejected(f"{name}.orientation", p[i, 3:].tolist(), "non-finite")
                if bad_norm[i]:
                    raise InputRejected(
                        f"{name}.orientation", p[i, 3:].tolist(), f"quaternion norm {norms[i]:.6f}"
                    )
        for name in ("left_foot_force_n", "right_foot_force_n"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0.0:
                raise InputRejected(name, value, "must be finite and >= 0")
        return self

    def with_rows_swapped(self, a: int, b: int) -> OperatorSample:
        """A copy with tracker rows ``a`` and ``b`` exchanged (forces unchanged)."""
        poses = self.poses.copy()
        poses[[a, b]] = poses[[b, a]]
        return OperatorSample(self.t_s, poses, self.left_foot_force_n, self.right_foot_force_n)


# --------------------------------------------------------------------------- quaternions


def quat_multiply(a: ArrayLike, b: ArrayLike) -> Vec:
    """Hamilton product ``a ⊗ b`` of (x, y, z, w) quaternions (broadcasts over leading axes)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def quat_from_rpy(roll_rad: float, pitch_rad: float, yaw_rad: float) -> Vec:
    """Unit quaternion of ``Rz(yaw) Ry(pitch) Rx(roll)`` (world-fixed x, then y, then z)."""
    cr, sr = np.cos(0.5 * roll_rad), np.sin(0.5 * roll_rad)
    cp, sp = np.cos(0.5 * pitch_rad), np.sin(0.5 * pitch_rad)
    cy, sy = np.cos(0.5 * yaw_rad), np.sin(0.5 * yaw_rad)
    return np.array(
        [
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy,
        ]
    )


def rotation_from_rpy(roll_rad: float, pitch_rad: float, yaw_rad: float) -> Vec:
    """3×3 matrix ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    cr, sr = np.cos(roll_rad), np.sin(roll_rad)
    cp, sp = np.cos(pitch_rad), np.sin(pitch_rad)
    cy, sy = np.cos(yaw_rad), np.sin(yaw_rad)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def yaw_from_quat(q: ArrayLike) -> float:
    """Heading (rad): the yaw of the rotated x axis projected on the floor."""
    x, y, z, w = (float(v) for v in np.asarray(q))
    return float(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


def quat_slerp(a: ArrayLike, b: ArrayLike, ratio: float) -> Vec:
    """Spherical interpolation from ``a`` (ratio 0) to ``b`` (ratio 1), rows of (…, 4).

    Takes the short way (``b`` is negated where ``a·b < 0``); nearly equal
    quaternions are interpolated linearly and renormalised.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.array(b, dtype=np.float64)
    dot = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(dot < 0.0, -b, b)
    dot = np.clip(np.abs(dot), 0.0, 1.0)
    theta = np.arccos(dot)
    sin_theta = np.sin(theta)
    small = sin_theta < 1e-6
    safe = np.where(small, 1.0, sin_theta)
    wa = np.where(small, 1.0 - ratio, np.sin((1.0 - ratio) * theta) / safe)
    wb = np.where(small, ratio, np.sin(ratio * theta) / safe)
    out = wa * a + wb * b
    return out / np.linalg.norm(out, axis=-1, keepdims=True)
