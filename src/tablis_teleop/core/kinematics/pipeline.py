"""One control cycle of the slave's kinematic chain (thesis flow steps 5-8).

``IkSmootherPipeline.step(targets, dt)``:

5. whole-body IK from the modified targets, warm-started from the previous
   cycle's IK posture (``config.ik.iterations_per_cycle`` LM steps);
6. cubic-spline interpolation from the current smoothed state toward that
   posture (common arrival time from the per-joint average speeds);
7. COM reference of the smoothed posture and ZMP reference from its
   two-frame backward difference (5 Hz low-passed acceleration).

Both the ``ik_smoother`` node and the one-process scenarios call this class,
so they run exactly the same code.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tablis_teleop.core.kinematics.robot_model import RobotModel
from tablis_teleop.core.kinematics.smoother import SmootherConfig, whole_body_smoother
from tablis_teleop.core.kinematics.whole_body_ik import IkConfig, IkResult, IkTargets, WholeBodyIK
from tablis_teleop.core.kinematics.zmp_reference import (
    ZmpReference,
    ZmpReferenceConfig,
    ZmpReferenceGenerator,
)
from tablis_teleop.core.types import Pose, StageStamp, WholeBodyCommand

Vec = np.ndarray


@dataclass(frozen=True)
class PipelineConfig:
    """Settings of the IK + smoother + ZMP-reference cycle."""

    ik: IkConfig = field(default_factory=IkConfig)
    smoother: SmootherConfig = field(default_factory=SmootherConfig)
    zmp: ZmpReferenceConfig = field(default_factory=ZmpReferenceConfig)


@dataclass(frozen=True)
class PipelineOutput:
    """One cycle's whole-body command.

    Attributes:
        q: smoothed configuration (nq): base position, base quaternion (x, y, z, w), joints.
        v: smoothed velocity (nv; base twist in the base frame, joint rad/s).
        reference: COM and ZMP references of ``q``.
        ik: the IK result this cycle (its ``q`` is the un-smoothed target posture).
        spline_duration_s: the smoother's common arrival time ``T``.

    """

    q: Vec
    v: Vec
    reference: ZmpReference
    ik: IkResult
    spline_duration_s: float

    def command(self, joint_names: tuple[str, ...], stamp_ns: int, seq: int,
                trace: tuple[StageStamp, ...] = ()) -> WholeBodyCommand:  # fmt: skip
        """The whole-body command ``ik_smoother`` publishes for this cycle."""
        q = self.q
        return WholeBodyCommand(
            stamp_ns=stamp_ns, seq=seq, joint_names=joint_names,
            positions_rad=q[7:], velocities_radps=self.v[6:], base_pose=Pose.of(q[:3], q[3:7]),
            com_ref_m=self.reference.com_position_m, zmp_ref_m=self.reference.zmp_position_m,
            trace=trace,
        )  # fmt: skip


class IkSmootherPipeline:
    """Stateful IK → smoother → COM/ZMP reference chain (see module docstring)."""

    def __init__(self, robot: RobotModel, config: PipelineConfig | None = None) -> None:
        self.robot = robot
        self.config = config or PipelineConfig()
        self.ik = WholeBodyIK(robot, self.config.ik)
        self.smoother = whole_body_smoother(robot, self.config.smoother)
        self.zmp = ZmpReferenceGenerator(robot, self.config.zmp)
        self.reset()

    def reset(self, q: Vec | None = None) -> None:
        """Start at rest in ``q`` (default: the robot's initial posture)."""
        q0 = np.array(self.robot.q_initial if q is None else q, dtype=float)
        self.q_ik = q0.copy()
        self.q = q0.copy()
        self.v = np.zeros(self.robot.nv)
        self.smoother.reset(q0)
        self.zmp.reset()

    def step(self, targets: IkTargets, dt: float, floor_height_m: float = 0.0) -> PipelineOutput:
        """Advance one control period of ``dt`` seconds toward ``targets``.

        Raises:
            InputRejected: unusable targets (the state is left unchanged).
            ValueError: ``dt <= 0``.

        """
        if not dt > 0.0:
            raise ValueError(f"dt must be > 0, got {dt}")
        ik = self.ik.solve(self.q_ik, targets)
        state = self.smoother.step(ik.q, dt)
        reference = self.zmp.step(state.q, dt, floor_height_m)
        self.q_ik = ik.q
        self.q = state.q
        self.v = state.qd_average
        return PipelineOutput(state.q, state.qd_average, reference, ik, state.duration_s)
