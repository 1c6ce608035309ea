"""scripted_command: a scripted whole-body command, standing in for the upstream chain.

Run: ``python -m sim.nodes.scripted_command``.

Until operator_tracker → balance_assist → ik_smoother drive the slave, this
node holds the robot's standing posture (or sways its COM, or takes one
step: :mod:`sim.motions`) through the same IK + smoother + ZMP-reference
stage as ik_smoother (:class:`~tablis_teleop.core.stages.ik.IkStage`).

Topics:
    in   /slave/sensors               SlaveSensors: each sample's stamp t triggers one cycle
    out  /slave/whole_body_command    WholeBodyCommand stamped t (what the stabilizer waits for)

Parameters: robot, motion.* (:class:`sim.motions.MotionConfig`: name stand | sway | step and
the motion's sizes), control_period_s.

Bad input: a sensor sample not newer than the previous one is ignored; the
motion starts at the first sample's time.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from rclpy.node import Node
from tablis_interfaces.msg import SlaveSensors, WholeBodyCommand

from sim.motions import MotionConfig, make_motion
from tablis_teleop.conversions import append_stage, ns_from_time, to_msg
from tablis_teleop.core.config import param
from tablis_teleop.core.kinematics.robot_model import DEFAULT_ROBOT, load_robot
from tablis_teleop.core.kinematics.whole_body_ik import targets_from_posture
from tablis_teleop.core.stages.ik import IkStage
from tablis_teleop.nodes.base import run_node, wall_ns
from tablis_teleop.nodes.lockstep import stream_qos
from tablis_teleop.nodes.params import declare_params
from tablis_teleop.topics import SLAVE_SENSORS, SLAVE_WHOLE_BODY_COMMAND


@dataclass(frozen=True)
class ScriptedCommandConfig:
    """Parameters of scripted_command."""

    robot: str = param(DEFAULT_ROBOT, "robot YAML: config/robots/<name>.yaml or a path")
    control_period_s: float = param(0.002, "nominal control period (s)", lo=0.0005, hi=0.05)
    motion: MotionConfig = field(default_factory=MotionConfig)


CONFIG = ScriptedCommandConfig


class ScriptedCommandNode(Node):
    """See module docstring."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("scripted_command", **kwargs)
        self.config = declare_params(self, ScriptedCommandConfig).config
        self.robot = load_robot(self.config.robot)
        self.stage = IkStage(self.robot, round(self.config.control_period_s * 1e9))
        self.motion = make_motion(self.config.motion)
        self.initial = targets_from_posture(self.robot, self.robot.q_initial)
        self._first_ns: int | None = None
        self._last_ns: int | None = None
        qos = stream_qos(self)
        self._pub = self.create_publisher(WholeBodyCommand, SLAVE_WHOLE_BODY_COMMAND, qos)
        self.create_subscription(SlaveSensors, SLAVE_SENSORS, self._on_sensors, qos)
        self.get_logger().info(f"motion {self.config.motion.name!r} on {self.robot.config.name}")

    def _on_sensors(self, msg: SlaveSensors) -> None:
        received_ns = wall_ns()
        stamp_ns = ns_from_time(msg.header.stamp)
        if self._last_ns is not None and stamp_ns <= self._last_ns:
            return
        if self._first_ns is None:
            self._first_ns = stamp_ns
        self._last_ns = stamp_ns
        targets = self.motion((stamp_ns - self._first_ns) / 1e9, self.initial)
        command = self.stage.cycle_ik(stamp_ns, targets).command
        if command is None:
            return
        trace = append_stage((), self.get_name(), received_ns, wall_ns(), stamp_ns)
        self._pub.publish(to_msg(replace(command, trace=trace)))


def main(args: list[str] | None = None) -> int:
    """Process entry point."""
    return run_node(ScriptedCommandNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
