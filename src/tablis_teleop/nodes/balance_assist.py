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

Rate: one cycle per operator sample (500 Hz), stamped like the sample (lockstep
stages match stamps); a watchdog on the node clock at ``rate_hz`` runs the
no-input cycle when samples stop (COM back to the middle of both feet, both
feet land, after the core's input timeout). Samples the tracker marks as held
(``held_s``: its dropout) longer than that timeout get the same safe stance,
centred between the robot's feet.

Parameters: limit_mode (none | lpf_only | dcm_ccm_lpf: the Fig 3.11-3.13
ablation), unknown_terrain, rate_hz, watchdog_periods, and every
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

import numpy as np
from rclpy.node import Node
from tablis_interfaces.msg import (
    BalanceState,
    FloorHeights,
    SlaveSensors,
    StabilizerState,
    WholeBodyCommand,
    WholeBodyTargets,
)

from tablis_teleop.conversions import append_stage, from_msg, to_msg, xyz
from tablis_teleop.core import types as ct
from tablis_teleop.core.balance.assist import BalanceAssist, BalanceConfig, MeasuredContacts
from tablis_teleop.core.balance.com_limiter import LimitMode
from tablis_teleop.core.config import param
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.nodes.base import STREAM_QOS, RejectionCounter, run_node, wall_ns
from tablis_teleop.nodes.params import declare_params

OPERATOR_TOPIC = "/operator/targets"
COMMAND_TOPIC = "/slave/whole_body_command"
SENSORS_TOPIC = "/slave/sensors"
STABILIZER_TOPIC = "/slave/stabilizer_state"
FLOOR_TOPIC = "/slave/floor_heights"
ASSISTED_TOPIC = "/slave/assisted_targets"
STATE_TOPIC = "/slave/balance_state"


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
    balance: BalanceConfig = field(default_factory=BalanceConfig)


CONFIG = BalanceAssistNodeConfig


class BalanceAssistNode(Node):
    """See module docstring."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("balance_assist", **kwargs)
        self.params = declare_params(self, BalanceAssistNodeConfig)
        c = self.params.config
        self.assist = BalanceAssist(c.balance)
        self.assist.set_limit_mode(c.limit_mode)
        self.assist.set_unknown_terrain_mode(c.unknown_terrain or c.balance.unknown_terrain_mode)
        self.params.on_change(self._on_params)
        self.rejections = RejectionCounter(self, "operator targets")
        self._zmp_ref: np.ndarray | None = None
        self._measured_zmp: np.ndarray | None = None
        self._wrenches: tuple[bool, bool] | None = None
        self._floors: ct.FloorHeights | None = None
        self._last_output: ct.WholeBodyTargets | None = None
        self._last_t_s: float | None = None
        self._seq = 0
        self._out = self.create_publisher(WholeBodyTargets, ASSISTED_TOPIC, STREAM_QOS)
        self._state = self.create_publisher(BalanceState, STATE_TOPIC, STREAM_QOS)
        self._subs = [
            self.create_subscription(
                WholeBodyTargets, OPERATOR_TOPIC, self._on_targets, STREAM_QOS
            ),
            self.create_subscription(WholeBodyCommand, COMMAND_TOPIC, self._on_command, STREAM_QOS),
            self.create_subscription(SlaveSensors, SENSORS_TOPIC, self._on_sensors, STREAM_QOS),
            self.create_subscription(
                StabilizerState, STABILIZER_TOPIC, self._on_stabilizer, STREAM_QOS
            ),
            self.create_subscription(FloorHeights, FLOOR_TOPIC, self._on_floor, STREAM_QOS),
        ]
        self._watchdog = self.create_timer(1.0 / c.rate_hz, self._on_watchdog)
        self.get_logger().info(f"COM limit {c.limit_mode}, unknown terrain {c.unknown_terrain}")

    def _on_params(self, config: BalanceAssistNodeConfig) -> None:
        self.assist.set_limit_mode(config.limit_mode)
        self.assist.set_unknown_terrain_mode(config.unknown_terrain)
        b = config.balance
        self.assist.set_terrain_parameters(b.max_landing_speed_mps, b.com_cutoff_hz,
                                           b.unknown_terrain_landing_speed_mps,
                                           b.unknown_terrain_com_cutoff_hz)  # fmt: skip

    # --- feedback ---------------------------------------------------------------
    def _on_command(self, msg: WholeBodyCommand) -> None:
        self._zmp_ref = xyz(msg.zmp_ref)

    def _on_sensors(self, msg: SlaveSensors) -> None:
        self._wrenches = (bool(msg.left_foot.in_contact), bool(msg.right_foot.in_contact))

    def _on_stabilizer(self, msg: StabilizerState) -> None:
        self._measured_zmp = xyz(msg.zmp_measured) if msg.zmp_measured_valid else None

    def _on_floor(self, msg: FloorHeights) -> None:
        self._floors = from_msg(msg)

    def _contacts(self) -> MeasuredContacts | None:
        if self._wrenches is None and self._floors is None:
            return None
        left, right = self._wrenches if self._wrenches is not None else (True, True)
        f = self._floors
        return MeasuredContacts(
            right_in_contact=right, left_in_contact=left,
            right_floor_height_m=f.right_floor_height_m if f else 0.0,
            left_floor_height_m=f.left_floor_height_m if f else 0.0,
        )  # fmt: skip

    # --- cycles -----------------------------------------------------------------
    def _dt_s(self, t_s: float) -> float:
        period_s = 1.0 / self.params.config.rate_hz
        return period_s if self._last_t_s is None else max(t_s - self._last_t_s, 1e-6)

    def _on_targets(self, msg: WholeBodyTargets) -> None:
        received_ns = wall_ns()
        data = from_msg(msg)
        t_s = data.stamp_ns * 1e-9
        try:
            assisted, state = self.assist.step(
                t_s, self._dt_s(t_s), data, self._zmp_ref, self._measured_zmp, self._contacts()
            )
        except InputRejected as exc:
            self.rejections.reject(exc)
            if self._last_output is not None and (self._last_t_s is None or t_s > self._last_t_s):
                self._last_t_s = t_s
                held = replace(self._last_output, stamp_ns=data.stamp_ns, trace=data.trace)
                self._publish(held, None, received_ns)
            return
        self._last_t_s = t_s
        self._publish(replace(assisted, stamp_ns=data.stamp_ns, trace=data.trace), state,
                      received_ns)  # fmt: skip

    def _on_watchdog(self) -> None:
        now_ns = self.get_clock().now().nanoseconds
        c = self.params.config
        if (
            self._last_t_s is None
            or now_ns * 1e-9 - self._last_t_s < c.watchdog_periods / c.rate_hz
        ):
            return
        t_s = now_ns * 1e-9
        try:
            assisted, state = self.assist.step_without_input(
                t_s, self._dt_s(t_s), self._zmp_ref, self._measured_zmp, self._contacts()
            )
        except InputRejected as exc:
            self.rejections.reject(exc)
            return
        self._last_t_s = t_s
        self._publish(replace(assisted, stamp_ns=now_ns, trace=()), state, wall_ns())

    def _publish(self, targets: ct.WholeBodyTargets, state, received_ns: int) -> None:
        self._seq += 1
        self._last_output = targets
        trace = append_stage(
            targets.trace, self.get_name(), received_ns, wall_ns(), targets.stamp_ns
        )
        self._out.publish(to_msg(replace(targets, seq=self._seq, trace=trace)))
        if state is not None:
            balance = replace(state.to_balance_state(targets.stamp_ns), trace=trace,
                              rejected_inputs=self.rejections.count)  # fmt: skip
            self._state.publish(to_msg(balance))


def main(args: list[str] | None = None) -> int:
    """Process entry point."""
    return run_node(BalanceAssistNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
