"""Sole heights from what the robot itself measures: joint encoders, pelvis IMU, foot forces.

No ground truth: the base position is not measured. Forward kinematics of
the joint angles with the base at the origin and the base orientation
``R_imu`` from the IMU gives each sole's pose in world-aligned axes relative
to the base; ``p_i`` is the height of its lowest sole-polygon corner (robot
YAML ``sole_polygons_m``), the point a rigid floor touches first when the
sole is tilted (landing on the heel, a stance foot rolling on an edge), and
the sole frame origin when it is level. The base height in the world follows
from the feet that stand on a floor whose height ``h_k`` is already known
(the stance feet), weighted by their normal force ``F_k``::

    z_base = Σ_k F_k (h_k − p_k,z) / Σ_k F_k,     z_sole,i = z_base + p_i,z

With no stance foot known (both feet in the air) the last ``z_base`` is
held. At start both feet are assumed on their (default) floors.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.kinematics.robot_model import FEET, RobotModel, Vec
from tablis_teleop.core.types import QUATERNION_NORM_TOLERANCE


class SoleHeightEstimator:
    """World z of both sole frames (left, right) from encoders, IMU and stance feet."""

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        self._data = robot.model.createData()
        self._foot_ids = [robot.frame_ids[name] for name in FEET]
        # Sole polygon corners in the sole frames, (N, 3) with z = 0.
        self._corners = [
            np.column_stack(
                [robot.sole_polygons_m[name], np.zeros(len(robot.sole_polygons_m[name]))]
            )
            for name in FEET
        ]
        self._order_cache: tuple[tuple[str, ...], np.ndarray] | None = None
        self.reset()

    def reset(self) -> None:
        """Forget the base height (the next call anchors on both feet)."""
        self.base_z_m: float | None = None

    def _order(self, joint_names: tuple[str, ...]) -> np.ndarray:
        if self._order_cache is not None and self._order_cache[0] == joint_names:
            return self._order_cache[1]
        index = {name: i for i, name in enumerate(joint_names)}
        missing = [name for name in self.robot.joint_names if name not in index]
        if missing:
            raise InputRejected("joint_names", missing[:5], "robot joints not measured")
        order = np.array([index[name] for name in self.robot.joint_names], dtype=np.int64)
        self._order_cache = (joint_names, order)
        return order

    def relative_sole_z(
        self, joint_names: tuple[str, ...], positions_rad: Vec, imu_orientation_xyzw: Vec
    ) -> Vec:
        """``p_left,z`` and ``p_right,z``: lowest sole corner relative to the base, world axes (m).

        Raises:
            InputRejected: missing joints, non-finite angles, a non-unit quaternion.

        """
        positions = np.asarray(positions_rad, dtype=float)
        if positions.shape != (len(joint_names),):
            raise InputRejected("positions_rad", positions.shape, "one per joint name expected")
        q_joint = positions[self._order(tuple(joint_names))]
        if not np.all(np.isfinite(q_joint)):
            raise InputRejected("positions_rad", q_joint[~np.isfinite(q_joint)][:3], "non-finite")
        quat = np.asarray(imu_orientation_xyzw, dtype=float)
        norm = float(np.linalg.norm(quat)) if np.all(np.isfinite(quat)) else float("nan")
        if not abs(norm - 1.0) <= QUATERNION_NORM_TOLERANCE:
            raise InputRejected("imu_orientation_xyzw", quat.tolist(), f"norm {norm}")
        q = np.concatenate([np.zeros(3), quat / norm, q_joint])
        pin.framesForwardKinematics(self.robot.model, self._data, q)
        lowest = []
        for fid, corners in zip(self._foot_ids, self._corners, strict=True):
            sole = self._data.oMf[fid]
            lowest.append(float(np.min(corners @ sole.rotation[2] + sole.translation[2])))
        return np.array(lowest)

    def sole_z(self, relative_z_m: Vec, floor_height_m: Vec, stance_weight: Vec) -> Vec:
        """World z of both soles given ``relative_sole_z`` and the stance feet (module docstring).

        Args:
            relative_z_m: (2,) from :meth:`relative_sole_z`.
            floor_height_m: (2,) known floor height under each foot (m).
            stance_weight: (2,) >= 0, e.g. the normal force of feet standing on a
                known floor, 0 for the others.

        """
        rel = np.asarray(relative_z_m, dtype=float)
        weight = np.asarray(stance_weight, dtype=float)
        total = float(weight.sum())
        if total > 0.0:
            self.base_z_m = float(weight @ (np.asarray(floor_height_m, dtype=float) - rel) / total)
        elif self.base_z_m is None:
            self.base_z_m = float(np.mean(np.asarray(floor_height_m, dtype=float) - rel))
        return self.base_z_m + rel
