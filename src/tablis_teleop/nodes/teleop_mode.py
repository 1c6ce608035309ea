"""teleop_mode: the slave side's mode manager (IDLE / SYNC / HOLD / ESTOP + options).

Run: ``python -m tablis_teleop.nodes.teleop_mode``.

Topics and services:
    srv  /teleop/set_mode   tablis_interfaces/srv/SetTeleopMode: request a state or switch an
                            option (DUAL_ARM, UNKNOWN_TERRAIN); the answer says whether it was
                            accepted, why not, and the mode after it
    out  /teleop/mode       TeleopMode (reliable, transient local, depth 1): at start and after
                            every request; consumers read the mode from here
    in   /slave/sensors     SlaveSensors: the hand wrenches, for the carrying guard (read on
                            demand, see below)
    in   /clock             rosgraph_msgs/Clock, lockstep runs only (read on demand)

The rules are :mod:`tablis_teleop.core.modes`: ESTOP always; not from ESTOP
straight into SYNC; options switched on only in SYNC; DUAL_ARM off (or IDLE,
which drops it) refused while both hands carry a load or while the hand loads
are unknown (no sensor sample within ``sensor_timeout_s`` of node time).

UNKNOWN_TERRAIN is applied here: the ``unknown_terrain`` parameter of the
``balance_node`` (balance_assist) is set through its standard parameter
service, which switches its landing speed 0.4 -> 0.1 m/s and its COM cut-off
1.0 -> 0.4 Hz (``balance.unknown_terrain_*``). A change of that option is
accepted only once balance_assist has accepted the parameter; if its
service is not up, refuses, or does not answer within
``parameter_timeout_s`` (wall), the request is refused with that reason and
the mode stays as it was. DUAL_ARM (the IK hand-pair constraint and the
master's grip coupling) is only accepted and published: its consumers read
/teleop/mode. Requests are handled one at a time (the service has its own
callback group; a request waits while an earlier one waits for balance_assist,
whose answer arrives on the default group).

Parameters: initial_state (IDLE | SYNC | HOLD; default SYNC, since the
current graphs follow the operator from the start), state_file, sensor_timeout_s,
balance_node (empty: no balance_assist to configure), parameter_timeout_s,
modes.hand_load_threshold_n.

Restart: with ``state_file`` (the orchestrator gives one in the run
directory) the mode is written there (atomically) at start and after every
accepted change, and a node that starts and finds the file resumes that mode
instead of ``initial_state`` (a mode manager killed in ESTOP comes back in
ESTOP; its published reason says "restored"). A file that cannot be read or
holds no valid mode restores ESTOP, logged as an error: the state before the
restart is unknown. The options are restored as they were; the balance_node's
``unknown_terrain`` parameter is not set again (that node kept it).

Cost: the node acts on requests, so it does not take the 500 Hz sensor
stream (or, in lockstep, /clock) per sample: both are
:class:`~tablis_teleop.nodes.on_demand.OnDemandReader` s, read when a
request comes or a mode is published. Node time is the newest /clock sample
in a lockstep run (``use_sim_time``; rclpy's own /clock subscription is
switched off), the wall clock otherwise; a hand-load sample is too old when
its stamp is more than ``sensor_timeout_s`` behind node time.

Bad input: an unknown mode value is refused with a reason (counted in
TeleopMode.refused_requests); non-finite hand forces count as unknown loads.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from tablis_interfaces.msg import SlaveSensors, TeleopMode
from tablis_interfaces.srv import SetTeleopMode

from tablis_teleop.conversions import ns_from_time, to_msg
from tablis_teleop.core import types as ct
from tablis_teleop.core.config import param
from tablis_teleop.core.errors import TeleopError
from tablis_teleop.core.modes import (
    ModeConfig,
    ModeDecision,
    ModeMachine,
    ModeStatus,
    hand_loads_n,
    status_from_mapping,
    status_to_mapping,
)
from tablis_teleop.nodes.base import run_node
from tablis_teleop.nodes.lockstep import is_lockstep, release_sim_clock
from tablis_teleop.nodes.on_demand import OnDemandReader, helper_node
from tablis_teleop.nodes.params import declare_params
from tablis_teleop.topics import CLOCK, SLAVE_SENSORS, TELEOP_MODE, TELEOP_SET_MODE

SET_MODE_SERVICE = TELEOP_SET_MODE
MODE_TOPIC = TELEOP_MODE
SENSORS_TOPIC = SLAVE_SENSORS
UNKNOWN_TERRAIN_PARAMETER = "unknown_terrain"
MODE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)  # fmt: skip


@dataclass(frozen=True)
class TeleopModeConfig:
    """Parameters of the teleop_mode node."""

    initial_state: str = param("SYNC", "state at start", choices=("IDLE", "SYNC", "HOLD"))
    state_file: str = param("", "the mode is kept here across a restart ('' = nowhere)")
    sensor_timeout_s: float = param(0.5, "hand loads unknown after this (node time, s)",
                                    lo=0.001, hi=60.0)  # fmt: skip
    balance_node: str = param("balance_assist", "node whose unknown_terrain is set ('' = none)")
    parameter_timeout_s: float = param(2.0, "wait for balance_assist's answer (wall, s)",
                                       lo=0.01, hi=60.0)  # fmt: skip
    modes: ModeConfig = field(default_factory=ModeConfig)


CONFIG = TeleopModeConfig


class TeleopModeNode(Node):
    """See module docstring."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("teleop_mode", **kwargs)
        self.config = declare_params(self, TeleopModeConfig).config
        c = self.config
        status, start_reason = self._start_status()
        self.machine = ModeMachine(c.modes, status)
        self.accepted_changes = 0
        self.keep_failures = 0  # state_file writes that failed
        self.refused_requests = 0
        # On-demand readers (module doc): rclpy's /clock subscription goes.
        self.lockstep = is_lockstep(self)
        release_sim_clock(self)
        self._readers = helper_node(self)
        self._sensors = OnDemandReader(self._readers, SlaveSensors, SENSORS_TOPIC)
        self._clock_reader = (
            OnDemandReader(self._readers, ClockMsg, CLOCK) if self.lockstep else None
        )
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._balance = AsyncParameterClient(self, c.balance_node) if c.balance_node else None
        self._pub = self.create_publisher(TeleopMode, MODE_TOPIC, MODE_QOS)
        self.create_service(SetTeleopMode, SET_MODE_SERVICE, self._on_set_mode,
                            callback_group=MutuallyExclusiveCallbackGroup())  # fmt: skip
        self._keep()
        self._publish(start_reason, refused=False)
        self.get_logger().info(f"{start_reason}; balance node {c.balance_node or '-'}")

    # ------------------------------------------------------------------ restart
    def _start_status(self) -> tuple[ModeStatus, str]:
        """The kept mode if the state file exists (a restart), else ``initial_state``."""
        c = self.config
        path = Path(c.state_file) if c.state_file else None
        if path is None or not path.exists():
            return ModeStatus(ct.TeleopState[c.initial_state]), f"start in {c.initial_state}"
        try:
            status = status_from_mapping(json.loads(path.read_text(encoding="utf-8")), str(path))
        except (OSError, ValueError, TeleopError) as exc:
            self.get_logger().error(f"kept mode unreadable ({exc}): ESTOP until asked otherwise")
            return ModeStatus(ct.TeleopState.ESTOP), "restored ESTOP (kept mode unreadable)"
        return status, f"restored {status.state.name} (restart)"

    def _keep(self) -> None:
        """Write the mode to ``state_file`` (a temporary file renamed over it)."""
        if not self.config.state_file:
            return
        path = Path(self.config.state_file)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_name(path.name + ".tmp")
            tmp.write_text(json.dumps(status_to_mapping(self.machine.status)), encoding="utf-8")
            os.replace(tmp, path)
        except OSError as exc:
            # The mode itself still changes; only a restart would not find it.
            self.keep_failures += 1
            self.get_logger().error(f"cannot keep the mode in {path}: {exc} "
                                    f"({self.keep_failures} failures)")  # fmt: skip

    # ------------------------------------------------------------------ input
    def now_ns(self) -> int:
        """Node time: the newest /clock sample in lockstep (0 before one), else wall time."""
        if self._clock_reader is None:
            return self.get_clock().now().nanoseconds
        clock = self._clock_reader.take()
        return 0 if clock is None else ns_from_time(clock.clock)

    def hand_loads(self) -> np.ndarray | None:
        """Latest (left, right) downward hand loads (N), or None if unknown or too old."""
        msg = self._sensors.take()
        if msg is None:
            return None
        stamp_ns = ns_from_time(msg.header.stamp)
        if (self.now_ns() - stamp_ns) * 1e-9 > self.config.sensor_timeout_s:
            return None
        left, right = msg.left_hand.world.force, msg.right_hand.world.force
        return hand_loads_n((left.x, left.y, left.z), (right.x, right.y, right.z))

    # ------------------------------------------------------------------ service
    async def _on_set_mode(self, request, response):
        decision = self.machine.decide(request.mode, request.enable, self.hand_loads())
        if decision.accepted and decision.changed:
            decision = await self._apply_unknown_terrain(decision)
        if decision.accepted:
            self.machine.status = decision.status
            self.accepted_changes += int(decision.changed)
            if decision.changed:
                self._keep()
        else:
            self.refused_requests += 1
            self.get_logger().warning(f"mode request refused: {decision.reason}")
        self._publish(decision.reason, refused=not decision.accepted)
        status = self.machine.status
        response.accepted = decision.accepted
        response.reason = "" if decision.accepted else decision.reason
        response.active_mode = int(status.state)
        response.dual_arm = status.dual_arm
        response.unknown_terrain = status.unknown_terrain
        return response

    async def _apply_unknown_terrain(self, decision: ModeDecision) -> ModeDecision:
        """Set balance_assist's unknown_terrain if ``decision`` changes it; refuse on failure."""
        enable = decision.status.unknown_terrain
        if self._balance is None or enable == self.machine.status.unknown_terrain:
            return decision
        node = self.config.balance_node
        if not self._balance.services_are_ready():
            return self._refusal(f"{node} parameter service not available")
        future = self._balance.set_parameters([Parameter(UNKNOWN_TERRAIN_PARAMETER, value=enable)])
        timer = self.create_timer(self.config.parameter_timeout_s, future.cancel,
                                  clock=self._steady)  # fmt: skip
        try:
            answer = await future
        finally:
            self.destroy_timer(timer)
        if answer is None:
            return self._refusal(
                f"{node} did not answer within {self.config.parameter_timeout_s} s"
            )
        result = answer.results[0]
        if not result.successful:
            return self._refusal(f"{node} refused {UNKNOWN_TERRAIN_PARAMETER}={enable}: "
                                 f"{result.reason}")  # fmt: skip
        return decision

    def _refusal(self, why: str) -> ModeDecision:
        return ModeDecision(False, f"{why}; mode unchanged", self.machine.status, changed=False)

    def _publish(self, reason: str, refused: bool) -> None:
        status = self.machine.status
        self._pub.publish(to_msg(ct.TeleopMode(
            stamp_ns=self.now_ns(), state=status.state,
            dual_arm=status.dual_arm, unknown_terrain=status.unknown_terrain, reason=reason,
            last_request_refused=refused, accepted_changes=self.accepted_changes,
            refused_requests=self.refused_requests,
        )))  # fmt: skip

    def destroy_node(self) -> None:
        """Destroy the on-demand readers' helper node with this one."""
        self._readers.destroy_node()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Process entry point."""
    return run_node(TeleopModeNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
