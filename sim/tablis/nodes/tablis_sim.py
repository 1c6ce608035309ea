"""tablis_sim: TABLIS in PyBullet with a virtual operator riding it (torque control, 1 kHz).

Topics:
    out  /clock                         rosgraph_msgs/Clock (lockstep mode only; the name is
                                        parameter clock_topic)
    in   <pace_clock_topic>             rosgraph_msgs/Clock (best effort), the slave's clock:
                                        lockstep pacing (below), only when the parameter is set
    out  /master/joint_states           sensor_msgs/JointState: position (rad), velocity (rad/s),
                                        effort = applied (clipped) motor torque (N m)
    out  /master/virtual_operator       VirtualOperatorState: the operator's intent, what it
                                        feels at each grip/pedal, how far it is pushed off
                                        (every operator_every steps)
    in   /master/joint_torque_command   sensor_msgs/JointState: effort = joint torque (N m)
    in   /master/state                  MasterState (best effort), from tablis_controller: its
                                        left/right_floor_height_m, the virtual floor under
                                        each pedal; the operator's foot targets follow it
                                        (floor_follow_rate_mps); absent → 0 m

Modes (parameter ``mode``):

* ``lockstep``: the sim owns time. It publishes /clock and the joint state
  of step k, and steps when the torque command stamped with step k's time
  has arrived, together with the MasterState of the controller's cycle at or
  before it (``master_state_period_s``: the controller's MasterState grid; 0
  = the newest one, not waited for) — never without them: past
  ``lockstep.deadlock_guard_s`` of wall time (after the first command) the
  process stops with an error naming the topic and stamp
  (:mod:`tablis_teleop.nodes.lockstep`). The streams are reliable and
  transient-local, so a controller that starts late still sees step 0. Same
  result on a slow or a fast machine. Bilateral graphs in sim-link mode need
  nothing else: the controller waits for the slave's samples the link
  delivers, which keeps the two sims within the link's delay of each other.

  Pacing (``pace_clock_topic`` set, lockstep only; per-host runs on two real
  machines, where the link is wall time): a step to t is taken only when
  t <= the newest time on that clock (the slave sim's) + ``max_lead_s``. The
  sim publishes nothing until that clock has been heard, then starts its own
  time line at that clock's time (whole steps), so master and slave stamp on
  one time base; the physics and the intent run on the time since that
  start. A pace clock silent for ``pace_timeout_s`` of wall time (the slave
  stopped or its link is cut) suspends pacing (counted, warned): the master
  runs on, so its controller sees the slave's wrenches go stale and drops the
  feedback. When the pace clock comes back behind the master (the slave
  restarted), pacing resumes relative to it (master time <= pace time +
  offset + max_lead_s, the offset being how far the master was ahead then).
* ``realtime``: a steady wall-clock timer steps at ``rate_hz`` (catching up at
  most ``max_catchup_steps`` per tick; late steps counted as deadline misses)
  with the newest command, which becomes zero torque once older than
  ``command_hold_s`` (a motor-driver watchdog); stamps are ROS (wall) time.

The operator: the built-in ``intent`` (stand, walk_in_place, walk_forward,
shake_leg, reach, or ``scenario``: the operator scenario library's
generator named by ``scenario``; sim/tablis/intents.py) drives hands and
feet through a human-like impedance (sim/tablis/operator.py), applied on
grips and pedals. It walks on the floor it feels: each foot's target z is
raised by the master's floor height under that pedal, moving toward it at
``floor_follow_rate_mps`` (the floor jumps when the slave detects a step).

Parameters: description, armature_rule, mode, clock_topic, pace_clock_topic,
max_lead_s, pace_timeout_s, rate_hz, master_state_period_s, command_hold_s,
max_catchup_steps, lockstep.deadlock_guard_s, intent,
intent_repeat, intent_start_s, scenario, walk_steps, step_length_m, gait_period_s, walk_lift_m,
foot_load_n,
shake_amplitude_m, floor_follow_rate_mps, operator_every, friction, armature.

Bad input: a command with unknown or missing joints, or a non-finite
torque, is rejected (counted, throttled warning) and the held command is
used (in lockstep for that step: the command of the step came, if unusable).
Torques are clipped to the peak limits.
A non-finite floor height in /master/state is ignored (that foot keeps its
last height; counted, throttled warning).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from tablis_interfaces.msg import MasterState
from tablis_interfaces.msg import VirtualOperatorState as VirtualOperatorStateMsg

from sim.tablis.intents import INTENTS, make_intent
from sim.tablis.model import ARMATURE_RULES, DEFAULT_DESCRIPTION, home_pose, load_tablis
from sim.tablis.operator import VirtualOperator
from sim.tablis.world import TablisWorld, WorldConfig
from tablis_teleop.conversions import header, ns_from_time, time_from_ns
from tablis_teleop.core.config import param
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.lockstep import Cycle, Exact, Inbox, Latest
from tablis_teleop.nodes.base import STREAM_QOS, RejectionCounter, pace_report, run_node
from tablis_teleop.nodes.lockstep import (
    LOCKSTEP_QOS,
    LockstepConfig,
    LockstepPump,
    WaitGuard,
    release_sim_clock,
)
from tablis_teleop.nodes.messaging import publisher, subscribe
from tablis_teleop.nodes.params import declare_params
from tablis_teleop.topics import (
    CLOCK,
    MASTER_JOINT_STATES,
    MASTER_JOINT_TORQUE_COMMAND,
    MASTER_STATE,
    MASTER_VIRTUAL_OPERATOR,
)
from tablis_teleop.wire import to_msg

CLOCK_TOPIC = CLOCK
JOINT_STATE_TOPIC = MASTER_JOINT_STATES
COMMAND_TOPIC = MASTER_JOINT_TORQUE_COMMAND
OPERATOR_TOPIC = MASTER_VIRTUAL_OPERATOR
MASTER_STATE_TOPIC = MASTER_STATE
# The pace clock is latest-value: best effort (matches any /clock publisher), shallow.
PACE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT
)


@dataclass(frozen=True)
class TablisSimConfig:
    """Parameters of the tablis_sim node."""

    description: str = param(str(DEFAULT_DESCRIPTION), "TABLIS description YAML (path)")
    armature_rule: str = param(
        "", "override the description's ('' keeps it)", choices=("", *ARMATURE_RULES)
    )
    mode: str = param(
        "lockstep", "lockstep (sim owns /clock) or realtime", choices=("lockstep", "realtime")
    )
    clock_topic: str = param(CLOCK, "lockstep: where the sim publishes its clock")
    pace_clock_topic: str = param(
        "", "lockstep: do not step beyond this clock's time + max_lead_s ('' = no pacing)"
    )
    max_lead_s: float = param(0.02, "pacing: largest lead over the pace clock (s)", lo=0.0, hi=10.0)
    pace_timeout_s: float = param(
        2.0,
        "pacing: run unpaced after the pace clock is silent this long (wall s)",
        lo=0.01,
        hi=600.0,
    )
    rate_hz: float = param(1000.0, "physics and publish rate (Hz)", lo=100.0, hi=5000.0)
    master_state_period_s: float = param(
        0.002, "lockstep: the controller's MasterState period (s; 0: newest, not waited for)",
        lo=0.0, hi=1.0,
    )  # fmt: skip
    command_hold_s: float = param(
        0.05, "realtime: a command older than this (sim s) becomes zero torque", lo=0.0, hi=10.0
    )
    max_catchup_steps: int = param(5, "realtime: most steps per timer tick", lo=1, hi=100)
    intent: str = param("stand", "operator intent", choices=INTENTS)
    intent_repeat: bool = param(False, "restart the intent when it ends")
    intent_start_s: float = param(
        0.0,
        "stand at the intent's start pose this long first (sim s since start)",
        lo=0.0,
        hi=600.0,
    )
    scenario: str = param("walk_forward", "intent 'scenario': operator scenario library generator")
    walk_steps: int = param(10, "walk intents: number of steps", lo=1, hi=1000)
    step_length_m: float = param(0.2, "walk_forward: distance per step (m)", lo=0.0, hi=0.5)
    gait_period_s: float = param(1.6, "walk intents: gait cycle, two steps (s)", lo=0.4, hi=10.0)
    walk_lift_m: float = param(
        0.08, "walk intents: swing foot clearance (m; a step up needs more)", lo=0.0, hi=0.3
    )
    foot_load_n: float = param(10.0, "how hard a standing foot presses down (N)", lo=0.0, hi=800.0)
    shake_amplitude_m: float = param(0.06, "shake_leg: amplitude (m)", lo=0.0, hi=0.2)
    floor_follow_rate_mps: float = param(
        0.2, "foot targets follow the master's floor heights this fast (m/s; 0: never)",
        lo=0.0, hi=10.0,
    )  # fmt: skip
    operator_every: int = param(10, "publish VirtualOperatorState every N steps", lo=1, hi=100000)
    friction: bool = param(True, "joint friction")
    armature: bool = param(True, "reflected rotor inertia")
    lockstep: LockstepConfig = field(default_factory=LockstepConfig)


CONFIG = TablisSimConfig


class TablisSimNode(Node):
    """See module docstring."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("tablis_sim", **kwargs)
        c = declare_params(self, TablisSimConfig).config
        self.config = c
        self.tablis = load_tablis(Path(c.description), c.armature_rule or None)
        self.dt_s = 1.0 / c.rate_hz
        world_config = WorldConfig(dt_s=self.dt_s, friction=c.friction, armature=c.armature)
        self.world = TablisWorld(self.tablis, world_config)
        self.operator = VirtualOperator(self._make_intent())
        self.joint_names = self.tablis.joint_names
        self.rejections = RejectionCounter(self, "torque commands")
        self.floor_rejections = RejectionCounter(self, "floor heights")
        self._floor_m = np.zeros(2)  # (left, right) master floor heights in use (m)
        self._floor_stamp_ns: int | None = None  # the MasterState they came from
        self._held = np.zeros(len(self.joint_names))
        self._held_t_s = -math.inf
        self._commands_seen = 0
        self.deadline_misses = 0
        self._intent_t0_s = c.intent_start_s
        self._t0_ns = 0  # start of this sim's time line on the stamps (pacing: the pace clock's)
        self.dt_ns = round(1e9 / c.rate_hz)
        self.lockstep = c.mode == "lockstep"
        if self.lockstep:
            release_sim_clock(self)  # its time is its own steps (and the pace clock's topic)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        qos = LOCKSTEP_QOS if self.lockstep else STREAM_QOS
        self._clock_pub = publisher(self, ClockMsg, c.clock_topic, qos)
        self._pace_s: float | None = None  # newest pace clock time (s)
        self._pace_offset_s = 0.0  # added to the pace time (a restarted pace clock)
        self._pace_wall_s = 0.0  # monotonic time of the newest pace message
        self.pace_timeouts = 0  # times the pace clock went silent
        self._pace_suspended = False
        self._started = not self._pacing  # pacing: once the pace clock has been heard
        self._paced_pending: Cycle | None = None  # a complete step pacing holds back
        self.pace_waits = 0  # steps that had to wait for the pace clock
        if self._pacing:
            subscribe(self, ClockMsg, c.pace_clock_topic, self._on_pace, PACE_QOS)
        self._state_pub = publisher(self, JointState, JOINT_STATE_TOPIC, qos)
        self._operator_pub = publisher(self, VirtualOperatorStateMsg, OPERATOR_TOPIC, STREAM_QOS)
        state_period_ns = round(c.master_state_period_s * 1e9)
        wait_state = self.lockstep and state_period_ns > 0
        rules = {
            "command": Exact(self.dt_ns) if self.lockstep else Latest(),
            "master_state": Exact(state_period_ns) if wait_state else Latest(),
        }
        self.pump = LockstepPump(
            self, Inbox("command", rules), self._run,
            c.lockstep.deadlock_guard_s if self.lockstep else None,
            {"command": COMMAND_TOPIC, "master_state": MASTER_STATE_TOPIC},
        )  # fmt: skip
        self.guard = WaitGuard(self, COMMAND_TOPIC, c.lockstep.deadlock_guard_s)
        subscribe(self, JointState, COMMAND_TOPIC, self._on_command, qos)
        subscribe(self, MasterState, MASTER_STATE_TOPIC, self._on_master, qos)
        self._started_wall = time.monotonic()
        if self.lockstep:
            self.create_timer(0.05, self._on_pace_check, clock=self._steady)
        else:
            self._steps_due_from = time.monotonic()
            self.create_timer(self.dt_s, self._on_realtime_tick, clock=self._steady)
        if self._started:
            self._publish_state()
        pacing = f", paced by {c.pace_clock_topic} + {c.max_lead_s:g} s" if self._pacing else ""
        self.get_logger().info(
            f"{c.mode} at {c.rate_hz:.0f} Hz, intent {self.operator.intent.name}, "
            f"armature {self.tablis.description.armature_rule}{pacing}"
        )

    def _make_intent(self):
        c = self.config
        home = home_pose(self.tablis)
        kwargs: dict[str, object] = {}
        if c.intent.startswith("walk"):
            kwargs = {
                "steps": c.walk_steps,
                "period_s": c.gait_period_s,
                "lift_m": c.walk_lift_m,
                "foot_load_n": c.foot_load_n,
            }
            if c.intent == "walk_forward":
                kwargs["step_length_m"] = c.step_length_m
        elif c.intent == "carry":
            kwargs = {"steps": c.walk_steps, "period_s": c.gait_period_s,
                      "step_length_m": c.step_length_m, "foot_load_n": c.foot_load_n}  # fmt: skip
        elif c.intent in ("stand", "reach", "housework"):
            kwargs = {"foot_load_n": c.foot_load_n}
        elif c.intent == "shake_leg":
            kwargs = {"amplitude_m": c.shake_amplitude_m}
        elif c.intent == "scenario":
            kwargs = {"scenario": c.scenario, "foot_load_n": c.foot_load_n}
        return make_intent(c.intent, home, **kwargs)

    # --- time and publishing ----------------------------------------------------------
    def _stamp_ns(self) -> int:
        if self.lockstep:
            return self._t0_ns + self.world.steps * self.dt_ns
        return self.get_clock().now().nanoseconds

    def _publish_state(self) -> None:
        stamp_ns = self._stamp_ns()
        if self.lockstep:
            self._clock_pub.publish(ClockMsg(clock=time_from_ns(stamp_ns)))
        msg = JointState(header=header(stamp_ns, "tablis_base"), name=list(self.joint_names))
        msg.position = self.world.q_rad.tolist()
        msg.velocity = self.world.v_radps.tolist()
        msg.effort = self.world.applied_tau_nm.tolist()
        self._state_pub.publish(msg)
        self._current_stamp_ns = stamp_ns
        if self.lockstep:
            self.guard.wait_for(stamp_ns)

    def _publish_operator(self, stamp_ns: int, ee) -> None:
        state = self.operator.state(stamp_ns, ee)
        if state is not None:
            self._operator_pub.publish(to_msg(state))

    # --- pacing (per-host runs: the slave's clock over a wall-time link) ---------------
    @property
    def _pacing(self) -> bool:
        return bool(self.config.pace_clock_topic) and self.config.mode == "lockstep"

    def _pace_allows_step(self) -> bool:
        """Whether the next step stays within max_lead_s of the pace clock."""
        if not self._pacing:
            return True
        if self._pace_s is None:
            return False
        if time.monotonic() - self._pace_wall_s > self.config.pace_timeout_s:
            if not self._pace_suspended:
                self._pace_suspended = True
                self.pace_timeouts += 1
                self.get_logger().warning(
                    f"pace clock {self.config.pace_clock_topic} silent for "
                    f"{self.config.pace_timeout_s:g} s: running unpaced"
                )
            return True
        # Half a step of slack: both clocks are sums of floating-point steps.
        limit_s = self._pace_s + self._pace_offset_s + self.config.max_lead_s + 0.5 * self.dt_s
        return self._now_s() + self.dt_s <= limit_s

    def _now_s(self) -> float:
        """The sim time on the published stamps (s)."""
        return self._stamp_ns() * 1e-9

    def _on_pace(self, msg: ClockMsg) -> None:
        pace_ns = ns_from_time(msg.clock)
        previous_s = self._pace_s
        self._pace_s = pace_ns * 1e-9
        self._pace_wall_s = time.monotonic()
        went_back = previous_s is not None and self._pace_s < previous_s
        if self._started and (went_back or self._pace_suspended):
            # Resume relative to the (possibly restarted) pace clock, never backwards.
            self._pace_offset_s = max(0.0, self._now_s() - self._pace_s - self.config.max_lead_s)
            if self._pace_suspended:
                self.get_logger().info(
                    f"pace clock back at {self._pace_s:.3f} s: pacing again "
                    f"(offset {self._pace_offset_s:.3f} s)"
                )
            self._pace_suspended = False
        if not self._started:
            self._t0_ns = (pace_ns // self.dt_ns) * self.dt_ns
            self._started = True
            self.get_logger().info(f"pace clock heard: starting at t = {self._t0_ns * 1e-9:.3f} s")
            self._publish_state()
            return
        self._on_pace_check()

    def _on_pace_check(self) -> None:
        if self._paced_pending is not None and self._pace_allows_step():
            cycle, self._paced_pending = self._paced_pending, None
            self._step(cycle)

    # --- stepping ----------------------------------------------------------------------
    def _command_now(self) -> np.ndarray:
        """Realtime: the held command, or zero torque once older than command_hold_s."""
        if self.world.t_s - self._held_t_s > self.config.command_hold_s:
            return np.zeros_like(self._held)
        return self._held

    def _intent_time(self, t_s: float) -> float:
        """The intent's own time at sim time ``t_s`` (0 before intent_start_s; repeats)."""
        intent_t = max(0.0, t_s - self._intent_t0_s)
        if self.config.intent_repeat and intent_t >= self.operator.intent.duration_s:
            self._intent_t0_s, intent_t = t_s, 0.0
        return intent_t

    def _on_master(self, msg: MasterState) -> None:
        stamp_ns = ns_from_time(msg.header.stamp)
        heights = np.array([msg.left_floor_height_m, msg.right_floor_height_m])
        self.pump.put("master_state", stamp_ns, (stamp_ns, heights))

    def _use_floor(self, sample: tuple[int, np.ndarray] | None) -> None:
        """Take the floor heights of a MasterState (each sample once: rejections count it once)."""
        if sample is None or sample[0] == self._floor_stamp_ns:
            return
        self._floor_stamp_ns, heights = sample
        finite = np.isfinite(heights)
        if not finite.all():
            self.floor_rejections.reject(
                InputRejected("floor_height_m", heights.tolist(), "non-finite floor height")
            )
        self._floor_m[finite] = heights[finite]

    def _advance(self, tau_nm: np.ndarray) -> None:
        intent_t = self._intent_time(self.world.t_s)
        self.operator.follow_floor(self._floor_m, self.config.floor_follow_rate_mps * self.dt_s)
        ee = self.world.end_effectors()
        wrenches = self.operator.wrenches(intent_t, ee)
        if self.world.steps % self.config.operator_every == 0:
            self._publish_operator(self._stamp_ns(), ee)
        self.world.step(tau_nm, wrenches)
        self._publish_state()

    def _on_command(self, msg: JointState) -> None:
        stamp_ns = ns_from_time(msg.header.stamp)
        try:
            tau = self._parse(msg)
        except InputRejected as exc:
            self.rejections.reject(exc)
            tau = None
        if not self.lockstep:
            if tau is not None:
                self._commands_seen += 1
                self._held, self._held_t_s = tau, self.world.t_s
            return
        if not self._started or stamp_ns != self._current_stamp_ns:
            return  # not the command of the current step (an earlier one again)
        # The command of the step came: a wait for the MasterState is the pump's to guard
        # (and to name in a stall), not this one's.
        self.guard.wait_for(None)
        self.pump.put("command", stamp_ns, tau)

    def _run(self, cycle: Cycle) -> None:
        if cycle.repeat:
            return
        self.guard.armed = True
        self.guard.wait_for(None)  # the command came; the pump guards the rest
        if self._pace_allows_step():
            self._step(cycle)
        else:
            self._paced_pending = cycle
            self.pace_waits += 1

    def _step(self, cycle: Cycle) -> None:
        tau = cycle.inputs["command"]
        if tau is not None:
            self._commands_seen += 1
            self._held = tau
        self._use_floor(cycle.inputs["master_state"])
        self._advance(self._held)

    def _parse(self, msg: JointState) -> np.ndarray:
        names = list(msg.name)
        if len(msg.effort) != len(names):
            raise InputRejected("effort", len(msg.effort), f"expected {len(names)} values")
        lookup = {n: i for i, n in enumerate(names)}
        missing = [n for n in self.joint_names if n not in lookup]
        if missing:
            raise InputRejected("name", missing[:3], "missing joints")
        tau = np.array([msg.effort[lookup[n]] for n in self.joint_names])
        if not np.all(np.isfinite(tau)):
            raise InputRejected("effort", tau.tolist(), "non-finite torque")
        return tau

    def _on_realtime_tick(self) -> None:
        self._use_floor(self.pump.inbox.latest("master_state"))
        due = int((time.monotonic() - self._steps_due_from) / self.dt_s) - self.world.steps
        if due <= 0:
            return
        if due > 1:
            self.deadline_misses += due - 1
        for _ in range(min(due, self.config.max_catchup_steps)):
            self._advance(self._command_now())
        if due > self.config.max_catchup_steps:
            # Too far behind: drop the backlog rather than run faster than real time.
            self._steps_due_from = time.monotonic() - self.world.steps * self.dt_s

    def destroy_node(self) -> None:
        """Say whether a realtime run kept its pace; close PyBullet with the node."""
        try:
            if not self.lockstep:
                print(
                    pace_report(self.get_name(), self.world.steps, self.deadline_misses), flush=True
                )
        finally:
            self.world.close()
            super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Process entry point."""
    return run_node(TablisSimNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
