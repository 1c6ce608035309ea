"""slave_stabilizer: the robot's own balance controller (hrpsys Stabilizer's role, thesis 3.6.2).

Topics:
    in   /slave/sensors               SlaveSensors, from humanoid_sim: the cycle's trigger
    in   /slave/whole_body_command    WholeBodyCommand, from ik_smoother
    in   /slave/floor_heights         FloorHeights (with ``use_floor_heights``): the floor
                                      under each sole, so a sole on a detected step is a
                                      support foot; without it both feet stand on the level
                                      of the lower commanded sole
    in   /teleop/mode                 TeleopMode (reliable, transient local), from teleop_mode:
                                      while its state is ESTOP the robot holds
    out  /slave/joint_command         WholeBodyCommand: final joint positions (+ velocities),
                                      stamped with the sensor sample's time t
    out  /slave/stabilizer_state      StabilizerState: ZMP / DCM errors, compliance offsets,
                                      mode, compute time, counters
    (+ the delay prober's /delay/probe/slave/{out,back}: an embedded ProbeReflector)

Rate: one cycle per sensor sample (500 Hz from the sim), the cycle of
:class:`~tablis_teleop.core.stages.stabilizer.StabilizerStage`. Lockstep
(``use_sim_time``): the cycle of sensors(t) runs once the whole-body command
stamped t (and the floor heights of t, with ``use_floor_heights``) are here
— never with an older one (:mod:`tablis_teleop.nodes.lockstep`; the deadlock
guard ends the run if one does not come; ``StabilizerState.command_misses``
stays 0). Realtime: every cycle runs at once with the newest command.

Parameters: robot, control_period_s, use_floor_heights, lockstep.deadlock_guard_s,
the stabilizer gains (:class:`~tablis_teleop.core.stabilizer.stabilizer.StabilizerConfig`,
``stabilizer.*``) and the command guard (``guard.*``: command_timeout_s,
joint_limit_tolerance_rad, hold_speed_fraction, resume_time_s).

Emergency stop: from the first cycle after a /teleop/mode with state ESTOP
arrives, the guard moves the robot to its safe double-support posture and
holds it (StabilizerState mode HOLDING, a warning in the log; the guard
counts it in ``estop_holds``, not as a stale hold); the commands keep being
validated. When a later
mode leaves ESTOP (an explicit HOLD or IDLE request: teleop_mode's rule) the
robot resumes with the guard's blend.

Bad input: whole-body commands with non-finite values, wrong sizes, unknown
or missing joint names, out-of-limit joints or stale/out-of-order stamps are
rejected (counted, throttled warning) and the last valid one is held; a
command older than ``guard.command_timeout_s`` (sim time in lockstep) makes
the robot move to and hold a safe double-support posture, and motion
resumes smoothly when commands return. Sensor samples without the robot's
joints are rejected the same way and the last joint command is repeated
with the new stamp. Floor heights that are not finite or more than 1 m from
0 are rejected (counted, throttled warning) and the last valid ones kept. A
robot YAML that does not load ends the process with exit code 2 naming the
file and key.
"""

from __future__ import annotations

import gc
import time
from dataclasses import dataclass, field, replace

from rclpy.node import Node
from tablis_interfaces.msg import (
    FloorHeights,
    SlaveSensors,
    StabilizerState,
    TeleopMode,
    WholeBodyCommand,
)

