"""slave_stabilizer: the robot's own balance controller (hrpsys Stabilizer's role, thesis 3.6.2).

Topics:
    in   /slave/sensors               SlaveSensors (best effort), from humanoid_sim
    in   /slave/whole_body_command    WholeBodyCommand (best effort), from ik_smoother
    in   /slave/floor_heights         FloorHeights (optional, latest value): the floor under
                                      each sole, so a sole on a detected step is a support
                                      foot, not a swing foot; absent → the lower sole's level
    out  /slave/joint_command         WholeBodyCommand: final joint positions (+ velocities),
                                      stamped with the sensor sample's time t
    out  /slave/stabilizer_state      StabilizerState: ZMP / DCM errors, compliance offsets,
                                      mode, compute time, counters
    (+ the delay prober's /delay/probe/slave/{out,back}: an embedded ProbeReflector)

Rate: one cycle per sensor sample (500 Hz from the sim). Lockstep (``mode``
``lockstep``, use_sim_time): on sensors(t) the cycle waits up to
``command_wait_s`` (wall) for the whole-body command stamped t, then runs
with the newest one it has (counted as a miss); it does not wait before the
first command ever arrives. Realtime: every cycle runs at once with the
newest command. ``dt`` is the difference of sensor stamps, clamped to
[0.5, 5] control periods.

Parameters: robot, mode, control_period_s, command_wait_s, the stabilizer
gains (:class:`~tablis_teleop.core.stabilizer.stabilizer.StabilizerConfig`,
``stabilizer.*``) and the command guard (``guard.*``: command_timeout_s,
joint_limit_tolerance_rad, hold_speed_fraction, resume_time_s).

Bad input: whole-body commands with non-finite values, wrong sizes, unknown
or missing joint names, out-of-limit joints or stale/out-of-order stamps are
rejected (counted, throttled warning) and the last valid one is held; a
command older than ``guard.command_timeout_s`` (sim time in lockstep) makes
the robot move to and hold a safe double-support posture, and motion
resumes smoothly when commands return. Sensor samples without the robot's
joints are rejected the same way (no output that cycle). Floor heights that
are not finite or more than 1 m from 0 are rejected (counted, throttled
warning) and the last valid ones kept. A robot YAML that
does not load ends the process with exit code 2 naming the file and key.
"""

from __future__ import annotations

import gc
import math
import time
from dataclasses import dataclass, field, replace

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from tablis_interfaces.msg import FloorHeights, SlaveSensors, StabilizerState, WholeBodyCommand

from tablis_teleop.conversions import append_stage, from_msg, to_msg
from tablis_teleop.core import types as ct
from tablis_teleop.core.config import param
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.kinematics.robot_model import load_robot
from tablis_teleop.core.stabilizer.command_guard import CommandGuard, CommandGuardConfig
from tablis_teleop.core.stabilizer.stabilizer import Stabilizer, StabilizerConfig
from tablis_teleop.core.stabilizer.types import SlaveSensors as SensorsData
from tablis_teleop.nodes.base import (
    STREAM_QOS,
    RejectionCounter,
    clamped_dt_s,
    run_node,
    wall_ns,
)
from tablis_teleop.nodes.params import declare_params
from tablis_teleop.nodes.probe_reflector import ProbeReflector

SENSORS_TOPIC = "/slave/sensors"
WHOLE_BODY_TOPIC = "/slave/whole_body_command"
JOINT_COMMAND_TOPIC = "/slave/joint_command"
STATE_TOPIC = "/slave/stabilizer_state"
FLOOR_TOPIC = "/slave/floor_heights"
FLOOR_LIMIT_M = 1.0  # a floor further from the start level is a broken estimate


@dataclass(frozen=True)
class SlaveStabilizerConfig:
    """Parameters of the slave_stabilizer node."""

    robot: str = param("talos", "robot YAML: config/robots/<name>.yaml or a path")
    mode: str = param(
        "lockstep",
        "lockstep (wait for the command of t) or realtime",
        choices=("lockstep", "realtime"),
    )
    control_period_s: float = param(0.002, "nominal control period (s)", lo=0.0005, hi=0.05)
    command_wait_s: float = param(
        0.02, "lockstep: wall time to wait for the command of t (s)", lo=0.0, hi=1.0
    )
    stabilizer: StabilizerConfig = field(default_factory=StabilizerConfig)
    guard: CommandGuardConfig = field(default_factory=CommandGuardConfig)


CONFIG = SlaveStabilizerConfig


