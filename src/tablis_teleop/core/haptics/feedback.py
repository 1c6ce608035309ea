"""f_slave: the slave's limb wrenches, validated, frequency shaped, faded out when stale.

``f_slave = ratio · H(w_slave) · fade`` per limb (thesis 5.4 and [impl]:
feedback ratio 0.2 after the band shaping of
:mod:`tablis_teleop.core.haptics.shaping`), rotated from the slave's world
axes into master axes by the odometry yaw.

Samples come over a network (issue 8), so they may be late, lost, out of
order or broken:

* a non-finite value, a value beyond ``max_force_n`` / ``max_torque_nm``, or a
  stamp not newer than the last accepted one raises
  :class:`~tablis_teleop.core.errors.InputRejected` and is not used;
* between samples the newest one is held (zero-order hold at the 1 kHz
  control rate);
* when no new sample has arrived for ``timeout_s`` (master time since the
  newest one was accepted) the output fades to zero along a smoothstep over
  ``fade_s`` — never frozen at its last value; fresh samples fade it back in
  the same way, the filter restarted at the new sample's steady state so
  there is no high-pass kick.

Staleness is about arrivals, not stamps: over a link with a steady delay the
samples keep coming and are fed back as they are, late by the delay (that is
the delayed bilateral control the thesis studies); their age (master time −
the sample's stamp, one time base in a lockstep run) is reported beside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from tablis_teleop.core.config import param, require
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.haptics.shaping import BandShapingConfig, BandShapingFilter
from tablis_teleop.core.types import LIMBS, LimbWrenches

Vec = NDArray[np.float64]


@dataclass(frozen=True)
class SlaveFeedbackConfig:
    """Slave wrench feedback ([impl] defaults)."""

    enabled: bool = param(True, "feed the slave wrenches back at all")
    ratio: float = param(0.2, "force-feedback ratio after shaping ([impl] 0.2)", lo=0.0, hi=2.0)
    include_torque: bool = param(True, "feed back the moments as well as the forces")
    limbs: tuple[str, ...] = param(LIMBS, "limbs that receive f_slave")
    shaping: BandShapingConfig = field(default_factory=BandShapingConfig)
    timeout_s: float = param(
        0.05, "no new sample for this long: the feedback fades out (s)", lo=0.001, hi=10.0
    )
    fade_s: float = param(0.1, "duration of the fade out / in (s)", lo=0.001, hi=10.0)
    max_force_n: float = param(5000.0, "larger slave forces are rejected as broken (N)", lo=1.0)
    max_torque_nm: float = param(1000.0, "larger slave moments are rejected (N m)", lo=0.1)

    def __post_init__(self) -> None:
        unknown = [limb for limb in self.limbs if limb not in LIMBS]
        require(not unknown, "SlaveFeedbackConfig", "limbs", self.limbs, f"unknown limbs {unknown}")


def smoothstep(x: float) -> float:
    """3x² − 2x³ on [0, 1] (C¹: starts and ends with zero slope)."""
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


def wrench_array(sample: LimbWrenches) -> Vec:
    """(4, 6) world-axes wrenches [f, τ] in ``LIMBS`` order."""
    rows = []
    for limb in LIMBS:
        w = getattr(sample, limb)
        rows.append(np.concatenate([w.force_world_n, w.torque_world_nm]))
    return np.asarray(rows, dtype=np.float64)


def validate_wrenches(sample: LimbWrenches, config: SlaveFeedbackConfig) -> Vec:
    """The (4, 6) wrench array of ``sample``, or InputRejected naming the bad limb."""
    wrenches = wrench_array(sample)
    if not np.all(np.isfinite(wrenches)):
        i = int(np.flatnonzero(~np.isfinite(wrenches).all(axis=1))[0])
        raise InputRejected(f"{LIMBS[i]}.world", wrenches[i].tolist(), "non-finite wrench")
    force_n = np.sqrt((wrenches[:, :3] ** 2).sum(axis=1))
    torque_nm = np.sqrt((wrenches[:, 3:] ** 2).sum(axis=1))
    if force_n.max() > config.max_force_n:
        i = int(np.argmax(force_n))
        raise InputRejected(
            f"{LIMBS[i]}.world.force", wrenches[i, :3].tolist(), f"above {config.max_force_n} N"
        )
    if torque_nm.max() > config.max_torque_nm:
        i = int(np.argmax(torque_nm))
        raise InputRejected(
            f"{LIMBS[i]}.world.torque",
            wrenches[i, 3:].tolist(),
            f"above {config.max_torque_nm} N m",
        )
    return wrenches


class SlaveFeedback:
    """Holds the newest slave sample and produces f_slave each control cycle."""

    def __init__(self, config: SlaveFeedbackConfig) -> None:
        self.config = config
        self._filter = BandShapingFilter(config.shaping, channels=len(LIMBS) * 6)
        self._limb_mask = np.array([limb in config.limbs for limb in LIMBS])
        self.reset()

    def reset(self) -> None:
        """Forget every sample (no feedback until the next one)."""
        self._wrenches = np.zeros((len(LIMBS), 6))
        self._stamp_s: float | None = None
        self._arrival_s: float | None = None
        self._ramp = 0.0
        self._filter.reset()
        self.accepted = 0

    def update(self, sample: LimbWrenches, arrival_s: float | None = None) -> None:
        """Accept a new slave sample that arrived at master time ``arrival_s``.

        ``arrival_s`` None: it arrived since the last cycle (counts from the next one).

        Raises:
            InputRejected: a bad sample, or one not newer than the last (unused).

        """
        stamp_s = sample.stamp_ns * 1e-9
        if self._stamp_s is not None and stamp_s <= self._stamp_s:
            raise InputRejected("stamp_ns", sample.stamp_ns, "not newer than the last sample")
        self._wrenches = validate_wrenches(sample, self.config)
        self._stamp_s = stamp_s
        self._arrival_s = arrival_s
        self.accepted += 1

    def age_s(self, t_s: float) -> float:
        """Age of the newest accepted sample at ``t_s`` by its stamp (inf when none)."""
        return math.inf if self._stamp_s is None else t_s - self._stamp_s

    def silent_s(self, t_s: float) -> float:
        """Master time since the newest sample arrived (inf when none)."""
        return math.inf if self._arrival_s is None else t_s - self._arrival_s

    def step(
        self, t_s: float, dt_s: float, yaw_master_in_world_rad: float
    ) -> tuple[Vec, float, bool]:
        """(f_slave (4, 6) in master axes, age (s), stale) at time ``t_s``.

        ``yaw_master_in_world_rad`` is the odometry yaw of the master frame in
        the slave's world; wrenches are rotated by its inverse.
        """
        if self._arrival_s is None and self._stamp_s is not None:
            self._arrival_s = t_s
        age = self.age_s(t_s)
        stale = not self.silent_s(t_s) <= self.config.timeout_s
        rate = dt_s / self.config.fade_s
        self._ramp = max(self._ramp - rate, 0.0) if stale else min(self._ramp + rate, 1.0)
        weight = smoothstep(self._ramp)
        if not self.config.enabled or weight <= 0.0:
            # Fully faded: restart the filter at the next sample's steady state.
            self._filter.reset()
            return np.zeros((len(LIMBS), 6)), age, stale
        shaped = self._filter.step(self._wrenches.reshape(-1), dt_s).reshape(len(LIMBS), 6)
        if not self.config.include_torque:
            shaped[:, 3:] = 0.0
        shaped[~self._limb_mask] = 0.0
        cos_yaw, sin_yaw = math.cos(yaw_master_in_world_rad), math.sin(yaw_master_in_world_rad)
        world_to_master = np.array([[cos_yaw, sin_yaw, 0.0], [-sin_yaw, cos_yaw, 0.0], [0, 0, 1.0]])
        out = np.empty_like(shaped)
        out[:, :3] = shaped[:, :3] @ world_to_master.T
        out[:, 3:] = shaped[:, 3:] @ world_to_master.T
        return (self.config.ratio * weight) * out, age, stale
