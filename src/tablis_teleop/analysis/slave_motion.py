"""Where the slave's end effectors actually were: forward kinematics of a recording.

The slave simulation reports joint encoders (``/slave/sensors``) and, for
evaluation only, the true base pose (``/slave/ground_truth``); together with
the robot model they give the world pose of every end-effector frame and the
COM at each sensor sample, to compare with what the operator asked.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from tablis_teleop.core.kinematics.robot_model import FRAME_KEYS, RobotModel


@dataclass(frozen=True)
class SlaveMotion:
    """Time series (s since the first sample) of the slave's frames (world, m)."""

    t_s: np.ndarray
    frames_m: dict[str, np.ndarray]  # frame key -> (N, 3)
    com_m: np.ndarray  # (N, 3)


def slave_motion(robot: RobotModel, t_s: np.ndarray, base_poses: np.ndarray,
                 joint_names: list[str], joint_positions: np.ndarray) -> SlaveMotion:  # fmt: skip
    """FK of each sample: ``base_poses`` (N, 7: xyz + quaternion xyzw), joints (N, J)."""
    index = {name: i for i, name in enumerate(joint_names)}
    columns = [index[name] for name in robot.joint_names]
    data = robot.model.createData()
    frames = {key: np.empty((len(t_s), 3)) for key in FRAME_KEYS}
    com = np.empty((len(t_s), 3))
    q = np.array(robot.q_initial, dtype=float)
    for k in range(len(t_s)):
        q[:7] = base_poses[k]
        q[7:] = joint_positions[k, columns]
        com[k] = pin.centerOfMass(robot.model, data, q, False)
        pin.updateFramePlacements(robot.model, data)
        for key in FRAME_KEYS:
            frames[key][k] = data.oMf[robot.frame_ids[key]].translation
    return SlaveMotion(np.asarray(t_s), frames, com)