class SlaveStabilizerNode(Node):
    """See module docstring."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("slave_stabilizer", **kwargs)
        self.config = declare_params(self, SlaveStabilizerConfig).config
        c = self.config
        self.robot = load_robot(c.robot)
        self.guard = CommandGuard(self.robot, c.guard)
        self.stabilizer = Stabilizer(self.robot, c.stabilizer)
        self.rejections = RejectionCounter(self, "whole-body command")
        self.sensor_rejections = RejectionCounter(self, "sensor sample")
        self.floor_rejections = RejectionCounter(self, "floor heights")
        self._floors_m: tuple[float, float] | None = None  # (left, right)
        self.command_misses = 0
        self.cycles = 0
        self._pending: tuple[SensorsData, int] | None = None  # (sensors, received wall ns)
        self._command_received_ns = 0
        self._wait_deadline = 0.0
        self._last_stamp_ns: int | None = None
        self._last_output: WholeBodyCommand | None = None
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._cmd_pub = self.create_publisher(WholeBodyCommand, JOINT_COMMAND_TOPIC, STREAM_QOS)
        self._state_pub = self.create_publisher(StabilizerState, STATE_TOPIC, STREAM_QOS)
        self.create_subscription(SlaveSensors, SENSORS_TOPIC, self._on_sensors, STREAM_QOS)
        self.create_subscription(WholeBodyCommand, WHOLE_BODY_TOPIC, self._on_command, STREAM_QOS)
        self.create_subscription(FloorHeights, FLOOR_TOPIC, self._on_floor, STREAM_QOS)
        # Wall clock: in lockstep the sim time stands still while we wait.
        self.create_timer(0.002, self._on_wait_timer, clock=self._steady)
        self.reflector = ProbeReflector(self, "slave")
        # The heap built so far (models, IK buffers) never changes: keep it out of the
        # collector's way so a collection does not land in a control cycle.
        gc.collect()
        gc.freeze()
        self.get_logger().info(
            f"robot {self.robot.config.name}, {c.mode}, stabilizer "
            f"{'on' if c.stabilizer.enabled else 'off (pass-through)'}"
        )

    def _on_command(self, msg: WholeBodyCommand) -> None:
        self._command_received_ns = wall_ns()
        try:
            self.guard.accept(from_msg(msg))
        except InputRejected as exc:
            self.rejections.reject(exc)
            return
        pending = self._pending
        latest = self.guard.latest
        if pending is not None and latest is not None and latest.stamp_ns >= pending[0].stamp_ns:
            self._run(*pending, missed=False)

    def _on_floor(self, msg: FloorHeights) -> None:
        floors = (float(msg.left_floor_height_m), float(msg.right_floor_height_m))
        names = ("left_floor_height_m", "right_floor_height_m")
        for name, value in zip(names, floors, strict=True):
            if not (math.isfinite(value) and abs(value) <= FLOOR_LIMIT_M):
                self.floor_rejections.reject(
                    InputRejected(name, value, f"not finite or beyond ±{FLOOR_LIMIT_M} m")
                )
                return
        self._floors_m = floors

    def _on_sensors(self, msg: SlaveSensors) -> None:
        received_ns = wall_ns()
        sensors = from_msg(msg)
        if self._pending is not None:
            # A newer sample overtook the one we waited for: run that one late.
            self._run(*self._pending, missed=True)
        latest = self.guard.latest
        must_wait = (
            self.config.mode == "lockstep"
            and latest is not None
            and latest.stamp_ns < sensors.stamp_ns
        )
        if not must_wait:
            self._run(sensors, received_ns, missed=False)
            return
        self._pending = (sensors, received_ns)
        self._wait_deadline = time.monotonic() + self.config.command_wait_s

    def _on_wait_timer(self) -> None:
        if self._pending is not None and time.monotonic() >= self._wait_deadline:
            self._run(*self._pending, missed=True)

    def _run(self, sensors: SensorsData, received_ns: int, missed: bool) -> None:
        self._pending = None
        if self._last_stamp_ns is not None and sensors.stamp_ns <= self._last_stamp_ns:
            if sensors.stamp_ns == self._last_stamp_ns and self._last_output is not None:
                # The sim offers t again: our answer was lost (or it was not listening yet).
                self._cmd_pub.publish(self._last_output)
            return
        self.command_misses += int(missed)
        dt = clamped_dt_s(sensors.stamp_ns, self._last_stamp_ns, self.config.control_period_s)
        start = time.perf_counter()
        contacts = (sensors.left_foot.in_contact, sensors.right_foot.in_contact)
        effective = self.guard.effective(sensors.stamp_ns, dt, contacts)
        try:
            out = self.stabilizer.step(sensors, effective, dt, self._floors_m)
        except InputRejected as exc:
            self.sensor_rejections.reject(exc)
            return
        compute_s = time.perf_counter() - start
        self._last_stamp_ns = sensors.stamp_ns
        self.cycles += 1
        trace = effective.source.trace if effective.source is not None else ()
        if effective.source is not None and effective.source.stamp_ns == sensors.stamp_ns:
            # The stage starts when the last of its two inputs arrived, so the
            # IK -> stabilizer hop reads the command's transport time.
            received_ns = max(received_ns, self._command_received_ns)
        trace = append_stage(trace, self.get_name(), received_ns, wall_ns(), sensors.stamp_ns)
        command = ct.WholeBodyCommand(
            stamp_ns=sensors.stamp_ns,
            seq=self.cycles,
            joint_names=self.robot.joint_names,
            positions_rad=out.positions_rad,
            velocities_radps=out.velocities_radps,
            base_pose=ct.Pose.of(out.q[:3], out.q[3:7]),
            com_ref_m=effective.com_ref_m,
            zmp_ref_m=out.state.zmp_desired_m,
            trace=trace,
        )
        self._last_output = to_msg(command)
        self._cmd_pub.publish(self._last_output)
        state = replace(
            out.state,
            compute_time_s=compute_s,
            rejected_commands=self.rejections.count,
            command_misses=self.command_misses,
            stale_holds=self.guard.stale_holds,
            trace=trace,
        )
        self._state_pub.publish(to_msg(state))


def main(args: list[str] | None = None) -> int:
    """Process entry point."""
    return run_node(SlaveStabilizerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