from tablis_teleop.conversions import append_stage, ns_from_time, time_from_ns, trace_to_msg
from tablis_teleop.core.config import param
from tablis_teleop.core.kinematics.robot_model import DEFAULT_ROBOT, load_robot
from tablis_teleop.core.lockstep import Cycle, Exact, Inbox, Latest
from tablis_teleop.core.stabilizer.command_guard import CommandGuardConfig
from tablis_teleop.core.stabilizer.stabilizer import StabilizerConfig
from tablis_teleop.core.stages.stabilizer import StabilizerStage
from tablis_teleop.nodes.base import RejectionCounter, run_node, wall_ns
from tablis_teleop.nodes.lockstep import (
    LockstepConfig,
    LockstepPump,
    is_lockstep,
    release_sim_clock,
    stream_qos,
)
from tablis_teleop.nodes.messaging import publisher, subscribe
from tablis_teleop.nodes.params import declare_params
from tablis_teleop.nodes.probe_reflector import ProbeReflector
from tablis_teleop.nodes.teleop_mode import MODE_QOS, MODE_TOPIC
from tablis_teleop.topics import (
    SLAVE_FLOOR_HEIGHTS,
    SLAVE_JOINT_COMMAND,
    SLAVE_SENSORS,
    SLAVE_STABILIZER_STATE,
    SLAVE_WHOLE_BODY_COMMAND,
)
from tablis_teleop.wire import from_msg, to_msg

SENSORS_TOPIC = SLAVE_SENSORS
WHOLE_BODY_TOPIC = SLAVE_WHOLE_BODY_COMMAND
JOINT_COMMAND_TOPIC = SLAVE_JOINT_COMMAND
STATE_TOPIC = SLAVE_STABILIZER_STATE
FLOOR_TOPIC = SLAVE_FLOOR_HEIGHTS


@dataclass(frozen=True)
class SlaveStabilizerConfig:
    """Parameters of the slave_stabilizer node."""

    robot: str = param(DEFAULT_ROBOT, "robot YAML: config/robots/<name>.yaml or a path")
    control_period_s: float = param(0.002, "sensor period (s)", lo=0.0005, hi=0.05)
    use_floor_heights: bool = param(False, "take /slave/floor_heights of each cycle")
    stabilizer: StabilizerConfig = field(default_factory=StabilizerConfig)
    guard: CommandGuardConfig = field(default_factory=CommandGuardConfig)
    lockstep: LockstepConfig = field(default_factory=LockstepConfig)


CONFIG = SlaveStabilizerConfig


