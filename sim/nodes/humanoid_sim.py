"""humanoid_sim: the slave humanoid in PyBullet (:class:`sim.world.HumanoidWorld`) as a node.

Run: ``python -m sim.nodes.humanoid_sim`` (orchestrator executable ``sim.nodes.humanoid_sim``).

Topics:
    out  /clock                  rosgraph_msgs/Clock: sim time t (lockstep only)
    out  /slave/sensors          SlaveSensors at t, every control period (2 ms)
    out  /slave/ground_truth     SlaveGroundTruth every ``ground_truth_period_s`` (evaluation only),
                                 from the first physics step on (t = 0 has no contact forces)
    out  /slave/limb_wrenches    LimbWrenches: the four wrenches of the sensor sample (same stamp
                                 and trace), every ``limb_wrenches_decimation``-th sample
                                 (default every control period); the force feedback to the master
    in   /slave/joint_command    WholeBodyCommand from slave_stabilizer (best effort)

Lockstep (``mode: lockstep``): the sim publishes /clock(t) and sensors(t) and
waits; when the joint command stamped t arrives it applies it and steps the
physics to t + control period (2 physics steps of 1 ms), then publishes
again. It never steps without the command of t: if that command has not come
within ``lockstep.deadlock_guard_s`` of wall time (after the first one), the
process stops with an error naming /slave/joint_command and t (exit 1;
:mod:`tablis_teleop.nodes.lockstep`). A command stamped otherwise is stale
(an earlier step's, ignored) or out of protocol (later: rejected, counted).
The streams are reliable and transient-local, so a stage that starts late
still gets the t = 0 sample; the run starts when the chain is up. Same
result on a slow and a fast machine. Realtime (``mode: realtime``): a
wall-clock timer steps at the control rate with the newest command, stamps
are the node's (wall) clock, late ticks are counted as ``overruns``
(``SlaveSensors.command_timeouts``, always 0 in lockstep).

Parameters: the world (:class:`sim.world.WorldConfig`: robot, scene,
scene_parameters, physics_dt_s, solver_iterations, sole_collision, pd.*,
contact thresholds, fall thresholds) plus mode, control_period_s,
ground_truth_period_s, limb_wrenches_decimation, grasp_object, grasp_at_s,
grasp_max_force_n, lockstep.deadlock_guard_s.

Grasp (``grasp_object``, a scene object; '' = none): at sim time
``grasp_at_s`` the object is placed between the hands and tied to each
hand link by a fixed constraint (:func:`sim.grasp.grasp_between_hands`, the
rigid two-handed grip of the one-process carry experiment; no finger model).
From then on each grasp's constraint force is added to that hand's wrench in
/slave/sensors and /slave/limb_wrenches (force, and its moment about the hand
frame from the link's centre of mass where PyBullet applies it; the constraint's own
torque is not added), so the hand wrenches read the load as a wrist F/T
sensor would: the teleop_mode carrying guard, the master's force feedback and
``teleop analyze``'s internal force see the carried object. The grasp
is logged and reported in the summary line.

Bad input: joint commands with unknown joint names, wrong sizes or
non-finite values are rejected (counted in ``SlaveSensors.rejected_commands``,
throttled warning); the servos keep the last valid references. A bad scene
or robot YAML ends the process at start with exit code 2 naming the file and key.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, fields, replace

import numpy as np
from builtin_interfaces.msg import Time as TimeMsg
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from tablis_interfaces.msg import LimbWrenches, SlaveGroundTruth, SlaveSensors, WholeBodyCommand

from sim.grasp import grasp_between_hands, grasp_forces_n
from sim.world import NS_PER_S, HumanoidWorld, WorldConfig
from tablis_teleop.conversions import append_stage
from tablis_teleop.core.config import param
from tablis_teleop.core.errors import ConfigError, InputRejected
from tablis_teleop.core.types import LimbWrench
from tablis_teleop.nodes.base import STREAM_QOS, RejectionCounter, pace_report, run_node, wall_ns
from tablis_teleop.nodes.lockstep import (
    LINK_QOS,
    LOCKSTEP_QOS,
    LockstepConfig,
    WaitGuard,
    release_sim_clock,
)
from tablis_teleop.nodes.messaging import publisher, subscribe
from tablis_teleop.nodes.params import declare_params
from tablis_teleop.topics import (
    CLOCK,
    SLAVE_GROUND_TRUTH,
    SLAVE_JOINT_COMMAND,
    SLAVE_LIMB_WRENCHES,
    SLAVE_SENSORS,
)
from tablis_teleop.wire import from_msg, light_class, to_msg

_LIGHT_CLOCK, _LIGHT_TIME = light_class(ClockMsg), light_class(TimeMsg)

SENSORS_TOPIC = SLAVE_SENSORS
GROUND_TRUTH_TOPIC = SLAVE_GROUND_TRUTH
LIMB_WRENCHES_TOPIC = SLAVE_LIMB_WRENCHES
JOINT_COMMAND_TOPIC = SLAVE_JOINT_COMMAND


@dataclass(frozen=True)
class HumanoidSimConfig(WorldConfig):
    """Parameters of humanoid_sim: the world's plus the stepping protocol."""

    mode: str = param(
        "lockstep",
        "lockstep (step on the command of t) or realtime",
        choices=("lockstep", "realtime"),
    )
    control_period_s: float = param(0.002, "control period = sensor period (s)", lo=0.0005, hi=0.05)
    ground_truth_period_s: float = param(
        0.01, "ground-truth publish period, sim time (s)", lo=0.0005, hi=10.0
    )
    limb_wrenches_decimation: int = param(
        1, "publish /slave/limb_wrenches every N-th sensor sample", lo=1, hi=10000
    )
    grasp_object: str = param("", "scene object grasped with both hands at grasp_at_s ('' = none)")
    grasp_at_s: float = param(0.0, "sim time of the grasp (s)", lo=0.0, hi=1e6)
    grasp_max_force_n: float = param(5000.0, "force limit of each grasp constraint (N)",
                                     lo=1.0, hi=1e6)  # fmt: skip
    lockstep: LockstepConfig = field(default_factory=LockstepConfig)

    def world(self) -> WorldConfig:
        """The :class:`WorldConfig` part."""
        return WorldConfig(**{f.name: getattr(self, f.name) for f in fields(WorldConfig)})

    @property
    def period_ns(self) -> int:
        """The control period in ns."""
        return round(self.control_period_s * 1e9)


