"""floor_height_detector: the floor height under each slave foot (thesis 6.3, unknown step).

Run: ``python -m tablis_teleop.nodes.floor_height_detector``.

Topics:
    in   /slave/sensors        SlaveSensors (best effort): joint encoders, pelvis IMU, foot wrenches
    in   /teleop/mode          TeleopMode (reliable, transient local; only with
                               ``only_in_unknown_terrain``)
    out  /slave/floor_heights  FloorHeights (best effort, STREAM_QOS), stamped like the sensor
                               sample, trace extended with this stage; read by balance_assist
                               (slave) and tablis_controller (master: raises its virtual floor)

Algorithm: :mod:`tablis_teleop.core.perception.floor_height` — per foot, a
sole normal force above ``floor.detect_force_n`` latches the sole height
estimated from forward kinematics of the encoders, the IMU attitude and the
stance foot; the floor goes back to the default after ``floor.reset_hold_s``
below ``floor.release_force_n``. No ground truth is used. With
``only_in_unknown_terrain`` the detection is reported only while
/teleop/mode has the UNKNOWN_TERRAIN option on (SetTeleopMode: "floor
detection on"); otherwise the default floor is published, undetected, while
the latches keep running, so switching the option on with a foot already on
a step reports that step at once. Off by default: graphs without teleop_mode
keep detecting.

QoS: lockstep streams (reliable, :mod:`tablis_teleop.nodes.lockstep`; the
output, which crosses the link to the master, with a deep history) in
lockstep graphs, best effort in realtime ones.

Rate: one output per sensor sample (500 Hz), stamp = the sample's stamp, the
cycle of :class:`~tablis_teleop.core.stages.floor.FloorStage`; ``dt`` is the
stamp difference clamped to [0.5, 5] ``control_period_s``. A sample with the
previous sample's stamp is answered with the previous output.

Parameters: robot, control_period_s, only_in_unknown_terrain (false),
floor.detect_force_n (50 N), floor.release_force_n (30 N),
floor.reset_hold_s (2 s), floor.default_floor_height_m (0 m).

Bad input: samples with non-finite joint angles, forces or attitude, a
non-unit quaternion, missing joints, or a stamp older than the previous one
are rejected (counted, throttled warning); the last floor heights are
published again with the sample's stamp (out-of-order samples: nothing is
published, counted as rejected). The output is always finite. A robot YAML that does not load
ends the process with exit code 2 naming the file and key.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from rclpy.node import Node
from tablis_interfaces.msg import FloorHeights, SlaveSensors, TeleopMode

from tablis_teleop.conversions import append_stage
from tablis_teleop.core.config import param
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.kinematics.robot_model import DEFAULT_ROBOT, load_robot
from tablis_teleop.core.lockstep import Cycle, Exact, Inbox, Latest
from tablis_teleop.core.perception.floor_height import FloorHeightConfig
from tablis_teleop.core.stages.floor import FloorStage
from tablis_teleop.nodes.base import RejectionCounter, run_node, wall_ns
from tablis_teleop.nodes.lockstep import (
    LockstepConfig,
    LockstepPump,
    is_lockstep,
    link_output_qos,
    release_sim_clock,
    stream_qos,
)
from tablis_teleop.nodes.messaging import publisher, subscribe
from tablis_teleop.nodes.params import declare_params
from tablis_teleop.nodes.teleop_mode import MODE_QOS, MODE_TOPIC
from tablis_teleop.topics import SLAVE_FLOOR_HEIGHTS, SLAVE_SENSORS
from tablis_teleop.wire import from_msg, to_msg

SENSORS_TOPIC = SLAVE_SENSORS
FLOOR_TOPIC = SLAVE_FLOOR_HEIGHTS


@dataclass(frozen=True)
class FloorHeightDetectorConfig:
    """Parameters of the floor_height_detector node."""

    robot: str = param(DEFAULT_ROBOT, "robot YAML: config/robots/<name>.yaml or a path")
    control_period_s: float = param(0.002, "nominal sensor period (s)", lo=0.0005, hi=0.05)
    only_in_unknown_terrain: bool = param(
        False, "report detections only while /teleop/mode has UNKNOWN_TERRAIN on"
    )
    floor: FloorHeightConfig = field(default_factory=FloorHeightConfig)
    lockstep: LockstepConfig = field(default_factory=LockstepConfig)


CONFIG = FloorHeightDetectorConfig


class FloorHeightDetectorNode(Node):
    """See module docstring."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("floor_height_detector", **kwargs)
        self.config = declare_params(self, FloorHeightDetectorConfig).config
        c = self.config
        period_ns = round(c.control_period_s * 1e9)
        self.stage = FloorStage(load_robot(c.robot), period_ns, c.floor)
        self.detector = self.stage.detector
        self.rejections = RejectionCounter(self, "sensor sample")
        self._reporting = not c.only_in_unknown_terrain
        self.lockstep = is_lockstep(self)
        release_sim_clock(self)  # stamps come from the inputs
        rule = Exact(period_ns) if self.lockstep else Latest()
        guard_s = c.lockstep.deadlock_guard_s if self.lockstep else None
        self.pump = LockstepPump(
            self, Inbox("sensors", {"sensors": rule}), self._run, guard_s,
            {"sensors": SENSORS_TOPIC},
        )  # fmt: skip
        self._received_ns = 0
        self._last_msg: FloorHeights | None = None
        self._pub = publisher(self, FloorHeights, FLOOR_TOPIC, link_output_qos(self))
        subscribe(self, SlaveSensors, SENSORS_TOPIC, self._on_sensors, stream_qos(self))
        if c.only_in_unknown_terrain:
            subscribe(self, TeleopMode, MODE_TOPIC, self._on_mode, MODE_QOS)
        self.get_logger().info(
            f"robot {c.robot}: detect > {c.floor.detect_force_n:g} N, release < "
            f"{c.floor.release_force_n:g} N for {c.floor.reset_hold_s:g} s"
        )

    def _on_mode(self, msg: TeleopMode) -> None:
        self._reporting = bool(msg.unknown_terrain)

    def _on_sensors(self, msg: SlaveSensors) -> None:
        self._received_ns = wall_ns()
        sensors = from_msg(msg)
        last = self.pump.inbox.last_ns
        if last is not None and sensors.stamp_ns < last:
            reason = f"older than {last}"
            self.rejections.reject(InputRejected("header.stamp", sensors.stamp_ns, reason))
            return
        self.pump.put("sensors", sensors.stamp_ns, sensors)

    def _run(self, cycle: Cycle) -> None:
        if cycle.repeat:
            if self._last_msg is not None:
                self._pub.publish(self._last_msg)
            return
        out = self.stage.cycle(cycle.inputs["sensors"], self._reporting)
        if out.rejection is not None:
            self.rejections.reject(out.rejection)
        floors = out.floors
        trace = append_stage(floors.trace, self.get_name(), self._received_ns, wall_ns(),
                             floors.stamp_ns)  # fmt: skip
        self._last_msg = to_msg(replace(floors, trace=trace))
        self._pub.publish(self._last_msg)


def main(args: list[str] | None = None) -> int:
    """Process entry point."""
    return run_node(FloorHeightDetectorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
