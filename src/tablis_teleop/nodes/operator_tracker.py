"""operator_tracker: operator motion → robot whole-body targets at 500 Hz (thesis 3.6).

Topics:
    out  /operator/targets  WholeBodyTargets (best effort): COM, head, hands, feet in
                            the robot's world frame, operator sole forces and contact
                            intents; trace[0] is this stage (received_wall_ns 0: a source)
    out  /operator/status   diagnostic_msgs/DiagnosticArray (reliable, status_rate_hz):
                            phase, countdown_remaining_s, dropout, input_age_s,
                            rejected_invalid / _teleport / _stale / _future, hands_swapped,
                            feet_swapped, source, source_finished; source tablis also
                            master_sample_age_s (this cycle's stamp − the used master
                            sample's stamp: in lockstep the sim-time age of the master
                            input) and master_states_received
    in   /clock             rosgraph_msgs/Clock, lockstep runs only
    in   /master/state      MasterState (best effort), source tablis only: the newest one
                            is pushed into the source, which the cycle polls

Service: ``~/calibrate`` (std_srvs/Trigger): the current input becomes the
operator's initial pose (refused, with the reason, without fresh input).

Parameters: source (scenario | replay | tablis), scenario (config/scenarios
name or YAML path), replay_file (CSV, MCAP or bag directory), replay_speed,
replay_topic, robot (its initial pose is where retargeting starts), rate_hz,
status_rate_hz, ``tablis.*`` (:class:`TablisSourceConfig`: waist_height_m,
head_above_waist_m, com_max_speed_mps) and ``tracker.*`` (:class:`TrackerConfig`: scale,
countdown_s, blend_s, input_timeout_s, teleport_distance_m,
max_tracker_speed_mps, swap_guard, swap_margin_m, lift_force_n, land_force_n).

Timing: with ``use_sim_time`` (lockstep) exactly one sample per control
period (``1/rate_hz`` of sim time, periods at whole multiples of it): a /clock
message at a period's time (within 1 % of a period: a sim clock computed in
floating point is put on the grid) triggers the cycle, stamped with exactly
that time, so downstream stages match stamps; other /clock messages (finer
sim steps, repeats) are ignored; a clock that goes back (sim restart)
restarts the tracker. Otherwise a wall-rate timer at ``rate_hz`` stamps with
ROS time. The source and tracker time is the time since the first cycle
(:class:`~tablis_teleop.core.stages.tracker.TrackerStage`). Source tablis:
the cycle runs on this node's clock (the slave's); the master state it uses
is, with the emulated link in sim time (``lockstep.link_mode`` sim), the
newest one the link delivered by t — the cycle waits until no later one can
still be due (:class:`~tablis_teleop.core.network.sim_link.SimLink`; the
master's states come every ``master_state_period_s``); otherwise (wall-time
link, realtime) the newest one received. A master stream that stops is a
dropout.

Bad input (the tracker core): non-finite or non-unit poses, negative forces
and trackers jumping > 0.3 m are rejected (counted, throttled warning) and
the last targets repeated; no valid input for > input_timeout_s holds the
targets with both feet's intent LANDED (status ``dropout``) and their
``held_s`` counting the dropout (balance_assist takes its safe stance between
the robot's feet once it passes the assist's input timeout); a crossed
left/right pair is swapped back. A bad scenario or recording is a
configuration error at start (exit 2) naming the file and line or record.

Mode hook: :meth:`OperatorTrackerNode.apply_teleop_mode` maps SetTeleopMode
IDLE / SYNC / HOLD / ESTOP onto the tracker, for whoever serves /teleop/set_mode.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.publisher import Publisher
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger
from tablis_interfaces.msg import MasterState, WholeBodyTargets
from tablis_interfaces.srv import SetTeleopMode

from tablis_teleop.conversions import append_stage, header, ns_from_time
from tablis_teleop.core.config import param
from tablis_teleop.core.kinematics.robot_model import DEFAULT_ROBOT, load_robot
from tablis_teleop.core.kinematics.whole_body_ik import targets_from_posture
from tablis_teleop.core.lockstep import Cycle, Exact, Inbox, Latest
from tablis_teleop.core.network.profiles import Direction
from tablis_teleop.core.operator.source import SOURCE_KINDS, make_source
from tablis_teleop.core.operator.tablis_source import TablisSource, TablisSourceConfig
from tablis_teleop.core.operator.tracker import (
    OperatorTracker,
    TrackerConfig,
    TrackerMode,
    TrackerOutput,
    TrackerPhase,
)
from tablis_teleop.core.stages.tracker import TrackerStage, TrackerStageOutput
from tablis_teleop.nodes.base import RELIABLE_QOS, RejectionCounter, run_node, wall_ns
from tablis_teleop.nodes.lockstep import (
    LockstepConfig,
    LockstepPump,
    is_lockstep,
    link_input_qos,
    release_sim_clock,
    remote_rule,
    stream_qos,
)
from tablis_teleop.nodes.messaging import publisher, subscribe
from tablis_teleop.nodes.params import declare_params
from tablis_teleop.topics import CLOCK, MASTER_STATE, OPERATOR_STATUS, OPERATOR_TARGETS
from tablis_teleop.wire import from_msg, to_msg

TARGETS_TOPIC = OPERATOR_TARGETS
STATUS_TOPIC = OPERATOR_STATUS
CLOCK_TOPIC = CLOCK
MASTER_STATE_TOPIC = MASTER_STATE
_MODES = {
    SetTeleopMode.Request.IDLE: TrackerMode.IDLE,
    SetTeleopMode.Request.SYNC: TrackerMode.SYNC,
    SetTeleopMode.Request.HOLD: TrackerMode.HOLD,
    SetTeleopMode.Request.ESTOP: TrackerMode.HOLD,
}


@dataclass(frozen=True)
class OperatorTrackerNodeConfig:
    """Parameters of the operator_tracker node."""

    source: str = param("scenario", "where operator samples come from", choices=SOURCE_KINDS)
    scenario: str = param("standing_idle", "config/scenarios/<name>.yaml or a path")
    replay_file: str = param("", "CSV / MCAP tracker recording or bag directory (source replay)")
    replay_speed: float = param(1.0, "replay speed factor", lo=0.01, hi=100.0)
    replay_topic: str = param("", "MCAP topic to replay ('' = the only tracker channel)")
    robot: str = param(DEFAULT_ROBOT, "robot YAML: config/robots/<name>.yaml or a path")
    rate_hz: float = param(500.0, "control rate (Hz)", lo=1.0, hi=2000.0)
    status_rate_hz: float = param(10.0, "status publish rate (Hz)", lo=0.1, hi=100.0)
    master_state_period_s: float = param(
        0.002, "source tablis: the master's MasterState period (s)", lo=0.0005, hi=1.0
    )
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    tablis: TablisSourceConfig = field(default_factory=TablisSourceConfig)
    lockstep: LockstepConfig = field(default_factory=LockstepConfig)


CONFIG = OperatorTrackerNodeConfig


def preflight(config: OperatorTrackerNodeConfig) -> None:
    """Orchestrator hook before any node starts: a recorded source must load.

    Raises the source's ConfigError (file, line, reason). Live sources
    (tablis) have nothing to check before they run.
    """
    if config.source in ("scenario", "replay"):
        make_source(config.source, scenario=config.scenario, replay_file=config.replay_file,
                    replay_speed=config.replay_speed, replay_topic=config.replay_topic,
                    tablis=config.tablis, source_name="operator_tracker parameters")  # fmt: skip


class OperatorTrackerNode(Node):
    """See module docstring."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("operator_tracker", **kwargs)
        self.config = c = declare_params(self, OperatorTrackerNodeConfig).config
        self.source = make_source(
            c.source,
            scenario=c.scenario,
            replay_file=c.replay_file,
            replay_speed=c.replay_speed,
            replay_topic=c.replay_topic,
            tablis=c.tablis,
            source_name=f"node {self.get_name()} parameters",
        )
        robot = load_robot(c.robot)
        self.tracker = OperatorTracker(targets_from_posture(robot, robot.q_initial), c.tracker)
        self.stage = TrackerStage(self.tracker, self.source)
        self.rejections = RejectionCounter(self, "operator samples")
        self._period_ns = round(1e9 / c.rate_hz)
        self._status_every = max(1, round(c.rate_hz / c.status_rate_hz))
        self._last_out: TrackerOutput | None = None
        self._last_msg: WholeBodyTargets | None = None
        self.master_age_s = float("nan")  # this cycle's stamp − the used master sample's stamp
        self.master_states_received = 0
        self._tablis = self.source if isinstance(self.source, TablisSource) else None
        self.lockstep = is_lockstep(self)
        release_sim_clock(self)  # stamps come from the inputs
        qos = stream_qos(self)
        self._pub = publisher(self, WholeBodyTargets, TARGETS_TOPIC, qos)
        self._status_pub = publisher(self, DiagnosticArray, STATUS_TOPIC, RELIABLE_QOS)
        self._calibrate_srv = self.create_service(Trigger, "~/calibrate", self._on_calibrate)
        self.pump = LockstepPump(
            self, self._make_inbox(), self._run,
            c.lockstep.deadlock_guard_s if self.lockstep else None,
            {"clock": CLOCK_TOPIC, "master_state": MASTER_STATE_TOPIC},
        )  # fmt: skip
        if self._tablis is not None:
            self._master_sub = subscribe(self,
                MasterState, MASTER_STATE_TOPIC, self._on_master_state, link_input_qos(self),
            )  # fmt: skip
        if self.lockstep:
            self._clock_sub = subscribe(self, Clock, CLOCK_TOPIC, self._on_clock, qos)
        else:
            self._timer = self.create_timer(1.0 / c.rate_hz, self._on_timer)
        self.get_logger().info(
            f"{self.source.description}; robot {robot.config.name}; "
            f"{'lockstep on /clock' if self.lockstep else 'realtime'} at {c.rate_hz:g} Hz; "
            f"countdown {c.tracker.countdown_s:g} s, scale {c.tracker.scale:g}"
        )

    def _make_inbox(self) -> Inbox:
        rules: dict = {"clock": Exact(self._period_ns) if self.lockstep else Latest()}
        if self._tablis is not None:
            period_ns = round(self.config.master_state_period_s * 1e9)
            rules["master_state"] = remote_rule(
                self, self.config.lockstep, MASTER_STATE_TOPIC, Direction.FORWARD, period_ns
            )
        return Inbox("clock", rules)

    @property
    def _t0_ns(self) -> int | None:
        return self.stage.t0_ns

    @property
    def _last_ns(self) -> int | None:
        return self.stage.last_ns

    # ------------------------------------------------------------------ inputs
    def _on_master_state(self, msg: MasterState) -> None:
        self.master_states_received += 1
        state = from_msg(msg)
        self.pump.put("master_state", state.stamp_ns, state)

    # ------------------------------------------------------------------ timing
    def _on_timer(self) -> None:
        now_ns = self.get_clock().now().nanoseconds
        master = self.pump.inbox.latest("master_state") if self._tablis is not None else None
        self._cycle(now_ns, master)

    def _on_clock(self, msg: Clock) -> None:
        t_ns = ns_from_time(msg.clock)
        # Control periods are whole multiples of the period in sim time; 1 % slack
        # absorbs a sim clock computed in floating point.
        period = (t_ns + self._period_ns // 100) // self._period_ns
        grid_ns = period * self._period_ns
        if abs(t_ns - grid_ns) > self._period_ns // 100:
            return  # a finer sim step
        last = self.pump.inbox.last_ns
        if last is not None and grid_ns < last:
            self.get_logger().warning(f"/clock went back to {t_ns} ns: restarting the tracker")
            self.pump.reset(self._make_inbox())
        self.pump.put("clock", grid_ns, None)

    def _run(self, cycle: Cycle) -> None:
        if cycle.repeat:
            if self._last_msg is not None:
                self._publish(self._pub, self._last_msg)
            return
        self._cycle(cycle.t_ns, cycle.inputs.get("master_state"))

    def _cycle(self, stamp_ns: int, master_state) -> None:
        trace = append_stage((), self.get_name(), 0, wall_ns(), stamp_ns)
        result: TrackerStageOutput = self.stage.cycle(stamp_ns, master_state, trace)
        out = result.out
        self.master_age_s = result.master_age_s
        if out.rejection is not None:
            self.rejections.reject(out.rejection)
        self._log_transition(out)
        self._last_out = out
        self._last_msg = to_msg(out.targets)
        self._publish(self._pub, self._last_msg)
        if (self.stage.seq - 1) % self._status_every == 0:
            self._publish_status(stamp_ns, result.t_s, out)

    def _publish(self, publisher: Publisher, msg: object) -> None:
        try:
            publisher.publish(msg)
        except Exception:
            # SIGINT/SIGTERM shut the context down between two bytecodes of this
            # 500 Hz callback; only then is a failed publish expected.
            if self.context.ok():
                raise

    # ----------------------------------------------------------------- services
    def _on_calibrate(
        self, _request: Trigger.Request, response: Trigger.Response
    ) -> Trigger.Response:
        if self._last_ns is None or self._t0_ns is None:
            response.success, response.message = False, "no control cycle has run yet"
        else:
            t_s = (self._last_ns - self._t0_ns) * 1e-9
            response.success, response.message = self.tracker.calibrate(t_s)
        self.get_logger().info(f"calibrate: {response.message}")
        return response

    def apply_teleop_mode(self, mode: int) -> bool:
        """Apply a SetTeleopMode mode (ESTOP holds); False for options the tracker ignores."""
        if mode not in _MODES or self._last_ns is None or self._t0_ns is None:
            return False
        self.tracker.set_mode(_MODES[mode], (self._last_ns - self._t0_ns) * 1e-9)
        return True

    # ------------------------------------------------------------------- status
    def _log_transition(self, out: TrackerOutput) -> None:
        last = self._last_out
        if last is None or out.phase != last.phase:
            self.get_logger().info(f"phase {out.phase.name.lower()}")
        if last is not None and out.dropout != last.dropout and out.phase == TrackerPhase.SYNC:
            self.get_logger().warning(
                "operator input lost: holding" if out.dropout else "operator input back: resuming"
            )

    def _publish_status(self, stamp_ns: int, t_s: float, out: TrackerOutput) -> None:
        values = {
            "phase": out.phase.name.lower(),
            "countdown_remaining_s": f"{out.countdown_remaining_s:.3f}",
            "blend_ratio": f"{out.blend_ratio:.3f}",
            "dropout": str(out.dropout).lower(),
            "input_age_s": f"{out.input_age_s:.3f}",
            **{f"rejected_{kind}": str(count) for kind, count in out.rejected.items()},
            "hands_swapped": str(out.hands_swapped).lower(),
            "feet_swapped": str(out.feet_swapped).lower(),
            "source": self.source.description,
            "source_finished": str(self.source.finished(t_s)).lower(),
            "seq": str(self.stage.seq),
        }
        if self._tablis is not None:
            values["master_sample_age_s"] = f"{self.master_age_s:.4f}"
            values["master_states_received"] = str(self.master_states_received)
        warn = out.dropout or out.hands_swapped or out.feet_swapped or out.rejection is not None
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if warn else DiagnosticStatus.OK,
            name=self.get_name(),
            message=f"{values['phase']}{', dropout' if out.dropout else ''}",
            hardware_id=self.config.source,
            values=[KeyValue(key=k, value=v) for k, v in values.items()],
        )
        self._publish(self._status_pub, DiagnosticArray(header=header(stamp_ns), status=[status]))


def main(args: list[str] | None = None) -> int:
    """Process entry point."""
    return run_node(OperatorTrackerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
