r"""Operator → robot retargeting of whole-body targets (thesis 3.6, [impl] defaults).

The operator's trackers (hands, feet, waist = COM, head) are sent as
displacements from the operator's pose at synchronisation time, scaled by
the human→robot size ratio (default 0.96 ≈ JAXON waist 1.06 m / human
1.1 m) and applied to the robot's initial poses::

    p_robot = p_robot,0 + s (p_op − p_op,0)
    R_robot = (R_op R_op,0ᵀ) R_robot,0

Rotations are relative rotations in world axes: an operator who turns a hand
30° about the vertical turns the robot hand 30° about the vertical, whatever
the two hands' initial orientations. Operator and robot world frames are
assumed aligned (z up, x forward at synchronisation); rotate the operator
data beforehand otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tablis_teleop.core.config import require
from tablis_teleop.core.kinematics.robot_model import FRAME_KEYS
from tablis_teleop.core.kinematics.whole_body_ik import FrameTarget, IkTargets

Vec = NDArray[np.float64]


@dataclass(frozen=True)
class RetargetConfig:
    """Retargeting settings.

    Attributes:
        scale: human→robot displacement scale (thesis [impl]: 0.96).
        lateral_scale: scale of the world-y displacements instead (None: ``scale``),
            for a robot whose stance is not as wide as its size says (the G1).

    """

    scale: float = 0.96
    lateral_scale: float | None = None

    def __post_init__(self) -> None:
        require(self.scale > 0.0, type(self).__name__, "scale", self.scale, "must be > 0")
        if self.lateral_scale is not None:
            require(self.lateral_scale > 0.0, type(self).__name__, "lateral_scale",
                    self.lateral_scale, "must be > 0")  # fmt: skip


def retarget_position(
    position_m: Vec, operator_initial_m: Vec, robot_initial_m: Vec, scale: float
) -> Vec:
    """``p_robot,0 + scale (p_op − p_op,0)``."""
    return np.asarray(robot_initial_m) + scale * (
        np.asarray(position_m) - np.asarray(operator_initial_m)
    )


def retarget_rotation(rotation: Vec, operator_initial: Vec, robot_initial: Vec) -> Vec:
    """``(R_op R_op,0ᵀ) R_robot,0``: the operator's rotation since sync, applied in world axes."""
    return np.asarray(rotation) @ np.asarray(operator_initial).T @ np.asarray(robot_initial)


def _frame(
    current: FrameTarget | None,
    operator_initial: FrameTarget | None,
    robot_initial: FrameTarget | None,
    scale: float,
) -> FrameTarget | None:
    if current is None or operator_initial is None or robot_initial is None:
        return None
    position = None
    if (
        current.position_m is not None
        and operator_initial.position_m is not None
        and robot_initial.position_m is not None
    ):
        position = retarget_position(
            current.position_m, operator_initial.position_m, robot_initial.position_m, scale
        )
    rotation = retarget_rotation(
        current.rotation, operator_initial.rotation, robot_initial.rotation
    )
    return FrameTarget(position, rotation)


@dataclass(frozen=True, eq=False)
class Retargeter:
    """Maps operator targets to robot targets relative to both initial poses.

    Args:
        robot_initial: robot targets at synchronisation, e.g.
            ``targets_from_posture(robot, robot.q_initial)``.
        operator_initial: operator poses at synchronisation (world frame).
        config: settings.

    """

    robot_initial: IkTargets
    operator_initial: IkTargets
    config: RetargetConfig = RetargetConfig()

    def retarget(self, operator: IkTargets) -> IkTargets:
        """Robot targets for the operator poses ``operator``.

        A field that is ``None`` in ``operator`` or in either initial pose is
        ``None`` in the result (that constraint is off). The joint references
        pass through unchanged.

        Raises:
            InputRejected: unusable operator poses (non-finite, not rotations).

        """
        operator.validate()
        s = self.config.scale
        if self.config.lateral_scale is not None:
            s = np.array([s, self.config.lateral_scale, s])
        com = None
        if (
            operator.com_position_m is not None
            and self.operator_initial.com_position_m is not None
            and self.robot_initial.com_position_m is not None
        ):
            com = retarget_position(
                operator.com_position_m,
                self.operator_initial.com_position_m,
                self.robot_initial.com_position_m,
                s,
            )
        frames = {
            key: _frame(
                operator.frame(key),
                self.operator_initial.frame(key),
                self.robot_initial.frame(key),
                s,
            )
            for key in FRAME_KEYS
        }
        return IkTargets(
            com_position_m=com, joint_reference_rad=operator.joint_reference_rad, **frames
        )
