"""The floor-height stage: sensors of t -> the floor under each sole at t (thesis 6.3).

One cycle per sensor sample; the latches of
:class:`~tablis_teleop.core.perception.floor_height.FloorHeightDetector` run
on the encoders, the IMU attitude and the sole forces. ``reporting`` False
(the UNKNOWN_TERRAIN option off, when the graph asks for it) publishes the
default floor, undetected, while the latches keep running. A sample the
detector rejects repeats the last estimate with the new stamp.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.kinematics.robot_model import RobotModel
from tablis_teleop.core.lockstep import cycle_dt_s
from tablis_teleop.core.perception.floor_height import FloorHeightConfig, FloorHeightDetector
from tablis_teleop.core.stabilizer.types import SlaveSensors
from tablis_teleop.core.types import FloorHeights


@dataclass(frozen=True)
class FloorOutput:
    """One cycle: the floor heights stamped t, the rejection if any."""

    floors: FloorHeights
    rejection: InputRejected | None = None


class FloorStage:
    """:class:`FloorHeightDetector` run once per sensor sample (module doc)."""

    def __init__(self, robot: RobotModel, period_ns: int,
                 config: FloorHeightConfig | None = None) -> None:  # fmt: skip
        self.detector = FloorHeightDetector(robot, config)
        self.config = self.detector.config
        self.period_ns = period_ns
        self.last_ns: int | None = None

    def cycle(self, sensors: SlaveSensors, reporting: bool = True) -> FloorOutput:
        """Run the cycle of ``sensors`` (stamped t)."""
        t_ns = sensors.stamp_ns
        dt_s = cycle_dt_s(t_ns, self.last_ns, self.period_ns)
        self.last_ns = t_ns
        fz = np.array([sensors.left_foot.force_local_n[2], sensors.right_foot.force_local_n[2]])
        rejection = None
        try:
            self.detector.step(sensors.joint_names, sensors.positions_rad,
                               sensors.imu.orientation_xyzw, fz, dt_s)  # fmt: skip
        except InputRejected as exc:
            rejection = exc
        estimate = self.detector.last
        if reporting:
            left, right = (float(v) for v in estimate.floor_height_m)
            detected = estimate.detected
        else:
            left = right = self.config.default_floor_height_m
            detected = (False, False)
        floors = FloorHeights(
            stamp_ns=t_ns, left_floor_height_m=left, right_floor_height_m=right,
            left_detected=detected[0], right_detected=detected[1], trace=sensors.trace,
        )  # fmt: skip
        return FloorOutput(floors, rejection)
