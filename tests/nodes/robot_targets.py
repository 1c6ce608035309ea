"""Whole-body targets at the robot's initial posture, for node tests."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from tablis_teleop.core import types as ct
from tablis_teleop.core.kinematics.robot_model import load_robot
from tablis_teleop.core.kinematics.whole_body_ik import targets_from_posture

ROBOT = load_robot("talos")


def pose_of(frame_target) -> ct.Pose:
    """Core Pose of an IK FrameTarget."""
    quat = pin.Quaternion(frame_target.rotation)
    return ct.Pose.of(frame_target.position_m, [quat.x, quat.y, quat.z, quat.w])


def initial_targets(
    stamp_ns: int, seq: int = 0, com_shift_m=(0.0, 0.0, 0.0)
) -> ct.WholeBodyTargets:
    """Targets the initial posture satisfies, optionally with the COM shifted."""
    t = targets_from_posture(ROBOT, ROBOT.q_initial)
    head = (
        ct.Pose.of(np.zeros(3), pose_of(t.head).quaternion_xyzw) if t.head else ct.Pose.identity()
    )
    base = pose_of(t.base) if t.base else ct.Pose.identity()
    return ct.WholeBodyTargets(
        stamp_ns=stamp_ns, seq=seq,
        com=ct.Pose.of(t.com_position_m + np.asarray(com_shift_m), base.quaternion_xyzw),
        head=head, left_hand=pose_of(t.left_hand), right_hand=pose_of(t.right_hand),
        left_foot=pose_of(t.left_foot), right_foot=pose_of(t.right_foot),
        left_foot_force_n=450.0, right_foot_force_n=450.0,
    )  # fmt: skip
