"""The stabilizer stage: sensors of t + whole-body command of t -> joint command of t.

The robot's own balance controller (hrpsys Stabilizer's role, thesis 3.6.2):
the command guard validates the IK/smoother's command of the cycle (a bad one
is rejected and the last valid one held; one older than the guard's timeout
makes the robot hold a safe double-support posture), then the stabilizer
corrects it from the sensor sample. ``floors``: the floor under each sole
when the graph detects it (a sole on a detected step is a support foot).
Sensors the stabilizer cannot use repeat the last joint command with the new
stamp, so the sim always gets the command of its step. In the emergency stop
the guard holds the safe posture whatever the command. Floor heights that are
not finite or more than ``FLOOR_LIMIT_M`` from 0 are rejected (counted) and
the last valid ones kept.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.kinematics.robot_model import RobotModel
from tablis_teleop.core.lockstep import cycle_dt_s
from tablis_teleop.core.stabilizer.command_guard import CommandGuard, CommandGuardConfig
from tablis_teleop.core.stabilizer.stabilizer import Stabilizer, StabilizerConfig, StabilizerOutput
from tablis_teleop.core.stabilizer.types import SlaveSensors
from tablis_teleop.core.types import Pose, WholeBodyCommand

FLOOR_LIMIT_M = 1.0  # a floor further from the start level is a broken estimate


@dataclass(frozen=True)
class StabilizerStageOutput:
    """One cycle: the joint command for the sim (None before any), the stabilizer result."""

    command: WholeBodyCommand | None
    result: StabilizerOutput | None  # None when held
    command_fresh: bool = False  # the command followed is the one stamped t
    command_rejection: InputRejected | None = None
    floor_rejection: InputRejected | None = None
    sensor_rejection: InputRejected | None = None


class StabilizerStage:
    """Guard + :class:`Stabilizer` run once per sensor sample (module doc)."""

    def __init__(
        self,
        robot: RobotModel,
        period_ns: int,
        stabilizer: StabilizerConfig | None = None,
        guard: CommandGuardConfig | None = None,
    ) -> None:
        self.robot = robot
        self.guard = CommandGuard(robot, guard)
        self.stabilizer = Stabilizer(robot, stabilizer)
        self.period_ns = period_ns
        self.last_ns: int | None = None
        self.last_command: WholeBodyCommand | None = None
        self.cycles = 0
        self.command_rejections = 0
        self.sensor_rejections = 0
        self.floor_rejections = 0
        self.floors_m: tuple[float, float] | None = None  # the last valid (left, right)

    def accept(self, command: WholeBodyCommand) -> InputRejected | None:
        """Hand a whole-body command to the guard; the rejection, if any.

        The command the guard already holds (same stamp: a realtime cycle that
        got no newer one) is not a new input and not a rejection.
        """
        latest = self.guard.latest
        if latest is not None and command.stamp_ns == latest.stamp_ns:
            return None
        try:
            self.guard.accept(command)
        except InputRejected as exc:
            self.command_rejections += 1
            return exc
        return None

    def accept_floors(self, floors: tuple[float, float]) -> InputRejected | None:
        """Take (left, right) floor heights; a bad pair is rejected, the last kept."""
        names = ("left_floor_height_m", "right_floor_height_m")
        for name, value in zip(names, floors, strict=True):
            if not (math.isfinite(value) and abs(value) <= FLOOR_LIMIT_M):
                self.floor_rejections += 1
                return InputRejected(name, value, f"not finite or beyond ±{FLOOR_LIMIT_M} m")
        self.floors_m = (float(floors[0]), float(floors[1]))
        return None

    def cycle(
        self,
        sensors: SlaveSensors,
        command: WholeBodyCommand | None = None,
        floors: tuple[float, float] | None = None,
        estop: bool = False,
    ) -> StabilizerStageOutput:
        """Run the cycle of ``sensors`` (stamped t), with the command of t when given.

        ``estop``: the teleoperation mode is ESTOP: the guard holds the safe
        double-support posture (commands are still validated and kept).
        """
        t_ns = sensors.stamp_ns
        command_rejection = self.accept(command) if command is not None else None
        floor_rejection = self.accept_floors(floors) if floors is not None else None
        dt_s = cycle_dt_s(t_ns, self.last_ns, self.period_ns)
        self.last_ns = t_ns
        contacts = (sensors.left_foot.in_contact, sensors.right_foot.in_contact)
        effective = self.guard.effective(t_ns, dt_s, contacts, estop)
        try:
            out = self.stabilizer.step(sensors, effective, dt_s, self.floors_m)
        except InputRejected as exc:
            self.sensor_rejections += 1
            held = None
            if self.last_command is not None:
                held = replace(self.last_command, stamp_ns=t_ns)
                self.last_command = held
            return StabilizerStageOutput(held, None, False, command_rejection, floor_rejection, exc)
        self.cycles += 1
        source = effective.source
        joint_command = WholeBodyCommand(
            stamp_ns=t_ns,
            seq=self.cycles,
            joint_names=self.robot.joint_names,
            positions_rad=out.positions_rad,
            velocities_radps=out.velocities_radps,
            base_pose=Pose.of(out.q[:3], out.q[3:7]),
            com_ref_m=effective.com_ref_m,
            zmp_ref_m=out.state.zmp_desired_m,
            trace=source.trace if source is not None else (),
        )
        self.last_command = joint_command
        fresh = source is not None and source.stamp_ns == t_ns
        return StabilizerStageOutput(joint_command, out, fresh, command_rejection, floor_rejection)
