"""Floor height under each slave foot from its force sensor (thesis 6.3, Fig 6.6-6.7).

The operator cannot see a step the slave is about to tread on; the slave
feels it. Per foot, a two-state latch with force hysteresis:

* **unloaded → loaded** when the foot's normal force ``F_z`` exceeds
  ``detect_force_n`` (thesis 50 N): the foot's measured sole height at that
  sample is latched as the floor height under that foot (a detection);
* **loaded → unloaded** when ``F_z`` falls below ``release_force_n``
  (thesis 30 N); between the two thresholds nothing changes;
* an unloaded foot's floor height goes back to ``default_floor_height_m``
  only after ``F_z`` has stayed below ``release_force_n`` for
  ``reset_hold_s`` (thesis 2 s), so a normal swing keeps the step's height
  and the master's virtual floor does not drop between steps.

The sole height itself is estimated (:mod:`.sole_height`) from the joint
encoders and the pelvis IMU, referenced to the feet that stand on a known
floor: the stance foot carries the world height into the swing foot's
estimate. At start both feet are on the default floor, loaded, undetected.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tablis_teleop.core.config import param, require
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.kinematics.robot_model import RobotModel, Vec
from tablis_teleop.core.perception.sole_height import SoleHeightEstimator

FEET = ("left_foot", "right_foot")


@dataclass(frozen=True)
class FloorHeightConfig:
    """Thresholds of the floor-height latch (defaults: thesis 6.3)."""

    detect_force_n: float = param(50.0, "F_z above this: floor detected (N)", lo=0.0, hi=5000.0)
    release_force_n: float = param(30.0, "F_z below this: foot unloaded (N)", lo=0.0, hi=5000.0)
    reset_hold_s: float = param(
        2.0, "unloaded this long: back to the default floor (s)", lo=0.0, hi=600.0
    )
    default_floor_height_m: float = param(0.0, "floor height without detection (m)",
                                          lo=-10.0, hi=10.0)  # fmt: skip

    def __post_init__(self) -> None:
        require(
            self.release_force_n < self.detect_force_n,
            type(self).__name__,
            "release_force_n",
            self.release_force_n,
            f"must be below detect_force_n ({self.detect_force_n}) for a hysteresis",
        )


class FootFloorLatch:
    """One foot's latch (module docstring): ``step(fz, sole_z, dt) -> floor height``."""

    def __init__(self, config: FloorHeightConfig) -> None:
        self.config = config
        self.reset()

    def reset(self) -> None:
        """Loaded on the default floor, nothing detected."""
        self.loaded = True
        self.detected = False
        self.floor_height_m = self.config.default_floor_height_m
        self.unloaded_s = 0.0
        self.detections = 0

    def step(self, fz_n: float, sole_z_m: float, dt: float) -> float:
        """Advance by ``dt`` with normal force ``fz_n`` and sole height ``sole_z_m``; floor (m)."""
        c = self.config
        if self.loaded:
            if fz_n < c.release_force_n:
                self.loaded = False
                self.unloaded_s = 0.0
        elif fz_n > c.detect_force_n:
            self.loaded = True
            self.detected = True
            self.floor_height_m = float(sole_z_m)
            self.detections += 1
        elif fz_n < c.release_force_n:
            self.unloaded_s += dt
            if self.unloaded_s >= c.reset_hold_s:
                self.detected = False
                self.floor_height_m = c.default_floor_height_m
        else:
            self.unloaded_s = 0.0  # between the thresholds: not "below 30 N" any more
        return self.floor_height_m


@dataclass(frozen=True, eq=False)
class FloorEstimate:
    """One cycle's output, (left, right) in each array."""

    floor_height_m: Vec  # floor under each foot (m, world z)
    detected: tuple[bool, bool]  # a detected height is latched (not the default)
    loaded: tuple[bool, bool]  # latch state: foot loaded
    sole_z_m: Vec  # estimated sole height this cycle (m, world z)


class FloorHeightDetector:
    """Both feet's latches on top of the sole-height estimate (module docstring)."""

    def __init__(self, robot: RobotModel, config: FloorHeightConfig | None = None) -> None:
        self.config = config or FloorHeightConfig()
        self.estimator = SoleHeightEstimator(robot)
        self.latches = (FootFloorLatch(self.config), FootFloorLatch(self.config))
        self.rejected_inputs = 0
        self.reset()

    def reset(self) -> None:
        """Both feet on the default floor (start-up state)."""
        self.estimator.reset()
        for latch in self.latches:
            latch.reset()
        default = self.config.default_floor_height_m
        self.last = FloorEstimate(np.full(2, default), (False, False), (True, True),
                                  np.full(2, default))  # fmt: skip

    def step(
        self,
        joint_names: tuple[str, ...],
        positions_rad: Vec,
        imu_orientation_xyzw: Vec,
        foot_fz_n: Vec,
        dt: float,
    ) -> FloorEstimate:
        """One sensor sample: joint angles, IMU attitude, (left, right) sole normal forces.

        Raises:
            InputRejected: non-finite forces, angles or attitude, missing joints
                (counted in ``rejected_inputs``; the state is unchanged and
                ``last`` is the estimate to keep using).
            ValueError: ``dt <= 0``.

        """
        if not dt > 0.0:
            raise ValueError(f"dt must be > 0, got {dt}")
        try:
            fz = np.asarray(foot_fz_n, dtype=float).reshape(-1)
            if fz.shape != (2,) or not np.all(np.isfinite(fz)):
                raise InputRejected("foot_fz_n", fz.tolist(), "expected 2 finite forces")
            relative = self.estimator.relative_sole_z(
                joint_names, positions_rad, imu_orientation_xyzw
            )
        except InputRejected:
            self.rejected_inputs += 1
            raise
        floors = np.array([latch.floor_height_m for latch in self.latches])
        # Stance feet: loaded on a latched floor before this sample and still loaded now.
        stance = np.array(
            [fz[i] if latch.loaded and fz[i] >= self.config.release_force_n else 0.0
             for i, latch in enumerate(self.latches)]
        )  # fmt: skip
        sole_z = self.estimator.sole_z(relative, floors, stance)
        floor = np.array(
            [latch.step(float(fz[i]), float(sole_z[i]), dt) for i, latch in enumerate(self.latches)]
        )
        self.last = FloorEstimate(
            floor_height_m=floor,
            detected=(self.latches[0].detected, self.latches[1].detected),
            loaded=(self.latches[0].loaded, self.latches[1].loaded),
            sole_z_m=sole_z,
        )
        return self.last
