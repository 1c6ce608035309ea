"""Must-show numbers of the TABLIS master from a :class:`~sim.tablis.scenario.ScenarioLog`.

* :func:`backdrivability` — thesis Fig 4.16-4.17: the force (and yaw moment)
  the operator's hand needs to shake a pedal, per axis;
* :func:`walking` — thesis Fig 5.13-5.15: stance height, floor force in
  stance and swing, the double-stance lock forces, odometry against the
  walked distance, peak hip-pitch torque against its 66 N m rating.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.tablis.intents import ShakeLegIntent, WalkIntent
from sim.tablis.scenario import ScenarioLog
from tablis_teleop.core.types import LIMBS, LimbHaptics

_AXIS_COLUMN = {"x": 0, "y": 1, "z": 2, "yaw": 5}
HIP_PITCH_RATED_NM = 66.0  # Tab 4.6, without the fan


@dataclass(frozen=True)
class AxisResistance:
    """Operator push along one axis while shaking (N, or N m for yaw)."""

    peak: float  # largest |push|
    half_range: float  # (max - min) / 2: the dynamic (inertia + friction) part
    mean: float  # static part (e.g. the 10 % of leg weight not compensated)
    max_deviation_m: float  # how far the hand was pushed off its motion


def backdrivability(log: ScenarioLog, intent: ShakeLegIntent) -> dict[str, AxisResistance]:
    """Resistance per shaken axis (push of the operator on the pedal, world axes)."""
    t = log.array("t_s")
    push = -log.array("felt_wrench")[:, intent.limb]
    deviation = log.array("deviation_m")[:, intent.limb]
    out = {}
    for axis in intent.axes:
        start, end = intent.window(axis)
        sel = (t >= start) & (t < end)
        f = push[sel, _AXIS_COLUMN[axis]]
        out[axis] = AxisResistance(
            float(np.abs(f).max()), float(0.5 * (f.max() - f.min())), float(f.mean()),
            float(deviation[sel].max()),
        )  # fmt: skip
    return out


@dataclass(frozen=True)
class WalkingMetrics:
    """Virtual-floor walking numbers (see module docstring)."""

    stance_height_max_m: float  # largest |sole z - floor| while in stance (controller's flag)
    stance_force_mean_n: float  # mean floor Fz over stance samples
    stance_force_max_n: float
    swing_force_max_n: float  # largest floor Fz while in swing (should be 0)
    swing_height_max_m: float
    lock_force_peak_n: float  # largest |Fx, Fy| of the relative-position lock
    lock_force_imbalance_n: float  # largest |F_left + F_right| in double stance (should be 0)
    # How far the feet's horizontal offset drifts within a double stance (what the lock
    # holds): per double-stance interval the largest distance from its offset at the start.
    lock_drift_median_m: float
    lock_drift_max_m: float
    odometry_x_m: float
    walked_truth_m: float  # what the operator meant to walk
    odometry_error_ratio: float  # (odometry x - truth) / truth
    walked_distance_m: float  # the odometry's accumulated path length
    feet_world_advance_m: float  # how far both feet moved forward in the world
    hip_pitch_peak_nm: float
    hip_pitch_p99_nm: float  # 99th percentile of |hip pitch torque| (both legs)
    hip_pitch_rated_nm: float = HIP_PITCH_RATED_NM


def _double_stance_drifts_m(offset_m: np.ndarray, both: np.ndarray) -> np.ndarray:
    """Per run of ``both`` (double stance): the largest |offset - its first value| (m)."""
    edges = np.flatnonzero(np.diff(np.concatenate(([0], both.astype(int), [0]))))
    runs = zip(edges[::2], edges[1::2], strict=True)
    return np.array([np.linalg.norm(offset_m[a:b] - offset_m[a], axis=1).max() for a, b in runs])


def walking(log: ScenarioLog, intent: WalkIntent) -> WalkingMetrics:
    """Walking metrics of a :class:`WalkIntent` run."""
    t = log.array("t_s")
    ee = log.array("ee_position_m")
    contact = log.array("foot_contact")
    floor_f = log.array("floor_force_n")
    terms = log.array("terms")
    lock = terms[:, LimbHaptics.TERMS.index("f_friction")]
    feet = (LIMBS.index("left_foot"), LIMBS.index("right_foot"))
    z = np.stack([ee[:, feet[0], 2], ee[:, feet[1], 2]], axis=1)
    stance_z = np.abs(z[contact])
    swing = ~contact
    both = contact[:, 0] & contact[:, 1]
    lock_l, lock_r = lock[:, feet[0], :2], lock[:, feet[1], :2]
    imbalance = np.abs(lock_l + lock_r)[both].max() if both.any() else 0.0
    drifts = _double_stance_drifts_m(ee[:, feet[0], :2] - ee[:, feet[1], :2], both)
    tau = log.array("tau_total_nm")
    hip = [log.joint("left_hip_pitch"), log.joint("right_hip_pitch")]
    odom = log.array("odometry")
    truth = intent.walked_distance_m(float(t[-1]))
    world = log.array("feet_world_m")
    return WalkingMetrics(
        stance_height_max_m=float(stance_z.max()),
        stance_force_mean_n=float(floor_f[contact].mean()),
        stance_force_max_n=float(floor_f[contact].max()),
        swing_force_max_n=float(floor_f[swing].max()) if swing.any() else 0.0,
        swing_height_max_m=float(z[swing].max()) if swing.any() else 0.0,
        lock_force_peak_n=float(np.linalg.norm(lock_l, axis=1).max()),
        lock_force_imbalance_n=float(imbalance),
        lock_drift_median_m=float(np.median(drifts)) if drifts.size else 0.0,
        lock_drift_max_m=float(drifts.max()) if drifts.size else 0.0,
        odometry_x_m=float(odom[-1, 0]),
        walked_truth_m=truth,
        odometry_error_ratio=float((odom[-1, 0] - truth) / truth) if truth > 0 else 0.0,
        walked_distance_m=float(log.walked_distance_m[-1]),
        feet_world_advance_m=float(np.mean(world[-1, :, 0] - world[0, :, 0])),
        hip_pitch_peak_nm=float(np.abs(tau[:, hip]).max()),
        hip_pitch_p99_nm=float(np.percentile(np.abs(tau[:, hip]), 99)),
    )
