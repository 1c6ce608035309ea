"""balance_assist: the bipedal dynamics assist (thesis ch. 3) between operator and IK.

Topics:
    in   /operator/targets            WholeBodyTargets, operator intent (world frame)
    in   /slave/whole_body_command    WholeBodyCommand: its zmp_ref (smoothed command of the
                                      previous cycle; flow step 8 feedback)
    in   /slave/sensors               SlaveSensors: foot contacts
    in   /slave/stabilizer_state      StabilizerState: measured ZMP, from the sole wrenches at
                                      the commanded sole poses (the assist's world; the
                                      simulator's world ZMP drifts off it when the robot
                                      slides)
    in   /slave/floor_heights         FloorHeights (optional; floor under each foot)
    out  /slave/assisted_targets      WholeBodyTargets: COM/feet made dynamically feasible
    out  /slave/balance_state         BalanceState: PSR, DCM, extended DCM, CCM, ZMPs, feet

Rate: one cycle per operator sample (500 Hz), stamped like the sample, the
cycle of :class:`~tablis_teleop.core.stages.assist.AssistStage`. Lockstep
(``use_sim_time``): the cycle of the targets of t takes the sensor sample of
t (foot contacts), the IK command and the stabilizer state of t - P (the
previous cycle's smoothed ZMP reference and measured ZMP) and, with
``use_floor_heights``, the floor heights of t — never older ones
(:mod:`tablis_teleop.nodes.lockstep`; the deadlock guard ends the run when
one does not come). Realtime: the newest of each, and a watchdog on the node
clock at ``rate_hz`` runs the no-input cycle when samples stop (COM back to
the middle of both feet, both feet land, after the core's input timeout).
Samples the tracker marks as held (``held_s``: its dropout) longer than that
timeout get the same safe stance, centred between the robot's feet.

Parameters: limit_mode (none | lpf_only | dcm_ccm_lpf: the Fig 3.11-3.13
ablation), unknown_terrain, rate_hz, watchdog_periods, use_floor_heights,
lockstep.deadlock_guard_s, and every
BalanceConfig field under ``balance.`` (sole size from the robot layer,
config/params/robots/<robot>.yaml). Live: limit_mode, unknown_terrain, and the
terrain settings balance.max_landing_speed_mps (V_f_max, 0.4 m/s),
balance.com_cutoff_hz (extra COM low-pass, 1.0 Hz) and their unknown-terrain
values balance.unknown_terrain_landing_speed_mps (0.1 m/s) and
balance.unknown_terrain_com_cutoff_hz (0.4 Hz); other balance.* changes take
effect at the next start.

Bad input: non-finite or out-of-order operator samples, unusable targets are
rejected (counted in BalanceState.rejected_inputs, throttled warning) and the
last assisted targets are published again with the new stamp; bad feedback
(NaN ZMP, floor heights) is dropped and counted by the core. The output is
always finite and obeys the PSR rule.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from rclpy.node import Node
from tablis_interfaces.msg import (
    BalanceState,
    FloorHeights,
    SlaveSensors,
    StabilizerState,
    WholeBodyCommand,
    WholeBodyTargets,
)

from tablis_teleop.conversions import append_stage, ns_from_time, xyz
from tablis_teleop.core.balance.assist import BalanceConfig
from tablis_teleop.core.balance.com_limiter import LimitMode
from tablis_teleop.core.config import param
from tablis_teleop.core.lockstep import NS_PER_S, Cycle, Exact, Inbox, Latest
from tablis_teleop.core.stages.assist import AssistOutput, AssistStage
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
from tablis_teleop.topics import (
    OPERATOR_TARGETS,
    SLAVE_ASSISTED_TARGETS,
    SLAVE_BALANCE_STATE,
    SLAVE_FLOOR_HEIGHTS,
    SLAVE_SENSORS,
    SLAVE_STABILIZER_STATE,
    SLAVE_WHOLE_BODY_COMMAND,
)
from tablis_teleop.wire import from_msg, to_msg

OPERATOR_TOPIC = OPERATOR_TARGETS
COMMAND_TOPIC = SLAVE_WHOLE_BODY_COMMAND
SENSORS_TOPIC = SLAVE_SENSORS
STABILIZER_TOPIC = SLAVE_STABILIZER_STATE
FLOOR_TOPIC = SLAVE_FLOOR_HEIGHTS
ASSISTED_TOPIC = SLAVE_ASSISTED_TARGETS
STATE_TOPIC = SLAVE_BALANCE_STATE


@dataclass(frozen=True)
class BalanceAssistNodeConfig:
    """Parameters of the balance_assist node."""

    limit_mode: str = param("dcm_ccm_lpf", "COM limit variant (ablation)",
                            choices=tuple(m.value for m in LimitMode))  # fmt: skip
    unknown_terrain: bool = param(False, "unknown-terrain mode (landing 0.1 m/s, COM 0.4 Hz)")
    rate_hz: float = param(500.0, "control rate of the watchdog (Hz)", lo=10.0, hi=2000.0)
    # Well above realtime jitter: a late sample stamped before a watchdog cycle
    # would be out of order and rejected.
    watchdog_periods: float = param(25.0, "no sample for this many periods: no-input cycle",
                                    lo=1.5, hi=1000.0)  # fmt: skip
    use_floor_heights: bool = param(False, "take /slave/floor_heights of each cycle")
    balance: BalanceConfig = field(default_factory=BalanceConfig)
    lockstep: LockstepConfig = field(default_factory=LockstepConfig)


CONFIG = BalanceAssistNodeConfig


class BalanceAssistNode(Node):
    """See module docstring."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("balance_assist", **kwargs)
        self.params = declare_params(self, BalanceAssistNodeConfig)
        c = self.params.config
        period_ns = round(1e9 / c.rate_hz)
        self.period_ns = period_ns
        self.stage = AssistStage(c.balance, period_ns, c.limit_mode, c.unknown_terrain)
        self.assist = self.stage.assist
        self.params.on_change(self._on_params)
        self.rejections = RejectionCounter(self, "operator targets")
        self.lockstep = is_lockstep(self)
        release_sim_clock(self)  # stamps come from the inputs
        same = Exact(period_ns) if self.lockstep else Latest()
        previous = Exact(period_ns, lag_ns=period_ns) if self.lockstep else Latest()
        rules = {"targets": same, "command": previous, "sensors": same, "stabilizer": previous}
        if c.use_floor_heights:
            rules["floors"] = same
        self.inbox = Inbox("targets", rules)
        topics = {"targets": OPERATOR_TOPIC, "command": COMMAND_TOPIC,
                  "sensors": SENSORS_TOPIC, "stabilizer": STABILIZER_TOPIC,
                  "floors": FLOOR_TOPIC}  # fmt: skip
        guard_s = c.lockstep.deadlock_guard_s if self.lockstep else None
        self.pump = LockstepPump(self, self.inbox, self._run, guard_s, topics)
        self._received_ns = 0
        self._last_msg: WholeBodyTargets | None = None
        self._seq = 0
        qos = stream_qos(self)
        self._out = publisher(self, WholeBodyTargets, ASSISTED_TOPIC, qos)
        self._state = publisher(self, BalanceState, STATE_TOPIC, qos)
        self._subs = [
            subscribe(self, WholeBodyTargets, OPERATOR_TOPIC, self._on_targets, qos),
            subscribe(self, WholeBodyCommand, COMMAND_TOPIC, self._on_command, qos),
            subscribe(self, SlaveSensors, SENSORS_TOPIC, self._on_sensors, qos),
            subscribe(self, StabilizerState, STABILIZER_TOPIC, self._on_stabilizer, qos),
        ]
        if c.use_floor_heights:
            self._subs.append(subscribe(self, FloorHeights, FLOOR_TOPIC, self._on_floor, qos))
        if not self.lockstep:
            self._watchdog = self.create_timer(1.0 / c.rate_hz, self._on_watchdog)
        self.get_logger().info(f"COM limit {c.limit_mode}, unknown terrain {c.unknown_terrain}")

    def _on_params(self, config: BalanceAssistNodeConfig) -> None:
        self.assist.set_limit_mode(config.limit_mode)
        self.assist.set_unknown_terrain_mode(config.unknown_terrain)
        b = config.balance
        self.assist.set_terrain_parameters(b.max_landing_speed_mps, b.com_cutoff_hz,
                                           b.unknown_terrain_landing_speed_mps,
                                           b.unknown_terrain_com_cutoff_hz)  # fmt: skip

    # --- inputs -----------------------------------------------------------------
    def _on_targets(self, msg: WholeBodyTargets) -> None:
        self._received_ns = wall_ns()
        data = from_msg(msg)
        self.pump.put("targets", data.stamp_ns, data)

    def _on_command(self, msg: WholeBodyCommand) -> None:
        self.pump.put("command", ns_from_time(msg.header.stamp), xyz(msg.zmp_ref))

    def _on_sensors(self, msg: SlaveSensors) -> None:
        contacts = (bool(msg.left_foot.in_contact), bool(msg.right_foot.in_contact))
        self.pump.put("sensors", ns_from_time(msg.header.stamp), contacts)

    def _on_stabilizer(self, msg: StabilizerState) -> None:
        zmp = xyz(msg.zmp_measured) if msg.zmp_measured_valid else None
        self.pump.put("stabilizer", ns_from_time(msg.header.stamp), zmp)

    def _on_floor(self, msg: FloorHeights) -> None:
        self.pump.put("floors", ns_from_time(msg.header.stamp), from_msg(msg))

    # --- cycles -----------------------------------------------------------------
    def _run(self, cycle: Cycle) -> None:
        if cycle.repeat:
            if self._last_msg is not None:
                self._out.publish(self._last_msg)
            return
        i = cycle.inputs
        out = self.stage.cycle(cycle.t_ns, i["targets"], i["command"], i["stabilizer"],
                               i["sensors"], i.get("floors"))  # fmt: skip
        self._publish(out, self._received_ns)

    def _on_watchdog(self) -> None:
        now_ns = self.get_clock().now().nanoseconds
        c = self.params.config
        last_ns = self.stage.last_ns
        if last_ns is None or (now_ns - last_ns) / NS_PER_S < c.watchdog_periods / c.rate_hz:
            return
        i = {name: self.inbox.latest(name) for name in self.inbox.inputs}
        out = self.stage.cycle_without_input(now_ns, i["command"], i["stabilizer"],
                                             i["sensors"], i.get("floors"))  # fmt: skip
        self._publish(out, wall_ns())

    def _publish(self, out: AssistOutput, received_ns: int) -> None:
        if out.rejection is not None:
            self.rejections.reject(out.rejection)
        targets = out.targets
        if targets is None:
            return
        self._seq += 1
        trace = append_stage(
            targets.trace, self.get_name(), received_ns, wall_ns(), targets.stamp_ns
        )
        self._last_msg = to_msg(replace(targets, seq=self._seq, trace=trace))
        self._out.publish(self._last_msg)
        if out.state is not None:
            balance = replace(out.state.to_balance_state(targets.stamp_ns), trace=trace,
                              rejected_inputs=self.rejections.count)  # fmt: skip
            self._state.publish(to_msg(balance))


def main(args: list[str] | None = None) -> int:
    """Process entry point."""
    return run_node(BalanceAssistNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