CONFIG = HumanoidSimConfig


class HumanoidSimNode(Node):
    """See module docstring."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("humanoid_sim", **kwargs)
        self.config = declare_params(self, HumanoidSimConfig).config
        c = self.config
        self.world = HumanoidWorld(c.world())
        self.substeps = max(1, round(c.control_period_s / self.world.dt_s))
        self.rejections = RejectionCounter(self, "joint command")
        self.overruns = 0
        self.steps = 0
        self.stale_commands = 0  # lockstep: commands of an earlier step (ignored)
        self._applied_trace: tuple = ()
        self._applied_received_ns = 0
        self._last_gt_ns = 0  # the first ground truth at one period (see _publish)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        lockstep = c.mode == "lockstep"
        if lockstep and self.substeps * self.world.dt_ns != c.period_ns:
            reason = f"not a whole number of physics steps ({self.world.dt_s} s)"
            raise ConfigError(
                "humanoid_sim parameters", "control_period_s", c.control_period_s, reason
            )
        if c.grasp_object and c.grasp_object not in self.world.object_ids:
            known = ", ".join(self.world.object_ids) or "none"
            raise ConfigError("humanoid_sim parameters", "grasp_object", c.grasp_object,
                              f"not an object of scene {c.scene!r} (objects: {known})")  # fmt: skip
        self._grasp: list[int] = []  # the two grasp constraints once grasped
        qos = LOCKSTEP_QOS if lockstep else STREAM_QOS
        self._sensors_pub = publisher(self, SlaveSensors, SENSORS_TOPIC, qos)
        self._truth_pub = publisher(self, SlaveGroundTruth, GROUND_TRUTH_TOPIC, STREAM_QOS)
        # Limb wrenches cross the link to the master: a deep history (nodes/lockstep.py).
        wrench_qos = LINK_QOS if lockstep else STREAM_QOS
        self._wrenches_pub = publisher(self, LimbWrenches, LIMB_WRENCHES_TOPIC, wrench_qos)
        self._clock_pub = publisher(self, ClockMsg, CLOCK, qos) if lockstep else None
        subscribe(self, WholeBodyCommand, JOINT_COMMAND_TOPIC, self._on_command, qos)
        if lockstep:
            release_sim_clock(self)  # the sim's own time is world.t_ns
            self.guard = WaitGuard(self, JOINT_COMMAND_TOPIC, c.lockstep.deadlock_guard_s)
            self._publish()
            self.guard.wait_for(self.world.t_ns)
        else:
            self._next_tick = time.monotonic()
            self.create_timer(c.control_period_s, self._on_realtime_tick, clock=self._steady)
        self._wall_start = time.monotonic()
        self.create_timer(5.0, self._log_status, clock=self._steady)
        self.get_logger().info(
            f"robot {self.world.robot.config.name} ({len(self.world.joint_names)} joints), scene "
            f"{self.world.scene.name!r}, {c.mode}, {self.substeps} x {self.world.dt_s * 1e3:g} ms "
            "physics steps per period"
        )

    def status(self) -> str:
        """One line: sim time, real-time factor, counters, fall."""
        wall = max(time.monotonic() - self._wall_start, 1e-9)
        fallen = (
            f"yes at {self.world.ground_truth().fall_time_s:.2f} s" if self.world.fallen else "no"
        )
        return (
            f"sim {self.world.t_s:.2f} s in {wall:.1f} s wall (RTF {self.world.t_s / wall:.2f}), "
            f"{self.steps} steps, {self.stale_commands} stale commands, {self.overruns} overruns, "
            f"{self.rejections.count} rejected commands, fallen: {fallen}"
            + (f", grasped {self.config.grasp_object}" if self._grasp else "")
        )

    def _log_status(self) -> None:
        self.get_logger().info(self.status())

    def destroy_node(self) -> None:
        """Log the run's summary, then release the physics server."""
        try:
            # stdout, not the logger: at SIGINT the context (and /rosout) is already gone.
            print(f"[INFO] summary: {self.status()}", flush=True)
            if self.config.mode == "realtime":
                print(pace_report(self.get_name(), self.steps, self.overruns), flush=True)
        finally:
            self.world.close()
            super().destroy_node()

    # ------------------------------------------------------------------ input

    def _on_command(self, msg: WholeBodyCommand) -> None:
        received_ns = wall_ns()
        lockstep = self.config.mode == "lockstep"
        command = from_msg(msg)
        if lockstep and command.stamp_ns != self.world.t_ns:
            if command.stamp_ns < self.world.t_ns:
                self.stale_commands += 1  # a step already taken (a repeated answer)
            else:
                self.rejections.reject(InputRejected(
                    "header.stamp", command.stamp_ns,
                    f"ahead of the sim ({self.world.t_ns} ns): not a lockstep command",
                ))  # fmt: skip
            return
        try:
            self.world.set_joint_targets(
                command.positions_rad,
                command.velocities_radps if len(command.velocities_radps) else None,
                tuple(command.joint_names),
            )
            self._applied_trace = command.trace
            self._applied_received_ns = received_ns
        except (InputRejected, ValueError) as exc:
            error = (
                exc if isinstance(exc, InputRejected) else InputRejected("command", "", str(exc))
            )
            self.rejections.reject(error)
            # Lockstep: the command of t came, if unusable; the servos keep their references.
        if lockstep:
            self.guard.armed = True
            self._advance()
            self.guard.wait_for(self.world.t_ns)

    # ------------------------------------------------------------------ stepping

    def _stamp_ns(self) -> int:
        """Stamp of the current state: sim time (lockstep) or the node clock (realtime)."""
        if self.config.mode == "lockstep":
            return self.world.t_ns
        return self.get_clock().now().nanoseconds

    def _on_realtime_tick(self) -> None:
        now = time.monotonic()
        if now - self._next_tick > self.config.control_period_s:
            self.overruns += 1
            self._next_tick = now
        self._next_tick += self.config.control_period_s
        self.world.step(self.substeps)
        self.steps += 1
        self._maybe_grasp()
        self._publish()

    def _advance(self) -> None:
        self.world.step(self.substeps)
        self.steps += 1
        self._maybe_grasp()
        self._publish()

    # ------------------------------------------------------------------ grasp

    def _maybe_grasp(self) -> None:
        c = self.config
        if c.grasp_object and not self._grasp and self.world.t_s >= c.grasp_at_s:
            self._grasp = grasp_between_hands(self.world, c.grasp_object, c.grasp_max_force_n)
            self.get_logger().info(f"grasped {c.grasp_object} at t = {self.world.t_s:.3f} s")

    def _with_grasp_wrenches(self, sensors):
        """``sensors`` with the grasp constraint forces added to the hand wrenches."""
        forces = grasp_forces_n(self.world, self._grasp)
        links = [self.world._frame_links["left_hand"], self.world._frame_links["right_hand"]]
        pb = self.world._pb
        states = pb.getLinkStates(self.world.robot_id, links, computeForwardKinematics=True)
        hands = {}
        for limb, force, state in zip(("left_hand", "right_hand"), forces, states, strict=True):
            w = getattr(sensors, limb)
            # The constraint acts at the link's COM (state[0]); the hand frame is state[4].
            rotation = np.asarray(pb.getMatrixFromQuaternion(state[5])).reshape(3, 3)
            moment = np.cross(np.asarray(state[0]) - np.asarray(state[4]), force)
            f_world, t_world = w.force_world_n + force, w.torque_world_nm + moment
            contact = bool(np.linalg.norm(f_world) > self.world.config.hand_contact_threshold_n)
            hands[limb] = LimbWrench(rotation.T @ f_world, rotation.T @ t_world, f_world, t_world,
                                     contact)  # fmt: skip
        return replace(sensors, **hands)

    def _publish(self) -> None:
        stamp_ns = self._stamp_ns()
        if self._clock_pub is not None:
            # A light message (wire): rclpy's per-message conversion cost more than the
            # publish itself, once per sim step.
            sec, nanosec = divmod(stamp_ns, NS_PER_S)
            self._clock_pub.publish(_LIGHT_CLOCK(clock=_LIGHT_TIME(sec=sec, nanosec=nanosec)))
        sensors = self.world.sensors()
        if self._grasp:
            sensors = self._with_grasp_wrenches(sensors)
        trace = append_stage(
            self._applied_trace, self.get_name(), self._applied_received_ns, wall_ns(), stamp_ns
        )
        sensors = replace(
            sensors,
            stamp_ns=stamp_ns,
            trace=trace,
            command_timeouts=self.overruns,
            rejected_commands=self.rejections.count,
        )
        self._sensors_pub.publish(to_msg(sensors))
        if self.steps % self.config.limb_wrenches_decimation == 0:
            self._wrenches_pub.publish(to_msg(sensors.limb_wrenches()))
        # No ground truth before the first physics step: PyBullet has computed no contact
        # forces yet, so the support polygon and ZMP margin of t = 0 are not measured (they
        # read "no contact"); whether a recorder caught that sample was a start-up race.
        gt_due = self.world.t_ns - self._last_gt_ns >= round(
            self.config.ground_truth_period_s * 1e9
        )
        if self.steps > 0 and gt_due:
            self._last_gt_ns = self.world.t_ns
            truth = replace(self.world.ground_truth(), stamp_ns=stamp_ns)
            self._truth_pub.publish(to_msg(truth))
        if self.world.fallen and self.steps % 500 == 0:
            self.get_logger().warning(
                f"the robot has fallen (t = {self.world.t_s:.2f} s)", throttle_duration_sec=5.0
            )


def main(args: list[str] | None = None) -> int:
    """Process entry point."""
    return run_node(HumanoidSimNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
