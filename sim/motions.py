"""Scripted whole-body targets for the slave scenarios (stand, COM sway, a single step).

Each motion maps time ``t`` (s) and the robot's initial task-space targets
(:func:`~tablis_teleop.core.kinematics.whole_body_ik.targets_from_posture`
of the initial posture) to the IK targets of that instant. They stand in
for the operator + balance assist upstream of the IK, so the stabilizer can
be exercised alone: every motion is slow and statically feasible.

* ``stand``: the initial targets, forever.
* ``sway``: COM ``y = y0 + A sin(2π f t)`` (A = 0.08 m, f = 0.3 Hz), the
  amplitude ramped in over the first period so the command starts at rest.
* ``step``: a single step forward with the left foot: shift the COM over the
  right sole (``shift_s``), lift the left sole by ``lift_m`` (``lift_s``),
  move it ``length_m`` forward in the air, lower it, shift the COM to the
  middle of the new double support. Cosine blends throughout.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from tablis_teleop.core.config import param
from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.kinematics.whole_body_ik import FrameTarget, IkTargets

Motion = Callable[[float, IkTargets], IkTargets]
MOTIONS = ("stand", "sway", "step")


@dataclass(frozen=True)
class MotionConfig:
    """Parameters of the scripted motions."""

    name: str = param("stand", "scripted motion", choices=MOTIONS)
    sway_amplitude_m: float = param(0.08, "lateral COM sway amplitude (m)", lo=0.0, hi=0.2)
    sway_frequency_hz: float = param(0.3, "lateral COM sway frequency (Hz)", lo=0.01, hi=2.0)
    step_shift_s: float = param(3.0, "COM shift duration (s)", lo=0.5, hi=20.0)
    step_lift_s: float = param(1.5, "swing-foot lift / lower duration (s)", lo=0.3, hi=20.0)
    step_lift_m: float = param(0.05, "swing-foot lift height (m)", lo=0.0, hi=0.3)
    step_length_m: float = param(0.10, "step length forward (m)", lo=-0.3, hi=0.4)
    start_s: float = param(0.5, "motion starts after this (s)", lo=0.0, hi=60.0)


def _blend(t: float, t0: float, duration: float) -> float:
    """0 before ``t0``, 1 after ``t0 + duration``, a cosine ramp in between."""
    if t <= t0:
        return 0.0
    if t >= t0 + duration:
        return 1.0
    return 0.5 - 0.5 * math.cos(math.pi * (t - t0) / duration)


def step_phases(config: MotionConfig) -> dict[str, float]:
    """Start times (s) of the phases of ``step`` and its end."""
    t = config.start_s
    phases = {}
    for name, duration in (
        ("shift", config.step_shift_s),
        ("lift", config.step_lift_s),
        ("move", config.step_lift_s),
        ("lower", config.step_lift_s),
        ("settle", 0.5),
        ("return", config.step_shift_s),
    ):
        phases[name] = t
        t += duration
    phases["end"] = t
    return phases


def make_motion(config: MotionConfig) -> Motion:
    """The motion function of ``config.name`` (see module docstring)."""
    if config.name == "stand":
        return lambda t, initial: initial
    if config.name == "sway":

        def sway(t: float, initial: IkTargets) -> IkTargets:
            assert initial.com_position_m is not None
            tau = max(0.0, t - config.start_s)
            period = 1.0 / config.sway_frequency_hz
            envelope = min(1.0, tau / period)
            y = config.sway_amplitude_m * envelope * math.sin(2.0 * math.pi * tau / period)
            return dataclasses.replace(
                initial, com_position_m=initial.com_position_m + np.array([0.0, y, 0.0])
            )

        return sway
    if config.name == "step":
        phases = step_phases(config)

        def step(t: float, initial: IkTargets) -> IkTargets:
            assert initial.com_position_m is not None
            assert initial.left_foot is not None and initial.right_foot is not None
            assert initial.left_foot.position_m is not None
            assert initial.right_foot.position_m is not None
            left0 = initial.left_foot.position_m
            right = initial.right_foot.position_m
            com0 = initial.com_position_m
            forward = config.step_length_m * _blend(t, phases["move"], config.step_lift_s)
            lift = config.step_lift_m * (
                _blend(t, phases["lift"], config.step_lift_s)
                - _blend(t, phases["lower"], config.step_lift_s)
            )
            left = left0 + np.array([forward, 0.0, lift])
            over_right = np.array([right[0], right[1], com0[2]])
            middle = np.array(
                [
                    0.5 * (left[0] + right[0]) + (com0[0] - 0.5 * (left0[0] + right[0])),
                    0.5 * (left[1] + right[1]),
                    com0[2],
                ]
            )
            s_shift = _blend(t, phases["shift"], config.step_shift_s)
            s_return = _blend(t, phases["return"], config.step_shift_s)
            com = com0 + s_shift * (over_right + np.array([com0[0] - right[0], 0.0, 0.0]) - com0)
            com = com + s_return * (middle - com)
            return dataclasses.replace(
                initial,
                com_position_m=com,
                left_foot=FrameTarget(left, initial.left_foot.rotation),
            )

        return step
    raise ConfigError("motion", "name", config.name, f"not one of {MOTIONS}")
