"""Virtual floor walking (thesis 5.5-5.6, Fig 5.13-5.15): contacts, floor heights, odometry.

The operator walks "in place" on a virtual floor: a stance foot may slide
over it (the floor renders only the normal force), so walking forward means
swinging a foot forward and sliding the stance foot back under the saddle,
as on a treadmill. The odometry turns that into travel of the master frame
in the world: a stance foot is taken to stand still in the world, so its
motion in the master frame moves the master frame the other way::

    world_T_master(t) = world_T_master(t−dt) ∘ P(t−dt) ∘ P(t)⁻¹   (SE(2), per stance foot)

averaged over the feet in stance, weighted by their floor forces; with no
foot in stance the odometry holds.
``walked_distance_m`` accumulates the length of its path.

* :class:`FootContacts` decides stance per foot from the sole height above
  its floor, with hysteresis (a foot resting on the floor sinks a little
  into the PD floor; it must rise clearly above it to count as lifted).
* :class:`FloorHeights` holds each foot's floor height (default 0; from the
  slave's floor detector, thesis 6.2), rate limited so a detected step
  raises the floor under a foot gradually instead of kicking it.
* :class:`FloorOdometry` is the SE(2) odometry above.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tablis_teleop.core.config import param, require
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.types import FloorHeights as FloorHeightsSample

Vec = NDArray[np.float64]


@dataclass(frozen=True)
class VirtualFloorConfig:
    """The floor PD ([impl] 5000 N/m, 100 N s/m) and the stance detection."""

    enabled: bool = param(True, "render the virtual floor under the feet")
    stiffness_npm: float = param(5000.0, "floor stiffness ([impl] 5000 N/m)", lo=0.0, hi=1e6)
    damping_nspm: float = param(100.0, "floor damping ([impl] 100 N s/m)", lo=0.0, hi=1e5)
    max_force_n: float = param(800.0, "largest floor push per foot (N)", lo=0.0, hi=5000.0)
    contact_on_m: float = param(
        0.0, "a sole lower than floor + this is in stance (m)", lo=-0.1, hi=0.1
    )
    contact_off_m: float = param(
        0.005, "a stance sole at or above floor + this is lifted (m)", lo=-0.1, hi=0.2
    )
    max_floor_rate_mps: float = param(
        0.2, "fastest change of a foot's floor height (m/s)", lo=1e-3, hi=10.0
    )
    max_floor_height_m: float = param(
        0.5, "|floor height| beyond this is rejected (m)", lo=0.0, hi=2.0
    )

    def __post_init__(self) -> None:
        require(
            self.contact_off_m > self.contact_on_m,
            "VirtualFloorConfig",
            "contact_off_m",
            self.contact_off_m,
            f"must be above contact_on_m {self.contact_on_m}",
        )


class FootContacts:
    """Stance/swing of (left, right) foot with height hysteresis."""

    def __init__(self, config: VirtualFloorConfig) -> None:
        self.config = config
        self.in_contact = [False, False]

    def reset(self, in_contact: tuple[bool, bool] = (False, False)) -> None:
        """Set both states."""
        self.in_contact = list(in_contact)

    def update(self, heights_above_floor_m: tuple[float, float]) -> tuple[bool, bool]:
        """New (left, right) stance flags from the sole heights above their floors."""
        for i, height in enumerate(heights_above_floor_m):
            if self.in_contact[i]:
                self.in_contact[i] = height < self.config.contact_off_m
            else:
                self.in_contact[i] = height < self.config.contact_on_m
        return self.in_contact[0], self.in_contact[1]


class FloorHeights:
    """Per-foot floor height (m, master z), approaching the latest target at a bounded rate."""

    def __init__(self, config: VirtualFloorConfig) -> None:
        self.config = config
        self.heights_m = np.zeros(2)
        self.targets_m = np.zeros(2)
        self._stamp_ns: int | None = None

    def update(self, sample: FloorHeightsSample) -> None:
        """Take new targets from a floor-height sample; InputRejected if unusable."""
        values = (sample.left_floor_height_m, sample.right_floor_height_m)
        for name, value in zip(
            ("left_floor_height_m", "right_floor_height_m"), values, strict=True
        ):
            if not math.isfinite(value) or abs(value) > self.config.max_floor_height_m:
                raise InputRejected(
                    name, value, f"must be finite and within ±{self.config.max_floor_height_m} m"
                )
        if self._stamp_ns is not None and sample.stamp_ns < self._stamp_ns:
            raise InputRejected("stamp_ns", sample.stamp_ns, "older than the last sample")
        self._stamp_ns = sample.stamp_ns
        self.targets_m = np.array(values, dtype=np.float64)

    def step(self, dt_s: float) -> Vec:
        """Move the heights towards the targets by at most ``max_floor_rate_mps · dt``."""
        step = self.config.max_floor_rate_mps * dt_s
        self.heights_m = self.heights_m + np.clip(self.targets_m - self.heights_m, -step, step)
        return self.heights_m


def _wrap(angle_rad: float) -> float:
    return math.atan2(math.sin(angle_rad), math.cos(angle_rad))


def _compose(
    a: tuple[float, float, float], b: tuple[float, float, float]
) -> tuple[float, float, float]:
    """SE(2) product a ∘ b of (x, y, yaw)."""
    ax, ay, ath = a
    c, s = math.cos(ath), math.sin(ath)
    return ax + c * b[0] - s * b[1], ay + s * b[0] + c * b[1], _wrap(ath + b[2])


def _inverse(a: tuple[float, float, float]) -> tuple[float, float, float]:
    x, y, th = a
    c, s = math.cos(th), math.sin(th)
    return -c * x - s * y, s * x - c * y, -th


class FloorOdometry:
    """SE(2) ``world_T_master`` from stance-foot motion (see module docstring)."""

    def __init__(self) -> None:
        self.reset()

    def reset(self, pose: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        """Restart at ``pose`` (x m, y m, yaw rad) with zero walked distance."""
        self.pose = pose
        self.walked_distance_m = 0.0
        self._previous: list[tuple[float, float, float] | None] = [None, None]

    def update(
        self,
        feet: tuple[tuple[float, float, float], tuple[float, float, float]],
        in_contact: tuple[bool, bool],
        load_n: tuple[float, float] = (1.0, 1.0),
    ) -> tuple[float, float, float]:
        """Advance with the feet's master-frame planar poses (x, y, yaw) and stance flags.

        With both feet in stance the increments are averaged weighted by
        ``load_n`` (their floor forces): the loaded foot is the one that does
        not slip, a foot barely touching down or about to lift counts little.
        """
        increments, weights = [], []
        for i in range(2):
            previous = self._previous[i]
            if in_contact[i] and previous is not None:
                increments.append(_compose(previous, _inverse(feet[i])))
                weights.append(max(float(load_n[i]), 0.0))
            # A foot's increment counts only across two consecutive stance cycles.
            self._previous[i] = feet[i] if in_contact[i] else None
        if increments:
            total = sum(weights)
            w = [x / total for x in weights] if total > 0.0 else [1.0 / len(weights)] * len(weights)
            mean = (
                sum(wi * g[0] for wi, g in zip(w, increments, strict=True)),
                sum(wi * g[1] for wi, g in zip(w, increments, strict=True)),
                sum(wi * g[2] for wi, g in zip(w, increments, strict=True)),
            )
            x0, y0, _ = self.pose
            self.pose = _compose(self.pose, mean)
            self.walked_distance_m += math.hypot(self.pose[0] - x0, self.pose[1] - y0)
        return self.pose

    def to_world(self, position_m: Vec) -> Vec:
        """A master-frame point in the world (z unchanged)."""
        x, y, th = self.pose
        c, s = math.cos(th), math.sin(th)
        return np.array(
            [
                x + c * position_m[0] - s * position_m[1],
                y + s * position_m[0] + c * position_m[1],
                position_m[2],
            ]
        )


def planar_pose(position_m: Vec, rotation: Vec) -> tuple[float, float, float]:
    """(x, y, yaw) of a 3D pose: the yaw of its x axis projected on the floor."""
    return float(position_m[0]), float(position_m[1]), math.atan2(rotation[1, 0], rotation[0, 0])
