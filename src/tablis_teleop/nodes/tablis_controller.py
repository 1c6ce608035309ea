"""tablis_controller: the TABLIS master's 1 kHz torque controller (thesis Eq 5.1, ch. 4-5).

Topics:
    in   /master/joint_states          sensor_msgs/JointState (best effort) from tablis_sim:
                                       the 27 joints' positions (rad) and velocities (rad/s)
    in   /slave/limb_wrenches          LimbWrenches (best effort): the slave's hand and foot
                                       wrenches, world axes; absent or stale → no feedback
    in   /slave/floor_heights          FloorHeights: floor under each slave foot; absent → 0 m
    in   /teleop/mode                  TeleopMode (reliable, transient local): while dual_arm
                                       is on, the grips are coupled at the relative pose they
                                       had when it came on (task-oriented mode, thesis 6.4)
    out  /master/joint_torque_command  sensor_msgs/JointState: effort = joint torque (N m),
                                       stamped with the joint state it answers
    out  /master/haptic_state          HapticState: every Eq 5.1 term (every haptic_every cycles;
                                       feedback_age_s -1 until the first slave sample)
    out  /master/state                 MasterState: end-effector poses, odometry, stance
                                       (every state_every cycles; the operator tracker's input)
    out  /master/motor_thermal         MotorThermalState (every thermal_every cycles)
    also /delay/probe/master/{out,back} echoed by the embedded ProbeReflector (thesis Fig 5.3)

Rate: one cycle per joint state (tablis_sim's 1 kHz, sim time in lockstep,
wall time in realtime runs); ``dt`` is the stamp difference clamped to
[0.5, max_dt_periods] x 1/rate_hz. A repeated stamp (the sim waiting for
this node at start-up) is answered with the same command again.

Parameters: description (TABLIS YAML), rate_hz, max_dt_periods,
haptic_every, state_every, thermal_every, and ``controller.*``
(:class:`~tablis_teleop.core.haptics.controller.HapticControllerConfig`: every
term's gains, limits and enable flag, the feedback shaping and timeout, the
virtual floor, thermal derating); live updates are validated and applied
without losing the odometry.

Bad input: a joint state with unknown, missing or non-finite joints, or
with a stamp older than the last, is rejected (counted, throttled warning)
and answered with the safe fallback (the last gravity compensation only),
so lockstep never waits; slave wrenches with NaN, absurd magnitudes or old
stamps are rejected and the last good ones age out (f_slave fades to zero
after controller.slave.timeout_s, never frozen); bad floor heights are
rejected and the last ones kept. The command never exceeds the joint torque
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
from tablis_teleop.conversions import append_stage, from_msg, header, ns_from_time, to_msg
from tablis_teleop.core.config import param
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.haptics.controller import HapticController, HapticControllerConfig
from tablis_teleop.nodes.base import STREAM_QOS, RejectionCounter, run_node, wall_ns
from tablis_teleop.nodes.params import declare_params
from tablis_teleop.nodes.probe_reflector import ProbeReflector
from tablis_teleop.nodes.teleop_mode import MODE_QOS, MODE_TOPIC

JOINT_STATE_TOPIC = "/master/joint_states"
COMMAND_TOPIC = "/master/joint_torque_command"
WRENCHES_TOPIC = "/slave/limb_wrenches"
FLOOR_TOPIC = "/slave/floor_heights"
HAPTIC_TOPIC = "/master/haptic_state"
STATE_TOPIC = "/master/state"
THERMAL_TOPIC = "/master/motor_thermal"


@dataclass(frozen=True)
class TablisControllerNodeConfig:
    """Parameters of the tablis_controller node."""

    description: str = param(str(DEFAULT_DESCRIPTION), "TABLIS description YAML (path)")
    rate_hz: float = param(1000.0, "nominal control rate (Hz)", lo=10.0, hi=5000.0)
    max_dt_periods: float = param(5.0, "largest dt used, in nominal periods", lo=1.0, hi=100.0)
    haptic_every: int = param(10, "publish HapticState every N cycles", lo=1, hi=10000)
    state_every: int = param(2, "publish MasterState every N cycles", lo=1, hi=10000)
    thermal_every: int = param(100, "publish MotorThermalState every N cycles", lo=1, hi=100000)
    controller: HapticControllerConfig = field(default_factory=HapticControllerConfig)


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
        self.joint_names = self.tablis.master.joint_names
        self._index_cache: tuple[tuple[str, ...], np.ndarray] | None = None
        self.state_rejections = RejectionCounter(self, "joint states")
        self.feedback_rejections = RejectionCounter(self, "slave wrenches")
        self.floor_rejections = RejectionCounter(self, "floor heights")
        self._last_stamp_ns: int | None = None
        self._last_command: np.ndarray | None = None
        self.cycles = 0
        self._cmd_pub = self.create_publisher(JointState, COMMAND_TOPIC, STREAM_QOS)
        self._haptic_pub = self.create_publisher(HapticState, HAPTIC_TOPIC, STREAM_QOS)
        self._state_pub = self.create_publisher(MasterState, STATE_TOPIC, STREAM_QOS)
        self._thermal_pub = self.create_publisher(MotorThermalStateMsg, THERMAL_TOPIC, STREAM_QOS)
        self.create_subscription(JointState, JOINT_STATE_TOPIC, self._on_joint_state, STREAM_QOS)
        self.create_subscription(LimbWrenches, WRENCHES_TOPIC, self._on_wrenches, STREAM_QOS)
        self.create_subscription(FloorHeights, FLOOR_TOPIC, self._on_floor, STREAM_QOS)
        self.create_subscription(TeleopMode, MODE_TOPIC, self._on_mode, MODE_QOS)
        self.reflector = ProbeReflector(self, "master")
        self.get_logger().info(
            f"TABLIS {self.tablis.description.name}: {len(self.joint_names)} joints, "
            f"URDF {self.tablis.urdf_path.name}"
        )

    # --- slave inputs --------------------------------------------------------------
    def _on_wrenches(self, msg: LimbWrenches) -> None:
        try:
            self.controller.set_slave_wrenches(from_msg(msg))
        except InputRejected as exc:
            self.feedback_rejections.reject(exc)

    def _on_mode(self, msg: TeleopMode) -> None:
        self.controller.set_dual_arm(bool(msg.dual_arm))

    def _on_floor(self, msg: FloorHeights) -> None:
        try:
            self.controller.set_floor_heights(from_msg(msg))
        except InputRejected as exc:
            self.floor_rejections.reject(exc)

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

    def _dt_s(self, stamp_ns: int) -> float:
        period_s = 1.0 / self.params.config.rate_hz
        if self._last_stamp_ns is None:
            return period_s
        dt_s = (stamp_ns - self._last_stamp_ns) * 1e-9
        return min(max(dt_s, 0.5 * period_s), self.params.config.max_dt_periods * period_s)

    def _on_joint_state(self, msg: JointState) -> None:
        received_ns = wall_ns()
        stamp_ns = ns_from_time(msg.header.stamp)
        if stamp_ns == self._last_stamp_ns and self._last_command is not None:
            self._publish_command(stamp_ns, self._last_command)  # the sim is waiting for us
            return
        try:
            if self._last_stamp_ns is not None and stamp_ns < self._last_stamp_ns:
                raise InputRejected("header.stamp", stamp_ns, "older than the last joint state")
            q, v = self._joint_state(msg)
            out = self.controller.step(stamp_ns * 1e-9, self._dt_s(stamp_ns), q, v)
        except InputRejected as exc:
            self.state_rejections.reject(exc)
            self._publish_command(stamp_ns, self.controller.fallback_torque())
            return
        self._last_stamp_ns = stamp_ns
        self._last_command = out.tau_total_nm
        self._publish_command(stamp_ns, out.tau_total_nm)
        self.cycles += 1
        c = self.params.config
        if self.cycles % c.state_every == 0:
            trace = append_stage((), self.get_name(), received_ns, wall_ns(), stamp_ns)
            self._state_pub.publish(to_msg(_with_trace(out.master, trace)))
        if self.cycles % c.haptic_every == 0:
            trace = append_stage((), self.get_name(), received_ns, wall_ns(), stamp_ns)
            self._haptic_pub.publish(to_msg(_with_trace(out.haptic, trace)))
        if out.thermal is not None and self.cycles % c.thermal_every == 0:
            self._thermal_pub.publish(to_msg(out.thermal))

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
