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

QoS: best effort like every per-sample stream. Each message carries the whole
state (both heights and flags) and a new one follows 2 ms later, so a lost
sample costs nothing, while a reliable stream would queue retransmissions of
stale heights over the impaired Wi-Fi link; both subscribers (balance_assist,
tablis_controller) subscribe best effort.

Rate: one output per sensor sample (500 Hz), stamp = the sample's stamp, so
it fits the lockstep graph; ``dt`` is the stamp difference clamped to
[0.5, 5] ``control_period_s``. A sample with the previous sample's stamp (the
lockstep start-up repeats t = 0) is answered with the previous output.

Parameters: robot, control_period_s, only_in_unknown_terrain (false),
floor.detect_force_n (50 N), floor.release_force_n (30 N),
floor.reset_hold_s (2 s), floor.default_floor_height_m (0 m).

Bad input: samples with non-finite joint angles, forces or attitude, a
non-unit quaternion, missing joints, or a stamp older than the previous one
are rejected (counted, throttled warning); the last floor heights are
published again with the sample's stamp (out-of-order samples: nothing is
published). The output is always finite. A robot YAML that does not load
ends the process with exit code 2 naming the file and key.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from rclpy.node import Node
from tablis_interfaces.msg import FloorHeights, SlaveSensors, TeleopMode

from tablis_teleop.conversions import append_stage, from_msg, to_msg
from tablis_teleop.core import types as ct
from tablis_teleop.core.config import param
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.kinematics.robot_model import load_robot
from tablis_teleop.core.perception.floor_height import (
    FloorEstimate,
    FloorHeightConfig,
    FloorHeightDetector,
)
from tablis_teleop.nodes.base import STREAM_QOS, RejectionCounter, clamped_dt_s, run_node, wall_ns
from tablis_teleop.nodes.params import declare_params
from tablis_teleop.nodes.teleop_mode import MODE_QOS, MODE_TOPIC

SENSORS_TOPIC = "/slave/sensors"
FLOOR_TOPIC = "/slave/floor_heights"


@dataclass(frozen=True)
class FloorHeightDetectorConfig:
    """Parameters of the floor_height_detector node."""

    robot: str = param("talos", "robot YAML: config/robots/<name>.yaml or a path")
    control_period_s: float = param(0.002, "nominal sensor period (s)", lo=0.0005, hi=0.05)
    only_in_unknown_terrain: bool = param(
        False, "report detections only while /teleop/mode has UNKNOWN_TERRAIN on"
    )
    floor: FloorHeightConfig = field(default_factory=FloorHeightConfig)


CONFIG = FloorHeightDetectorConfig


class FloorHeightDetectorNode(Node):
    """See module docstring."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("floor_height_detector", **kwargs)
        self.config = declare_params(self, FloorHeightDetectorConfig).config
        c = self.config
        self.detector = FloorHeightDetector(load_robot(c.robot), c.floor)
        self.rejections = RejectionCounter(self, "sensor sample")
        self._last_stamp_ns: int | None = None
        self._reporting = not c.only_in_unknown_terrain
        self._pub = self.create_publisher(FloorHeights, FLOOR_TOPIC, STREAM_QOS)
        self.create_subscription(SlaveSensors, SENSORS_TOPIC, self._on_sensors, STREAM_QOS)
        if c.only_in_unknown_terrain:
            self.create_subscription(TeleopMode, MODE_TOPIC, self._on_mode, MODE_QOS)
        self.get_logger().info(
            f"robot {c.robot}: detect > {c.floor.detect_force_n:g} N, release < "
            f"{c.floor.release_force_n:g} N for {c.floor.reset_hold_s:g} s"
        )

    def _on_mode(self, msg: TeleopMode) -> None:
        self._reporting = bool(msg.unknown_terrain)

    def _on_sensors(self, msg: SlaveSensors) -> None:
        received_ns = wall_ns()
        sensors = from_msg(msg)
        stamp_ns = sensors.stamp_ns
        last = self._last_stamp_ns
        if last is not None and stamp_ns < last:
            self.rejections.reject(InputRejected("header.stamp", stamp_ns, f"older than {last}"))
            return
        if last is None or stamp_ns > last:
            dt_s = clamped_dt_s(stamp_ns, last, self.config.control_period_s)
            fz = np.array([sensors.left_foot.force_local_n[2], sensors.right_foot.force_local_n[2]])
            try:
                self.detector.step(sensors.joint_names, sensors.positions_rad,
                                   sensors.imu.orientation_xyzw, fz, dt_s)  # fmt: skip
            except InputRejected as exc:
                self.rejections.reject(exc)
            self._last_stamp_ns = stamp_ns
        self._publish(self.detector.last, sensors, received_ns)

    def _publish(self, estimate: FloorEstimate, sensors, received_ns: int) -> None:
        trace = append_stage(sensors.trace, self.get_name(), received_ns, wall_ns(),
                             sensors.stamp_ns)  # fmt: skip
        if self._reporting:
            left, right = (float(v) for v in estimate.floor_height_m)
            detected = estimate.detected
        else:
            left = right = self.config.floor.default_floor_height_m
            detected = (False, False)
        self._pub.publish(to_msg(ct.FloorHeights(
            stamp_ns=sensors.stamp_ns, left_floor_height_m=left, right_floor_height_m=right,
            left_detected=detected[0], right_detected=detected[1], trace=trace,
        )))  # fmt: skip


def main(args: list[str] | None = None) -> int:
    """Process entry point."""
    return run_node(FloorHeightDetectorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
