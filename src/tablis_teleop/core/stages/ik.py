"""The IK/smoother stage: assisted targets of t -> whole-body command of t (flow steps 5-8).

One cycle per assisted-targets sample: validation, the dual-arm coupling
(thesis 6.4; a rigid hand pair while the mode is on), the whole-body IK, the
spline smoother and the COM/ZMP reference. A rejected sample repeats the
last command with the new stamp and zero velocities (nothing before the
first good one), so the stabilizer always gets the command of its cycle.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.kinematics.dual_arm import DualArmConfig, DualArmCoupler
from tablis_teleop.core.kinematics.pipeline import (
    IkSmootherPipeline,
    PipelineConfig,
    PipelineOutput,
)
from tablis_teleop.core.kinematics.robot_model import RobotModel
from tablis_teleop.core.kinematics.whole_body_ik import (
    IkTargets,
    ik_targets_from_whole_body_targets,
)
from tablis_teleop.core.lockstep import cycle_dt_s
from tablis_teleop.core.types import WholeBodyCommand, WholeBodyTargets


@dataclass(frozen=True)
class IkOutput:
    """One cycle: the command (None before any good input), the pipeline result, rejection."""

    command: WholeBodyCommand | None
    pipeline: PipelineOutput | None  # None when held
    rejection: InputRejected | None = None


class IkStage:
    """:class:`IkSmootherPipeline` run once per control period (module doc)."""

    def __init__(
        self,
        robot: RobotModel,
        period_ns: int,
        config: PipelineConfig | None = None,
        max_dt_periods: float = 5.0,
        floor_height_m: float = 0.0,
        dual_arm: DualArmConfig | None = None,
    ) -> None:
        self.robot = robot
        self.pipeline = IkSmootherPipeline(robot, config)
        self.dual_arm = DualArmCoupler(dual_arm or DualArmConfig())
        self.period_ns = period_ns
        self.max_dt_periods = max_dt_periods
        self.floor_height_m = floor_height_m
        self.last_ns: int | None = None
        self.last_command: WholeBodyCommand | None = None
        self.seq = 0
        self.rejected = 0

    def cycle(self, t_ns: int, targets: WholeBodyTargets, dual_arm: bool = False) -> IkOutput:
        """Run the cycle at ``t_ns`` on ``targets`` (stamped t)."""
        try:
            ik_targets = ik_targets_from_whole_body_targets(targets.validated())
        except InputRejected as exc:
            self.last_ns = t_ns
            return self._hold(t_ns, targets.trace, exc)
        return self.cycle_ik(t_ns, ik_targets, dual_arm, targets.trace)

    def cycle_ik(
        self, t_ns: int, targets: IkTargets, dual_arm: bool = False, trace: tuple = ()
    ) -> IkOutput:
        """The cycle at ``t_ns`` on IK targets (scripted motions of the one-process loops)."""
        dt_s = cycle_dt_s(t_ns, self.last_ns, self.period_ns, self.max_dt_periods)
        self.last_ns = t_ns
        try:
            targets = self.dual_arm.apply(targets, dual_arm, dt_s)
            out = self.pipeline.step(targets, dt_s, self.floor_height_m)
        except InputRejected as exc:
            return self._hold(t_ns, trace, exc)
        self.seq += 1
        command = out.command(self.robot.joint_names, t_ns, self.seq, trace)
        self.last_command = command
        return IkOutput(command, out)

    def _hold(self, t_ns: int, trace: tuple, exc: InputRejected) -> IkOutput:
        self.rejected += 1
        held = None
        if self.last_command is not None:
            last = self.last_command
            self.seq += 1
            zero = 0.0 * last.velocities_radps
            held = replace(last, stamp_ns=t_ns, seq=self.seq, trace=trace, velocities_radps=zero)
            self.last_command = held
        return IkOutput(held, None, exc)