class SlaveStabilizerNode(Node):
    """See module docstring."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("slave_stabilizer", **kwargs)
        self.config = declare_params(self, SlaveStabilizerConfig).config
        c = self.config
        self.robot = load_robot(c.robot)
        period_ns = round(c.control_period_s * 1e9)
        self.stage = StabilizerStage(self.robot, period_ns, c.stabilizer, c.guard)
        self.rejections = RejectionCounter(self, "whole-body command")
        self.sensor_rejections = RejectionCounter(self, "sensor sample")
        self.floor_rejections = RejectionCounter(self, "floor heights")
        self.lockstep = is_lockstep(self)
        release_sim_clock(self)  # stamps come from the inputs
        self.command_misses = 0  # realtime: cycles run without the command of their stamp
        other = Exact(period_ns) if self.lockstep else Latest()
        rules = {"sensors": other, "command": other}
        if c.use_floor_heights:
            rules["floors"] = other
        self.inbox = Inbox("sensors", rules)
        topics = {"sensors": SENSORS_TOPIC, "command": WHOLE_BODY_TOPIC, "floors": FLOOR_TOPIC}
        guard_s = c.lockstep.deadlock_guard_s if self.lockstep else None
        self.pump = LockstepPump(self, self.inbox, self._run, guard_s, topics)
        self._received_ns = {"sensors": 0, "command": 0}
        self._last_output: WholeBodyCommand | None = None
        self._last_state: StabilizerState | None = None
        qos = stream_qos(self)
        self._cmd_pub = publisher(self, WholeBodyCommand, JOINT_COMMAND_TOPIC, qos)
        self._state_pub = publisher(self, StabilizerState, STATE_TOPIC, qos)
        subscribe(self, SlaveSensors, SENSORS_TOPIC, self._on_sensors, qos)
        subscribe(self, WholeBodyCommand, WHOLE_BODY_TOPIC, self._on_command, qos)
        if c.use_floor_heights:
            subscribe(self, FloorHeights, FLOOR_TOPIC, self._on_floor, qos)
        self.estop = False
        subscribe(self, TeleopMode, MODE_TOPIC, self._on_mode, MODE_QOS)
        self.reflector = ProbeReflector(self, "slave", period_ns)
        # The heap built so far (models, IK buffers) never changes: keep it out of the
        # collector's way so a collection does not land in a control cycle.
        gc.collect()
        gc.freeze()
        self.get_logger().info(
            f"robot {self.robot.config.name}, {'lockstep' if self.lockstep else 'realtime'}, "
            f"stabilizer {'on' if c.stabilizer.enabled else 'off (pass-through)'}"
        )

    @property
    def cycles(self) -> int:
        """Cycles run so far."""
        return self.stage.cycles

    def _on_mode(self, msg: TeleopMode) -> None:
        estop = msg.state == TeleopMode.ESTOP
        if estop != self.estop:
            held = "holding the safe posture" if estop else "released, resuming"
            self.get_logger().warning(f"emergency stop {held} (mode {msg.state})")
        self.estop = estop

    def _on_command(self, msg: WholeBodyCommand) -> None:
        self._received_ns["command"] = wall_ns()
        self.pump.put("command", ns_from_time(msg.header.stamp), from_msg(msg))

    def _on_floor(self, msg: FloorHeights) -> None:
        floors = (float(msg.left_floor_height_m), float(msg.right_floor_height_m))
        self.pump.put("floors", ns_from_time(msg.header.stamp), floors)

    def _on_sensors(self, msg: SlaveSensors) -> None:
        self._received_ns["sensors"] = wall_ns()
        self.pump.put("sensors", ns_from_time(msg.header.stamp), from_msg(msg))

    def _run(self, cycle: Cycle) -> None:
        if cycle.repeat:
            if self._last_output is not None:
                self._cmd_pub.publish(self._last_output)  # the sim offers t again
            return
        sensors, command = cycle.inputs["sensors"], cycle.inputs["command"]
        floors = cycle.inputs.get("floors")
        if command is None or command.stamp_ns != sensors.stamp_ns:
            self.command_misses += 1  # realtime only: lockstep waits for the command of t
        start = time.perf_counter()
        out = self.stage.cycle(sensors, command, floors, self.estop)
        compute_s = time.perf_counter() - start
        for counter, rejection in ((self.rejections, out.command_rejection),
                                   (self.floor_rejections, out.floor_rejection),
                                   (self.sensor_rejections, out.sensor_rejection)):  # fmt: skip
            if rejection is not None:
                counter.reject(rejection)
        if out.command is None:
            return
        received_ns = self._received_ns["sensors"]
        if out.command_fresh:
            # The stage starts when the last of its two inputs arrived, so the
            # IK -> stabilizer hop reads the command's transport time.
            received_ns = max(received_ns, self._received_ns["command"])
        trace = append_stage(out.command.trace, self.get_name(), received_ns, wall_ns(),
                             sensors.stamp_ns)  # fmt: skip
        self._last_output = to_msg(replace(out.command, trace=trace))
        self._cmd_pub.publish(self._last_output)
        if out.result is None:
            # Held cycle: lockstep consumers (the assist) still get a state of t.
            if self._last_state is not None:
                held = self._last_state
                held.header.stamp = time_from_ns(sensors.stamp_ns)
                held.zmp_measured_valid = False
                held.trace = trace_to_msg(trace)
                self._state_pub.publish(held)
            return
        state = replace(
            out.result.state,
            compute_time_s=compute_s,
            rejected_commands=self.stage.command_rejections,
            command_misses=self.command_misses,
            stale_holds=self.stage.guard.stale_holds,
            trace=trace,
        )
        self._last_state = to_msg(state)
        self._state_pub.publish(self._last_state)


def main(args: list[str] | None = None) -> int:
    """Process entry point."""
    return run_node(SlaveStabilizerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
