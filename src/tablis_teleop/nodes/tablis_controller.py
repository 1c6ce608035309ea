"""tablis_controller: the TABLIS master's 1 kHz torque controller (thesis Eq 5.1, ch. 4-5).

Topics:
    in   /master/joint_states          sensor_msgs/JointState (best effort) from tablis_sim:
                                       the 27 joints' positions (rad) and velocities (rad/s)
    in   /slave/limb_wrenches          LimbWrenches (best effort): the slave's hand and foot
                                       wrenches, world axes; absent or stale → no feedback
    in   /slave/floor_heights          FloorHeights: floor under each slave foot; absent → 0 m
    in   /teleop/mode                  TeleopMode (reliable, transient local): while dual_arm
                                       is on, the grips are coupled at the relative pose they
                                       had when it came on (task-oriented mode, thesis 6.4);
                                       while the state is ESTOP the master goes limp but
                                       damped from the next cycle (no force term, gravity
                                       compensation, joint limits and damping kept)
    out  /master/joint_torque_command  sensor_msgs/JointState: effort = joint torque (N m),
                                       stamped with the joint state it answers
    out  /master/haptic_state          HapticState: every Eq 5.1 term (every haptic_every cycles;
                                       feedback_age_s -1 until the first slave sample)
    out  /master/state                 MasterState: end-effector poses, odometry, stance
                                       (every state_every cycles; the operator tracker's input)
    out  /master/motor_thermal         MotorThermalState (every thermal_every cycles)
    also /delay/probe/master/{out,back} echoed by the embedded ProbeReflector (thesis Fig 5.3)

Rate: one cycle per joint state (tablis_sim's 1 kHz, sim time in lockstep,
wall time in realtime runs), the cycle of
:class:`~tablis_teleop.core.stages.haptics.HapticStage`; ``dt`` is the stamp
difference clamped to [0.5, max_dt_periods] x 1/rate_hz. MasterState,
HapticState and MotorThermalState are published on the cycles whose stamps
are whole multiples of ``state_every`` / ``haptic_every`` / ``thermal_every``
periods (a grid of sim time the consumers can rely on: tablis_sim and the
operator tracker wait for the MasterState of their cycle). The slave's limb
wrenches and floor heights of a cycle are, with the emulated link in sim
time (``lockstep.link_mode`` sim), the newest ones it delivered by t — the
cycle waits until no later one can still be due (the slave publishes them
every ``slave_period_s``); otherwise the newest received. A repeated stamp
is answered with the same command again.

Parameters: description (TABLIS YAML), rate_hz, max_dt_periods,
haptic_every, state_every, thermal_every, slave_period_s, lockstep.* and
``controller.*``
(:class:`~tablis_teleop.core.haptics.controller.HapticControllerConfig`: every
term's gains, limits and enable flag, the feedback shaping and timeout, the
virtual floor, thermal derating); live updates are validated and applied
without losing the odometry.

Bad input: a joint state with unknown, missing or non-finite joints, or
with a stamp older than the last, is rejected (counted, throttled warning)
and answered with the safe fallback (the last gravity compensation only;
the last MasterState is repeated with the new stamp on its grid), so
lockstep never waits; slave wrenches with NaN, absurd magnitudes or old
stamps are rejected, and without new ones f_slave fades to zero after
controller.slave.timeout_s (never frozen); bad floor heights are rejected
and the last ones kept. The command never exceeds the joint torque
limit. A description that does not load ends the process with a
configuration error (exit 2) naming the file and key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from tablis_interfaces.msg import FloorHeights, HapticState, LimbWrenches, MasterState, TeleopMode
from tablis_interfaces.msg import MotorThermalState as MotorThermalStateMsg

from sim.tablis.model import DEFAULT_DESCRIPTION, joint_thermal, load_tablis
from tablis_teleop.conversions import append_stage, header, ns_from_time
from tablis_teleop.core.config import param
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.haptics.controller import HapticController, HapticControllerConfig
from tablis_teleop.core.lockstep import Cycle, Exact, Inbox, Latest
from tablis_teleop.core.network.profiles import Direction
from tablis_teleop.core.stages.haptics import HapticStage
from tablis_teleop.nodes.base import STREAM_QOS, RejectionCounter, run_node, wall_ns
from tablis_teleop.nodes.lockstep import (
    LockstepConfig,
    LockstepPump,
    is_lockstep,
    link_input_qos,
    link_output_qos,
    release_sim_clock,
    remote_rule,
    stream_qos,
)
from tablis_teleop.nodes.messaging import publisher, subscribe
from tablis_teleop.nodes.params import declare_params
from tablis_teleop.nodes.probe_reflector import ProbeReflector
from tablis_teleop.nodes.teleop_mode import MODE_QOS, MODE_TOPIC
from tablis_teleop.topics import (
    MASTER_HAPTIC_STATE,
    MASTER_JOINT_STATES,
    MASTER_JOINT_TORQUE_COMMAND,
    MASTER_MOTOR_THERMAL,
    MASTER_STATE,
    SLAVE_FLOOR_HEIGHTS,
    SLAVE_LIMB_WRENCHES,
)
from tablis_teleop.wire import from_msg, to_msg

JOINT_STATE_TOPIC = MASTER_JOINT_STATES
COMMAND_TOPIC = MASTER_JOINT_TORQUE_COMMAND
WRENCHES_TOPIC = SLAVE_LIMB_WRENCHES
FLOOR_TOPIC = SLAVE_FLOOR_HEIGHTS
HAPTIC_TOPIC = MASTER_HAPTIC_STATE
STATE_TOPIC = MASTER_STATE
THERMAL_TOPIC = MASTER_MOTOR_THERMAL


@dataclass(frozen=True)
class TablisControllerNodeConfig:
    """Parameters of the tablis_controller node."""

    description: str = param(str(DEFAULT_DESCRIPTION), "TABLIS description YAML (path)")
    rate_hz: float = param(1000.0, "nominal control rate (Hz)", lo=10.0, hi=5000.0)
    max_dt_periods: float = param(5.0, "largest dt used, in nominal periods", lo=1.0, hi=100.0)
    haptic_every: int = param(10, "publish HapticState every N cycles", lo=1, hi=10000)
    state_every: int = param(2, "publish MasterState every N cycles", lo=1, hi=10000)
    thermal_every: int = param(100, "publish MotorThermalState every N cycles", lo=1, hi=100000)
    slave_period_s: float = param(
        0.002, "period of the slave's limb wrenches and floor heights (s)", lo=0.0005, hi=1.0
    )
    controller: HapticControllerConfig = field(default_factory=HapticControllerConfig)
    lockstep: LockstepConfig = field(default_factory=LockstepConfig)


CONFIG = TablisControllerNodeConfig


class TablisControllerNode(Node):
    """See module docstring."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("tablis_controller", **kwargs)
        self.params = declare_params(self, TablisControllerNodeConfig)
        c = self.params.config
        self.tablis = load_tablis(Path(c.description))
        self.controller = HapticController(
            self.tablis.master, c.controller, joint_thermal(self.tablis)
        )
        self.params.on_change(lambda new: self.controller.reconfigure(new.controller))
        self.period_ns = round(1e9 / c.rate_hz)
        self.stage = HapticStage(self.controller, self.period_ns, c.max_dt_periods)
        self.joint_names = self.tablis.master.joint_names
        self._index_cache: tuple[tuple[str, ...], np.ndarray] | None = None
        self.state_rejections = RejectionCounter(self, "joint states")
        self.feedback_rejections = RejectionCounter(self, "slave wrenches")
        self.floor_rejections = RejectionCounter(self, "floor heights")
        self._last_command: np.ndarray | None = None
        self._last_master: MasterState | None = None
        self._dual_arm = False
        self.estop = False
        self._received_ns = 0
        self.cycles = 0
        self.lockstep = is_lockstep(self)
        release_sim_clock(self)  # stamps come from the inputs
        slave_ns = round(c.slave_period_s * 1e9)
        rules = {
            "joint_state": Exact(self.period_ns) if self.lockstep else Latest(),
            "wrenches": remote_rule(self, c.lockstep, WRENCHES_TOPIC, Direction.REVERSE, slave_ns),
            "floors": remote_rule(self, c.lockstep, FLOOR_TOPIC, Direction.REVERSE, slave_ns),
        }
        topics = {"joint_state": JOINT_STATE_TOPIC, "wrenches": WRENCHES_TOPIC,
                  "floors": FLOOR_TOPIC}  # fmt: skip
        guard_s = c.lockstep.deadlock_guard_s if self.lockstep else None
        self.pump = LockstepPump(self, Inbox("joint_state", rules), self._run, guard_s, topics)
        qos, remote = stream_qos(self), link_input_qos(self)
        self._cmd_pub = publisher(self, JointState, COMMAND_TOPIC, qos)
        self._haptic_pub = publisher(self, HapticState, HAPTIC_TOPIC, STREAM_QOS)
        self._state_pub = publisher(self, MasterState, STATE_TOPIC, link_output_qos(self))
        self._thermal_pub = publisher(self, MotorThermalStateMsg, THERMAL_TOPIC, STREAM_QOS)
        subscribe(self, JointState, JOINT_STATE_TOPIC, self._on_joint_state, qos)
        subscribe(self, LimbWrenches, WRENCHES_TOPIC, self._on_wrenches, remote)
        subscribe(self, FloorHeights, FLOOR_TOPIC, self._on_floor, remote)
        subscribe(self, TeleopMode, MODE_TOPIC, self._on_mode, MODE_QOS)
        self.reflector = ProbeReflector(self, "master", self.period_ns)
        self.get_logger().info(
            f"TABLIS {self.tablis.description.name}: {len(self.joint_names)} joints, "
            f"URDF {self.tablis.urdf_path.name}"
        )

    # --- inputs ----------------------------------------------------------------------
    def _on_wrenches(self, msg: LimbWrenches) -> None:
        sample = from_msg(msg)
        self.pump.put("wrenches", sample.stamp_ns, sample)

    def _on_floor(self, msg: FloorHeights) -> None:
        sample = from_msg(msg)
        self.pump.put("floors", sample.stamp_ns, sample)

    def _on_mode(self, msg: TeleopMode) -> None:
        self._dual_arm = bool(msg.dual_arm)
        estop = msg.state == TeleopMode.ESTOP
        if estop != self.estop:
            what = "limp but damped" if estop else "released"
            self.get_logger().warning(f"emergency stop: master {what} (mode {msg.state})")
        self.estop = estop

    def _on_joint_state(self, msg: JointState) -> None:
        self._received_ns = wall_ns()
        stamp_ns = ns_from_time(msg.header.stamp)
        last = self.pump.inbox.last_ns
        if last is not None and stamp_ns < last:
            reason = "older than the last joint state"
            self.state_rejections.reject(InputRejected("header.stamp", stamp_ns, reason))
            return
        self.pump.put("joint_state", stamp_ns, msg)

    # --- the cycle ----------------------------------------------------------------
    def _order(self, names: tuple[str, ...]) -> np.ndarray:
        """Indices into the message arrays for our joint order (cached per name list)."""
        if self._index_cache is None or self._index_cache[0] != names:
            missing = sorted(set(self.joint_names) - set(names))
            if missing or len(names) != len(set(names)):
                raise InputRejected("name", missing or names, "missing or duplicate joints")
            lookup = {n: i for i, n in enumerate(names)}
            self._index_cache = (names, np.array([lookup[n] for n in self.joint_names]))
        return self._index_cache[1]

    def _joint_state(self, msg: JointState) -> tuple[np.ndarray, np.ndarray]:
        names = tuple(msg.name)
        if len(msg.position) != len(names) or len(msg.velocity) != len(names):
            raise InputRejected(
                "position/velocity",
                (len(msg.position), len(msg.velocity)),
                f"expected {len(names)} values each",
            )
        order = self._order(names)
        return np.asarray(msg.position)[order], np.asarray(msg.velocity)[order]

    def _run(self, cycle: Cycle) -> None:
        stamp_ns = cycle.t_ns
        if cycle.repeat:
            if self._last_command is not None:
                self._publish_command(stamp_ns, self._last_command)  # the sim is waiting for us
            return
        q = v = rejection = None
        try:
            q, v = self._joint_state(cycle.inputs["joint_state"])
        except InputRejected as exc:
            rejection = exc
        out = self.stage.cycle(stamp_ns, q, v, cycle.inputs["wrenches"], cycle.inputs["floors"],
                               self._dual_arm, rejection, self.estop)  # fmt: skip
        for counter, exc in ((self.state_rejections, out.state_rejection),
                             (self.feedback_rejections, out.feedback_rejection),
                             (self.floor_rejections, out.floor_rejection)):  # fmt: skip
            if exc is not None:
                counter.reject(exc)
        self._publish_command(stamp_ns, out.tau_nm)
        c = self.params.config
        period = self.period_ns
        if out.out is None:
            self._publish_held_master(stamp_ns)
            return
        self._last_command = out.tau_nm
        self.cycles += 1
        trace = append_stage((), self.get_name(), self._received_ns, wall_ns(), stamp_ns)
        if stamp_ns % (c.state_every * period) == 0:
            self._last_master = to_msg(_with_trace(out.out.master, trace))
            self._state_pub.publish(self._last_master)
        if stamp_ns % (c.haptic_every * period) == 0:
            self._haptic_pub.publish(to_msg(_with_trace(out.out.haptic, trace)))
        if out.out.thermal is not None and stamp_ns % (c.thermal_every * period) == 0:
            self._thermal_pub.publish(to_msg(out.out.thermal))

    def _publish_held_master(self, stamp_ns: int) -> None:
        """On a fallback cycle the MasterState grid still gets its sample."""
        c = self.params.config
        if self._last_master is None or stamp_ns % (c.state_every * self.period_ns):
            return
        self._last_master.header.stamp = header(stamp_ns).stamp
        self._state_pub.publish(self._last_master)

    def _publish_command(self, stamp_ns: int, tau_nm: np.ndarray) -> None:
        msg = JointState(header=header(stamp_ns, "tablis_base"), name=list(self.joint_names))
        msg.effort = [float(x) if math.isfinite(x) else 0.0 for x in tau_nm]
        self._cmd_pub.publish(msg)


def _with_trace(data: object, trace: tuple) -> object:
    return replace(data, trace=trace)  # type: ignore[type-var]


def main(args: list[str] | None = None) -> int:
    """Process entry point."""
    return run_node(TablisControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
