"""Named, parameterised operator motions: the six tracked poses and foot forces over time.

Each generator is a :class:`Scenario` (an
:class:`~tablis_teleop.core.operator.source.OperatorSource`) whose
``sample(t_s)`` is a pure function of time: the poses a ~1.75 m, 70 kg
operator's trackers would report (head, waist = COM, both hands, both feet,
operator world frame, z up, x forward, feet around the origin) plus the
vertical force under each sole.

Common structure: the operator stands still for ``start_s`` (default 6 s:
the tracker's 5 s countdown plus its 1 s blend, so the robot is following
when the motion starts), moves for the scenario's own motion time, then
stands still for ``end_hold_s``. ``duration_s`` is the sum.

Foot forces are quasi-static (total = body weight, no inertial terms): with
both feet down the weight splits by the lever rule of the waist's floor
projection between the two soles (clipped to [0, W]); a foot more than
``LIFT_HEIGHT_M`` above the floor carries 0 N and the other foot the whole
weight — so a lifted foot always reads < 20 N (the [impl] lift threshold).

Library (thesis figures in brackets):

* ``standing_idle``: quiet standing with a small postural sway.
* ``step_in_place_rising`` [Fig 3.11–3.13]: stepping in place driven by a
  square wave whose frequency rises linearly (0.1 → 1.0 Hz over 60 s):
  the COM jumps to ±0.09 m, the foot opposite the COM is lifted in the middle
  ``lift_duty`` of each half period. Edges take ``edge_s`` (a true step would
  be a teleport at the sensor).
* ``spiral_com_step`` [Fig 3.4]: the COM winds outward in a spiral around the
  feet's midpoint while the right foot steps forward once (the spiral's
  centre moves over the left foot around the step: a weight shift).
* ``sway_then_walk`` / ``walk_forward`` [Fig 3.17]: lateral COM sway, steps
  in place, then four steps forward (the last one closes the feet).
* ``tennis_swing`` [Fig 3.18]: forehand of the right hand about the right
  shoulder with torso yaw and weight transfer; the forward swing's duration
  is set so the hand's peak speed is ``peak_hand_speed_mps``.
* ``high_kick`` [Fig 3.19]: weight onto the left foot, the right foot kicks
  forward and up to ``kick_height_m`` (a board at 0.6 m), then retracts.
* ``reach_and_lift``: both hands reach forward and down, lift together
  (constant relative pose), lower and return; the body crouches and leans.

Each generator's parameters are a frozen dataclass (``Scenario.Params``);
:func:`make_scenario` builds one by name from a plain mapping and
:func:`scenario_from_file` from ``config/scenarios/<name>.yaml``::

    scenario: tennis_swing          # generator name (SCENARIOS)
    duration_s: 16.0                # how long a run of it lasts
    parameters: {swings: 2}         # the generator's Params fields
    params:                         # optional ROS parameter layer (orchestrator)
      operator_tracker: {ros__parameters: {source: scenario, scenario: tennis_swing}}
"""

from __future__ import annotations

import dataclasses
import math
from abc import abstractmethod
from bisect import bisect_right
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, ClassVar

import numpy as np
import yaml
from numpy.typing import ArrayLike, NDArray

from tablis_teleop.core.config import config_from_mapping, param, require, safe_load_unique
from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.kinematics.robot_model import REPO_ROOT
from tablis_teleop.core.operator.sample import (
    GRAVITY_MPS2,
    OperatorSample,
    quat_from_rpy,
    rotation_from_rpy,
)
from tablis_teleop.core.operator.source import OperatorSource

Vec = NDArray[np.float64]

SCENARIO_DIR = REPO_ROOT / "config" / "scenarios"
#: A foot higher than this above the floor is in the air (carries no force).
LIFT_HEIGHT_M = 0.002
_IDENTITY_Q = np.array([0.0, 0.0, 0.0, 1.0])


# --------------------------------------------------------------------------- profiles


def min_jerk(u: float) -> float:
    """Minimum-jerk progress ``10u³ − 15u⁴ + 6u⁵`` on [0, 1] (clipped outside).

    Zero velocity and acceleration at both ends: how humans move point to point.
    """
    u = min(max(u, 0.0), 1.0)
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))


def smoothstep(u: float) -> float:
    """``3u² − 2u³`` on [0, 1] (clipped): zero slope at both ends."""
    u = min(max(u, 0.0), 1.0)
    return u * u * (3.0 - 2.0 * u)


def bump(u: float) -> float:
    """``64 u³ (1 − u)³``: 0 at both ends (with zero slope and curvature), 1 at u = 0.5."""
    if u <= 0.0 or u >= 1.0:
        return 0.0
    return 64.0 * (u * (1.0 - u)) ** 3


class Track:
    """Piecewise minimum-jerk interpolation through keyframes ``(t_i, v_i)``.

    Held at the first value before ``t_0`` and at the last after ``t_n``.
    """

    def __init__(self, times_s: Sequence[float], values: Sequence[ArrayLike]) -> None:
        self._t = [float(t) for t in times_s]
        self._v = [np.asarray(v, dtype=np.float64) for v in values]
        if len(self._t) != len(self._v) or not self._t:
            raise ValueError("a track needs as many values as times, at least one")
        if any(b < a for a, b in zip(self._t, self._t[1:], strict=False)):
            raise ValueError(f"track times must not decrease: {self._t}")

    def __call__(self, t_s: float) -> Vec:
        """Value at ``t_s``."""
        i = bisect_right(self._t, t_s) - 1
        if i < 0:
            return self._v[0]
        if i >= len(self._t) - 1:
            return self._v[-1]
        t0, t1 = self._t[i], self._t[i + 1]
        return self._v[i] + (self._v[i + 1] - self._v[i]) * min_jerk((t_s - t0) / (t1 - t0))


class Keys:
    """Builds a :class:`Track`: hold the last value, then move to a new one."""

    def __init__(self, value: ArrayLike) -> None:
        self.times: list[float] = [0.0]
        self.values: list[Vec] = [np.asarray(value, dtype=np.float64)]

    @property
    def last(self) -> Vec:
        """The value the track ends at so far."""
        return self.values[-1]

    def move(self, t0_s: float, t1_s: float, value: ArrayLike) -> Keys:
        """Hold until ``t0_s``, then a minimum-jerk move reaching ``value`` at ``t1_s``."""
        if t0_s > self.times[-1]:
            self.times.append(t0_s)
            self.values.append(self.values[-1])
        self.times.append(t1_s)
        self.values.append(np.asarray(value, dtype=np.float64))
        return self

    def track(self) -> Track:
        """The finished track."""
        return Track(self.times, self.values)


# --------------------------------------------------------------------------- body and posture


@dataclass(frozen=True)
class OperatorBody:
    """The simulated operator: a ~1.75 m, 70 kg adult standing at the origin."""

    mass_kg: float = param(70.0, "body mass (kg)", lo=20.0, hi=200.0)
    waist_height_m: float = param(1.05, "waist tracker height standing (m)", lo=0.5, hi=1.5)
    head_above_waist_m: float = param(
        0.62, "head tracker above the waist tracker (m)", lo=0.2, hi=1.0
    )
    foot_half_width_m: float = param(
        0.10, "half the lateral distance of the feet (m)", lo=0.03, hi=0.3
    )
    hand_forward_m: float = param(0.30, "hands ahead of the waist, standing (m)", lo=0.0, hi=0.7)
    hand_half_width_m: float = param(
        0.25, "half the lateral distance of the hands (m)", lo=0.05, hi=0.6
    )
    hand_below_waist_m: float = param(
        0.07, "hands below the waist tracker, standing (m)", lo=-0.5, hi=0.5
    )
    shoulder_above_waist_m: float = param(0.40, "shoulders above the waist (m)", lo=0.2, hi=0.8)
    shoulder_half_width_m: float = param(0.18, "half the shoulder width (m)", lo=0.08, hi=0.4)

    @property
    def weight_n(self) -> float:
        """Body weight (N)."""
        return self.mass_kg * GRAVITY_MPS2

    def hand_offset_m(self, side: int) -> Vec:
        """Standing hand position relative to the waist, torso axes (side +1 left, −1 right)."""
        return np.array(
            [self.hand_forward_m, side * self.hand_half_width_m, -self.hand_below_waist_m]
        )

    def standing_waist_m(self) -> Vec:
        """Waist position when standing still."""
        return np.array([0.0, 0.0, self.waist_height_m])


@dataclass
class Posture:
    """Mutable pose set a scenario fills for one instant (positions m, quaternions xyzw)."""

    waist_m: Vec
    waist_rpy_rad: Vec
    left_foot_m: Vec
    right_foot_m: Vec
    left_foot_q: Vec = dataclasses.field(default_factory=lambda: _IDENTITY_Q)
    right_foot_q: Vec = dataclasses.field(default_factory=lambda: _IDENTITY_Q)
    left_hand_m: Vec | None = None  # None: carried by the torso at the standing offset
    right_hand_m: Vec | None = None
    left_hand_q: Vec | None = None  # None: the torso's orientation
    right_hand_q: Vec | None = None
    head_yaw_rad: float | None = None  # None: looks where the torso looks

    def to_sample(self, t_s: float, body: OperatorBody) -> OperatorSample:
        """Complete the pose set (head, torso-carried hands) and add the foot forces."""
        r, p, y = (float(v) for v in self.waist_rpy_rad)
        rot = rotation_from_rpy(r, p, y)
        waist_q = quat_from_rpy(r, p, y)
        head_m = self.waist_m + rot @ np.array([0.0, 0.0, body.head_above_waist_m])
        head_q = waist_q if self.head_yaw_rad is None else quat_from_rpy(r, p, self.head_yaw_rad)
        hands_m = [
            self.left_hand_m
            if self.left_hand_m is not None
            else self.waist_m + rot @ body.hand_offset_m(+1),
            self.right_hand_m
            if self.right_hand_m is not None
            else self.waist_m + rot @ body.hand_offset_m(-1),
        ]
        hands_q = [
            waist_q if self.left_hand_q is None else self.left_hand_q,
            waist_q if self.right_hand_q is None else self.right_hand_q,
        ]
        poses = np.empty((6, 7))
        rows = (
            (head_m, head_q),
            (self.waist_m, waist_q),
            (hands_m[0], hands_q[0]),
            (hands_m[1], hands_q[1]),
            (self.left_foot_m, self.left_foot_q),
            (self.right_foot_m, self.right_foot_q),
        )
        for i, (position, quaternion) in enumerate(rows):
            poses[i, :3] = position
            poses[i, 3:] = quaternion
        left_n, right_n = foot_forces_n(
            body.weight_n, self.waist_m, self.left_foot_m, self.right_foot_m
        )
        return OperatorSample(t_s, poses, left_n, right_n)


def foot_forces_n(
    weight_n: float, com_m: ArrayLike, left_foot_m: ArrayLike, right_foot_m: ArrayLike
) -> tuple[float, float]:
    """Quasi-static vertical sole forces (left, right) in N (see module docstring).

    Both feet down: the lever rule of the COM's floor projection on the
    segment between the soles, clipped to [0, W]. One foot in the air: it
    carries 0 N, the other W. Both in the air (a jump): 0 N each.
    """
    com = np.asarray(com_m, dtype=np.float64)
    left = np.asarray(left_foot_m, dtype=np.float64)
    right = np.asarray(right_foot_m, dtype=np.float64)
    left_up = left[2] > LIFT_HEIGHT_M
    right_up = right[2] > LIFT_HEIGHT_M
    if left_up and right_up:
        return 0.0, 0.0
    if left_up:
        return 0.0, weight_n
    if right_up:
        return weight_n, 0.0
    axis = left[:2] - right[:2]
    length_sq = float(axis @ axis)
    share = 0.5 if length_sq < 1e-12 else float((com[:2] - right[:2]) @ axis) / length_sq
    share = min(max(share, 0.0), 1.0)
    return weight_n * share, weight_n * (1.0 - share)


# --------------------------------------------------------------------------- base class


@dataclass(frozen=True)
class ScenarioParams:
    """Parameters every scenario has (``body``: the operator's dimensions)."""

    start_s: float = param(
        6.0,
        "standing still before the motion (s); covers the tracker's 5 s countdown and 1 s blend",
        lo=0.0,
        hi=600.0,
    )
    end_hold_s: float = param(2.0, "standing still after the motion (s)", lo=0.0, hi=600.0)
    body: OperatorBody = OperatorBody()


class Scenario(OperatorSource):
    """A generated operator motion; subclasses define ``Params`` and ``posture``."""

    Params: ClassVar[type[ScenarioParams]] = ScenarioParams
    name: ClassVar[str] = ""

    def __init__(self, params: ScenarioParams | None = None) -> None:
        self.params = params if params is not None else self.Params()
        if not isinstance(self.params, self.Params):
            raise TypeError(f"{type(self).__name__} needs {self.Params.__name__}")
        self.body = self.params.body
        self.motion_s = self._build()
        self.description = f"scenario {self.name}"

    @abstractmethod
    def _build(self) -> float:
        """Prepare the tracks; return the motion's length (s)."""

    @abstractmethod
    def posture(self, tau_s: float) -> Posture:
        """Pose set ``tau_s`` seconds into the motion (0 <= tau_s <= motion_s)."""

    @property
    def duration_s(self) -> float:
        """Standing start + motion + standing end (s)."""
        return self.params.start_s + self.motion_s + self.params.end_hold_s

    def sample(self, t_s: float) -> OperatorSample:
        """The operator's trackers at ``t_s`` (a new sample for every distinct time)."""
        tau = min(max(t_s - self.params.start_s, 0.0), self.motion_s)
        return self.posture(tau).to_sample(float(t_s), self.body)

    def finished(self, t_s: float) -> bool:
        """True after ``duration_s``."""
        return t_s >= self.duration_s

    # Helpers for subclasses.
    def _standing(self) -> Posture:
        b = self.body
        return Posture(
            waist_m=b.standing_waist_m(),
            waist_rpy_rad=np.zeros(3),
            left_foot_m=np.array([0.0, b.foot_half_width_m, 0.0]),
            right_foot_m=np.array([0.0, -b.foot_half_width_m, 0.0]),
        )


# --------------------------------------------------------------------------- scenarios


@dataclass(frozen=True)
class StandingIdleParams(ScenarioParams):
    """Quiet standing."""

    hold_s: float = param(20.0, "length of the standing phase (s)", lo=0.0, hi=3600.0)
    sway_amplitude_m: float = param(0.005, "lateral COM sway amplitude (m)", lo=0.0, hi=0.05)
    sway_frequency_hz: float = param(0.2, "sway frequency (Hz); fore-aft at 0.7x", lo=0.01, hi=2.0)


class StandingIdle(Scenario):
    """Standing still with a small Lissajous postural sway (faded in and out over 2 s)."""

    Params = StandingIdleParams
    name = "standing_idle"
    params: StandingIdleParams

    def _build(self) -> float:
        return self.params.hold_s

    def posture(self, tau_s: float) -> Posture:
        """See class docstring."""
        p = self.params
        posture = self._standing()
        fade = 2.0
        envelope = smoothstep(tau_s / fade) * smoothstep((p.hold_s - tau_s) / fade)
        w = 2.0 * math.pi * p.sway_frequency_hz * tau_s
        posture.waist_m = posture.waist_m + envelope * p.sway_amplitude_m * np.array(
            [0.5 * math.sin(0.7 * w), math.sin(w), 0.0]
        )
        return posture


@dataclass(frozen=True)
class StepInPlaceRisingParams(ScenarioParams):
    """Fig 3.11–3.13 stepping in place with rising frequency."""

    start_frequency_hz: float = param(
        0.1, "step frequency at the start of the sweep (Hz)", lo=0.01, hi=5.0
    )
    end_frequency_hz: float = param(
        1.0, "step frequency at the end of the sweep (Hz)", lo=0.01, hi=5.0
    )
    sweep_s: float = param(60.0, "length of the linear frequency sweep (s)", lo=1.0, hi=3600.0)
    com_amplitude_m: float = param(
        0.09, "COM Y square-wave amplitude about the feet's midpoint (m)", lo=0.0, hi=0.3
    )
    step_height_m: float = param(0.10, "foot lift height (m)", lo=0.0, hi=0.5)
    lift_duty: float = param(0.5, "part of each half period the swing foot is up", lo=0.05, hi=0.95)
    edge_s: float = param(0.02, "rise time of each square-wave edge (s)", lo=0.001, hi=0.5)

    def __post_init__(self) -> None:
        cls = type(self).__name__
        require(
            self.com_amplitude_m < self.body.foot_half_width_m + 0.05,
            cls,
            "com_amplitude_m",
            self.com_amplitude_m,
            "COM far outside the feet",
        )


class StepInPlaceRising(Scenario):
    """Square-wave stepping in place, frequency rising linearly (see module docstring).

    Phase ``φ(τ) = 2π (f0 τ + (f1 − f0) τ² / (2T))`` over the sweep (``f1``
    after it); the sweep ends at the first full cycle after ``T``. COM Y
    ``= A clip(sin φ / sin(π f edge), −1, 1)`` (an edge of ``edge_s``); the
    right foot is up while ``sin φ > cos(π d / 2)`` (COM on the left), the
    left foot while ``−sin φ > cos(π d / 2)``.
    """

    Params = StepInPlaceRisingParams
    name = "step_in_place_rising"
    params: StepInPlaceRisingParams

    def _build(self) -> float:
        p = self.params
        phase_end = self.phase_rad(p.sweep_s)
        cycles = math.ceil(phase_end / (2.0 * math.pi) - 1e-9)
        self._stop_s = p.sweep_s + (2.0 * math.pi * cycles - phase_end) / (
            2.0 * math.pi * p.end_frequency_hz
        )
        return self._stop_s

    def frequency_hz(self, tau_s: float) -> float:
        """Instantaneous step frequency ``tau_s`` into the motion."""
        p = self.params
        if tau_s >= p.sweep_s:
            return p.end_frequency_hz
        return (
            p.start_frequency_hz + (p.end_frequency_hz - p.start_frequency_hz) * tau_s / p.sweep_s
        )

    def phase_rad(self, tau_s: float) -> float:
        """Square-wave phase ``tau_s`` into the motion (integral of 2π f)."""
        p = self.params
        f0, f1, sweep = p.start_frequency_hz, p.end_frequency_hz, p.sweep_s
        t = min(tau_s, sweep)
        phase = 2.0 * math.pi * (f0 * t + 0.5 * (f1 - f0) * t * t / sweep)
        if tau_s > sweep:
            phase += 2.0 * math.pi * f1 * (tau_s - sweep)
        return phase

    def posture(self, tau_s: float) -> Posture:
        """See class docstring."""
        p = self.params
        posture = self._standing()
        if tau_s >= self._stop_s:
            return posture
        f = self.frequency_hz(tau_s)
        s = math.sin(self.phase_rad(tau_s))
        edge_y = math.sin(min(math.pi * f * p.edge_s, 0.5 * math.pi))
        posture.waist_m[1] = p.com_amplitude_m * min(max(s / edge_y, -1.0), 1.0)
        threshold = math.cos(0.5 * math.pi * p.lift_duty)
        edge_z = max(2.0 * math.pi * f * p.edge_s * math.sin(0.5 * math.pi * p.lift_duty), 1e-9)
        posture.right_foot_m[2] = p.step_height_m * min(max((s - threshold) / edge_z, 0.0), 1.0)
        posture.left_foot_m[2] = p.step_height_m * min(max((-s - threshold) / edge_z, 0.0), 1.0)
        return posture


@dataclass(frozen=True)
class SpiralComStepParams(ScenarioParams):
    """Fig 3.4: spiral COM input while the right foot steps forward."""

    spiral_s: float = param(12.0, "length of the spiral (s)", lo=1.0, hi=600.0)
    turns: float = param(3.0, "number of turns", lo=0.25, hi=50.0)
    radius_max_m: float = param(0.06, "final spiral radius (m)", lo=0.0, hi=0.3)
    step_at_s: float = param(5.0, "right foot lift-off, into the spiral (s)", lo=0.0, hi=600.0)
    step_duration_s: float = param(1.2, "right foot swing time (s)", lo=0.1, hi=10.0)
    step_length_m: float = param(0.20, "right foot step length forward (m)", lo=-0.5, hi=0.6)
    step_height_m: float = param(0.05, "right foot swing height (m)", lo=0.0, hi=0.4)
    return_s: float = param(
        1.5, "COM back to the feet's midpoint after the spiral (s)", lo=0.1, hi=60.0
    )

    weight_shift_s: float = param(
        0.8,
        "the spiral's centre moves over the left foot this long before lift-off and back "
        "after touch-down (s; 0 = no weight shift)",
        lo=0.0,
        hi=10.0,
    )

    def __post_init__(self) -> None:
        require(
            self.weight_shift_s <= self.step_at_s,
            type(self).__name__,
            "weight_shift_s",
            self.weight_shift_s,
            "must not start before the spiral",
        )
        require(
            self.step_at_s + self.step_duration_s <= self.spiral_s,
            type(self).__name__,
            "step_at_s",
            self.step_at_s,
            "the step must end within spiral_s",
        )


class SpiralComStep(Scenario):
    """COM ``= c(τ) + r(τ) (cos θ, sin θ)``, ``r = r_max τ/T``, ``θ = 2π n τ/T``.

    ``c`` is the midpoint of the soles, so it moves forward with the right
    foot's step (minimum-jerk in x, a ``bump`` in z) — except around the
    step, when it moves over the left foot (minimum jerk over
    ``weight_shift_s`` before lift-off, back after touch-down) as a person
    shifts their weight before stepping; without that shift the assist would
    rightly keep the foot on the floor. After the spiral the COM returns to
    ``c`` (minimum jerk).
    """

    Params = SpiralComStepParams
    name = "spiral_com_step"
    params: SpiralComStepParams

    def _build(self) -> float:
        return self.params.spiral_s + self.params.return_s

    def _right_foot(self, tau_s: float) -> Vec:
        p = self.params
        u = (tau_s - p.step_at_s) / p.step_duration_s
        return np.array(
            [p.step_length_m * min_jerk(u), -self.body.foot_half_width_m, p.step_height_m * bump(u)]
        )

    def _spiral_xy(self, tau_s: float) -> Vec:
        p = self.params
        ratio = min(tau_s / p.spiral_s, 1.0)
        angle = 2.0 * math.pi * p.turns * ratio
        return p.radius_max_m * ratio * np.array([math.cos(angle), math.sin(angle)])

    def centre_xy(self, tau_s: float) -> Vec:
        """The spiral's centre ``tau_s`` into the motion (see class docstring)."""
        p = self.params
        left = np.array([0.0, self.body.foot_half_width_m])
        midpoint = 0.5 * (left + self._right_foot(tau_s)[:2])
        if p.weight_shift_s <= 0.0:
            return midpoint
        landed_s = p.step_at_s + p.step_duration_s
        if tau_s < landed_s:
            shift = min_jerk((tau_s - p.step_at_s + p.weight_shift_s) / p.weight_shift_s)
        else:
            shift = 1.0 - min_jerk((tau_s - landed_s) / p.weight_shift_s)
        return midpoint + shift * (left - midpoint)

    def posture(self, tau_s: float) -> Posture:
        """See class docstring."""
        p = self.params
        posture = self._standing()
        posture.right_foot_m = self._right_foot(tau_s)
        centre = self.centre_xy(tau_s)
        offset = self._spiral_xy(tau_s)
        if tau_s > p.spiral_s:
            offset = offset * (1.0 - min_jerk((tau_s - p.spiral_s) / p.return_s))
        posture.waist_m[:2] = centre + offset
        return posture


@dataclass(frozen=True)
class SwayThenWalkParams(ScenarioParams):
    """Fig 3.17: sway, step in place, then walk forward."""

    sway_cycles: int = param(2, "lateral COM sway cycles", lo=0, hi=50)
    sway_period_s: float = param(3.0, "sway period (s)", lo=0.5, hi=30.0)
    sway_amplitude_m: float = param(0.07, "sway amplitude (m)", lo=0.0, hi=0.2)
    in_place_steps: int = param(2, "steps in place after the sway", lo=0, hi=50)
    steps: int = param(4, "steps forward (the last one closes the feet)", lo=0, hi=50)
    step_length_m: float = param(
        0.20, "step length: swing foot ahead of the stance foot (m)", lo=0.0, hi=0.6
    )
    step_height_m: float = param(0.08, "swing height (m)", lo=0.0, hi=0.4)
    shift_s: float = param(1.0, "COM shift onto the stance foot (s)", lo=0.1, hi=10.0)
    swing_s: float = param(0.8, "swing time (s)", lo=0.1, hi=10.0)
    com_shift_ratio: float = param(
        0.8, "COM shift toward the stance foot, fraction of the way", lo=0.0, hi=1.0
    )


class SwayThenWalk(Scenario):
    """Keyframed quasi-static gait (minimum-jerk between keyframes).

    Sway: COM Y through ±A. Each step: the COM moves over the stance foot
    (``com_shift_ratio`` of the way laterally, fully in x) in ``shift_s``;
    the swing foot travels to its target in ``swing_s`` (x minimum jerk, z up
    then down). Steps alternate, right foot first. Forward steps land
    ``step_length_m`` ahead of the stance foot; the last forward step lands
    beside it. Finally the COM returns to the feet's midpoint.
    """

    Params = SwayThenWalkParams
    name = "sway_then_walk"
    params: SwayThenWalkParams

    def _build(self) -> float:
        p, hw = self.params, self.body.foot_half_width_m
        com = Keys([0.0, 0.0])
        foot_x = [Keys([0.0]), Keys([0.0])]  # left, right
        foot_z = [Keys([0.0]), Keys([0.0])]
        t = 0.0
        extremes = [
            p.sway_amplitude_m * (1 if i % 2 == 0 else -1) for i in range(2 * p.sway_cycles)
        ]
        for i, y in enumerate(extremes):
            dt = p.sway_period_s / (4.0 if i == 0 else 2.0)
            com.move(t, t + dt, [0.0, y])
            t += dt
        if extremes:
            com.move(t, t + p.sway_period_s / 4.0, [0.0, 0.0])
            t += p.sway_period_s / 4.0
        swing = 1  # right foot first
        plan = [None] * p.in_place_steps + list(range(p.steps))
        for k in plan:
            stance = 1 - swing
            stance_x = float(foot_x[stance].last[0])
            stance_y = hw if stance == 0 else -hw
            com.move(t, t + p.shift_s, [stance_x, p.com_shift_ratio * stance_y])
            t += p.shift_s
            if k is None:
                target_x = float(foot_x[swing].last[0])
            elif k == p.steps - 1:
                target_x = stance_x
            else:
                target_x = stance_x + p.step_length_m
            foot_x[swing].move(t, t + p.swing_s, [target_x])
            foot_z[swing].move(t, t + 0.5 * p.swing_s, [p.step_height_m])
            foot_z[swing].move(t + 0.5 * p.swing_s, t + p.swing_s, [0.0])
            t += p.swing_s
            swing = stance
        mid_x = 0.5 * float(foot_x[0].last[0] + foot_x[1].last[0])
        com.move(t, t + p.shift_s, [mid_x, 0.0])
        t += p.shift_s
        self._com = com.track()
        self._foot_x = [k.track() for k in foot_x]
        self._foot_z = [k.track() for k in foot_z]
        return t

    def posture(self, tau_s: float) -> Posture:
        """See class docstring."""
        posture = self._standing()
        posture.waist_m[:2] = self._com(tau_s)
        posture.left_foot_m[0] = self._foot_x[0](tau_s)[0]
        posture.left_foot_m[2] = self._foot_z[0](tau_s)[0]
        posture.right_foot_m[0] = self._foot_x[1](tau_s)[0]
        posture.right_foot_m[2] = self._foot_z[1](tau_s)[0]
        return posture


class WalkForward(SwayThenWalk):
    """Alias of ``sway_then_walk`` under the name the system tests use."""

    name = "walk_forward"


@dataclass(frozen=True)
class TennisSwingParams(ScenarioParams):
    """Fig 3.18: forehand swings of the right hand."""

    swings: int = param(2, "number of forehands", lo=1, hi=50)
    ready_s: float = param(1.0, "ready stance before each swing (s)", lo=0.0, hi=30.0)
    backswing_s: float = param(0.9, "take-back time (s)", lo=0.1, hi=10.0)
    follow_hold_s: float = param(0.3, "pause at the end of the follow-through (s)", lo=0.0, hi=10.0)
    return_s: float = param(1.3, "back to the ready stance (s)", lo=0.1, hi=10.0)
    peak_hand_speed_mps: float = param(
        5.0, "peak right-hand speed of the forward swing (m/s)", lo=0.2, hi=30.0
    )
    torso_yaw_deg: float = param(
        35.0, "torso yaw at take-back (−) and follow-through (+) (deg)", lo=0.0, hi=80.0
    )
    com_shift_m: float = param(
        0.04, "weight transfer: COM Y right (take-back) to left (m)", lo=0.0, hi=0.09
    )
    swing_radius_m: float = param(
        0.62, "hand distance from the right shoulder, horizontal (m)", lo=0.2, hi=1.0
    )
    back_angle_deg: float = param(
        -120.0,
        "take-back direction from forward, about the right shoulder (deg)",
        lo=-180.0,
        hi=-30.0,
    )
    follow_angle_deg: float = param(80.0, "follow-through direction (deg)", lo=10.0, hi=150.0)
    back_height_m: float = param(1.25, "hand height at take-back (m)", lo=0.3, hi=2.2)
    contact_height_m: float = param(
        0.95, "hand height through the hitting point (m)", lo=0.3, hi=2.2
    )
    follow_height_m: float = param(1.45, "hand height at follow-through (m)", lo=0.3, hi=2.2)
    follow_radius_m: float = param(
        0.40, "hand distance from the shoulder at follow-through (m)", lo=0.1, hi=1.0
    )


class TennisSwing(Scenario):
    """Right hand in cylindrical coordinates ``(θ, r, z)`` about the right shoulder.

    Take-back: minimum jerk from the ready grip to ``(θ_back, R, z_back)``.
    Forward swing: ``θ`` minimum jerk to ``θ_follow``; ``r`` and ``z`` follow
    θ's progress ``s``, piecewise smoothstep through the hitting point
    (``θ = 0``, ``R``, ``z_contact``) — level through the hit. Its duration is
    chosen so the peak hand speed equals ``peak_hand_speed_mps``. The torso
    yaws −ψ → +ψ and the COM moves right → left with the same progress; the
    hand's yaw turns with θ (racket face), the head keeps 40 % of the torso yaw.
    """

    Params = TennisSwingParams
    name = "tennis_swing"
    params: TennisSwingParams

    def _build(self) -> float:
        p, b = self.params, self.body
        self._pivot = np.array(
            [0.0, -b.shoulder_half_width_m, b.waist_height_m + b.shoulder_above_waist_m]
        )
        ready = b.standing_waist_m() + b.hand_offset_m(-1) - self._pivot
        self._ready = np.array(
            [
                math.atan2(ready[1], ready[0]),
                math.hypot(ready[0], ready[1]),
                b.standing_waist_m()[2] + b.hand_offset_m(-1)[2],
            ]
        )
        self._back = np.array([math.radians(p.back_angle_deg), p.swing_radius_m, p.back_height_m])
        theta_f = math.radians(p.follow_angle_deg)
        self._follow = np.array([theta_f, p.follow_radius_m, p.follow_height_m])
        self._contact_s = -self._back[0] / (theta_f - self._back[0])
        # Peak speed scales as 1/duration: measure it for a 1 s swing.
        u = np.linspace(0.0, 1.0, 4001)
        points = np.array([self._hand_m(self._swing_cyl(min_jerk(x))) for x in u])
        speed_1s = float(np.max(np.linalg.norm(np.diff(points, axis=0), axis=1)) / (u[1] - u[0]))
        self.forward_swing_s = speed_1s / p.peak_hand_speed_mps
        self._cycle_s = (
            p.ready_s + p.backswing_s + self.forward_swing_s + p.follow_hold_s + p.return_s
        )
        return p.swings * self._cycle_s

    def _swing_cyl(self, s: float) -> Vec:
        """(θ, r, z) at forward-swing progress ``s`` ∈ [0, 1]."""
        back, follow, sc = self._back, self._follow, self._contact_s
        theta = back[0] + (follow[0] - back[0]) * s
        p = self.params
        if s <= sc:
            w = smoothstep(s / sc)
            r = back[1] + (p.swing_radius_m - back[1]) * w
            z = back[2] + (p.contact_height_m - back[2]) * w
        else:
            w = smoothstep((s - sc) / (1.0 - sc))
            r = p.swing_radius_m + (follow[1] - p.swing_radius_m) * w
            z = p.contact_height_m + (follow[2] - p.contact_height_m) * w
        return np.array([theta, r, z])

    def _hand_m(self, cyl: Vec) -> Vec:
        theta, r, z = cyl
        return np.array(
            [self._pivot[0] + r * math.cos(theta), self._pivot[1] + r * math.sin(theta), z]
        )

    def posture(self, tau_s: float) -> Posture:
        """See class docstring."""
        p = self.params
        posture = self._standing()
        local = tau_s - math.floor(tau_s / self._cycle_s) * self._cycle_s
        if tau_s >= self.motion_s:
            local = 0.0
        psi = math.radians(p.torso_yaw_deg)
        t1 = p.ready_s
        t2 = t1 + p.backswing_s
        t3 = t2 + self.forward_swing_s
        t4 = t3 + p.follow_hold_s
        if local < t1:
            cyl, yaw, com_y = self._ready, 0.0, 0.0
        elif local < t2:
            w = min_jerk((local - t1) / p.backswing_s)
            cyl = self._ready + (self._back - self._ready) * w
            yaw, com_y = -psi * w, -p.com_shift_m * w
        elif local < t3:
            s = min_jerk((local - t2) / self.forward_swing_s)
            cyl = self._swing_cyl(s)
            yaw, com_y = -psi + 2.0 * psi * s, -p.com_shift_m + 2.0 * p.com_shift_m * s
        elif local < t4:
            cyl, yaw, com_y = self._follow, psi, p.com_shift_m
        else:
            w = min_jerk((local - t4) / p.return_s)
            cyl = self._follow + (self._ready - self._follow) * w
            yaw, com_y = psi * (1.0 - w), p.com_shift_m * (1.0 - w)
        posture.waist_rpy_rad = np.array([0.0, 0.0, yaw])
        posture.waist_m[1] = com_y
        posture.head_yaw_rad = 0.4 * yaw
        posture.right_hand_m = self._hand_m(cyl)
        posture.right_hand_q = quat_from_rpy(0.0, 0.0, float(cyl[0] - self._ready[0]))
        return posture


@dataclass(frozen=True)
class HighKickParams(ScenarioParams):
    """Fig 3.19: a high kick with the right foot toward a board."""

    kick_height_m: float = param(
        0.6, "right foot height at the top of the kick: the board at 0.6 m (m)", lo=0.05, hi=1.2
    )
    kick_reach_m: float = param(
        0.45, "right foot ahead of its start at the top (m)", lo=0.0, hi=1.0
    )
    shift_s: float = param(1.5, "weight shift onto the left foot (s)", lo=0.1, hi=10.0)
    kick_s: float = param(0.35, "kick up (s)", lo=0.05, hi=5.0)
    top_hold_s: float = param(0.15, "foot held at the top (s)", lo=0.0, hi=5.0)
    retract_s: float = param(0.8, "foot back down to its start (s)", lo=0.1, hi=10.0)
    recover_s: float = param(1.5, "weight back to both feet (s)", lo=0.1, hi=10.0)
    com_shift_ratio: float = param(
        0.95, "COM shift onto the left foot, fraction of the way", lo=0.0, hi=1.0
    )
    lean_back_deg: float = param(12.0, "torso lean back at the top (deg)", lo=0.0, hi=45.0)
    foot_pitch_deg: float = param(
        -25.0, "kicking foot pitch at the top, − = toes up (deg)", lo=-90.0, hi=90.0
    )
    arms_out_m: float = param(0.10, "hands move outward for balance (m)", lo=0.0, hi=0.5)


class HighKick(Scenario):
    """Right foot on the quarter ellipse ``(a (1 − cos φ), h sin φ)``, φ: 0 → π/2 → 0.

    The foot leaves the floor vertically and arrives at the top
    (``kick_reach_m`` ahead, ``kick_height_m`` up) moving forward. φ is
    minimum jerk up (``kick_s``) and down (``retract_s``); the torso leans
    back and the foot pitches with φ; the COM is on the left foot
    (``com_shift_ratio``) from before lift-off until after touch-down.
    """

    Params = HighKickParams
    name = "high_kick"
    params: HighKickParams

    def _build(self) -> float:
        p = self.params
        half_pi = 0.5 * math.pi
        t = p.shift_s
        phi = Keys([0.0]).move(t, t + p.kick_s, [half_pi])
        t += p.kick_s + p.top_hold_s
        phi.move(t, t + p.retract_s, [0.0])
        t_down = t + p.retract_s
        self._phi = phi.track()
        com = Keys([0.0]).move(0.0, p.shift_s, [p.com_shift_ratio * self.body.foot_half_width_m])
        com.move(t_down, t_down + p.recover_s, [0.0])
        self._com_y = com.track()
        return t_down + p.recover_s

    def posture(self, tau_s: float) -> Posture:
        """See class docstring."""
        p, b = self.params, self.body
        posture = self._standing()
        phi = float(self._phi(tau_s)[0])
        rise = phi / (0.5 * math.pi)
        posture.right_foot_m = np.array(
            [
                p.kick_reach_m * (1.0 - math.cos(phi)),
                -b.foot_half_width_m,
                p.kick_height_m * math.sin(phi),
            ]
        )
        posture.right_foot_q = quat_from_rpy(0.0, math.radians(p.foot_pitch_deg) * rise, 0.0)
        posture.waist_m[1] = float(self._com_y(tau_s)[0])
        posture.waist_m[0] = -0.03 * rise  # hips move back as the leg goes up
        pitch = -math.radians(p.lean_back_deg) * rise
        posture.waist_rpy_rad = np.array([0.0, pitch, 0.0])
        # The arms open as the weight goes onto the standing foot.
        full_shift_m = p.com_shift_ratio * b.foot_half_width_m
        out = p.arms_out_m * (posture.waist_m[1] / full_shift_m if full_shift_m > 0.0 else rise)
        rot = rotation_from_rpy(0.0, pitch, 0.0)
        for side in (+1, -1):
            offset = b.hand_offset_m(side) + np.array([0.0, side * out, out])
            hand = posture.waist_m + rot @ offset
            if side > 0:
                posture.left_hand_m = hand
            else:
                posture.right_hand_m = hand
        return posture


@dataclass(frozen=True)
class ReachAndLiftParams(ScenarioParams):
    """Both hands reach forward/down, lift together, lower, return."""

    reach_s: float = param(2.0, "reach to the grasp point (s)", lo=0.1, hi=30.0)
    grasp_s: float = param(0.6, "pause at the grasp point (s)", lo=0.0, hi=30.0)
    lift_s: float = param(1.8, "lift (s)", lo=0.1, hi=30.0)
    hold_s: float = param(1.0, "hold lifted (s)", lo=0.0, hi=30.0)
    lower_s: float = param(1.8, "lower back to the grasp point (s)", lo=0.1, hi=30.0)
    release_s: float = param(0.6, "pause before returning (s)", lo=0.0, hi=30.0)
    return_s: float = param(2.0, "back to standing (s)", lo=0.1, hi=30.0)
    reach_forward_m: float = param(
        0.25, "grasp point ahead of the standing hands (m)", lo=0.0, hi=0.6
    )
    reach_down_m: float = param(0.40, "grasp point below the standing hands (m)", lo=0.0, hi=0.9)
    hand_inward_m: float = param(0.05, "each hand moves inward to grasp (m)", lo=0.0, hi=0.2)
    lift_height_m: float = param(0.45, "lift above the grasp point (m)", lo=0.0, hi=1.0)
    com_drop_m: float = param(0.10, "waist lowered at the grasp point (m)", lo=0.0, hi=0.4)
    hip_back_m: float = param(0.04, "waist moved back at the grasp point (m)", lo=0.0, hi=0.2)
    torso_pitch_deg: float = param(25.0, "forward lean at the grasp point (deg)", lo=0.0, hi=80.0)


class ReachAndLift(Scenario):
    """Hands keyframed in the world (the same displacement for both while lifting).

    The waist crouches (``com_drop_m``), moves back and leans forward while
    the hands are at the grasp point, and is upright when they are lifted.
    """

    Params = ReachAndLiftParams
    name = "reach_and_lift"
    params: ReachAndLiftParams

    def _build(self) -> float:
        p, b = self.params, self.body
        waist0 = b.standing_waist_m()
        hands0 = [waist0 + b.hand_offset_m(side) for side in (+1, -1)]
        grasp = [
            h + np.array([p.reach_forward_m, -side * p.hand_inward_m, -p.reach_down_m])
            for h, side in zip(hands0, (+1, -1), strict=True)
        ]
        lifted = [g + np.array([0.0, 0.0, p.lift_height_m]) for g in grasp]
        crouch = np.array([-p.hip_back_m, 0.0, -p.com_drop_m, math.radians(p.torso_pitch_deg)])
        stand = np.zeros(4)
        hands = [Keys(h) for h in hands0]
        body = Keys(stand)  # waist dx, dy, dz, pitch
        t = 0.0
        phases = (
            (p.reach_s, grasp, crouch, p.grasp_s),
            (p.lift_s, lifted, stand, p.hold_s),
            (p.lower_s, grasp, crouch, p.release_s),
            (p.return_s, hands0, stand, 0.0),
        )
        for duration, targets, pose, pause in phases:
            for keys, target in zip(hands, targets, strict=True):
                keys.move(t, t + duration, target)
            body.move(t, t + duration, pose)
            t += duration + pause
        self._hands = [k.track() for k in hands]
        self._body = body.track()
        self.lift_window_s = (p.reach_s + p.grasp_s, p.reach_s + p.grasp_s + p.lift_s)
        return t

    def posture(self, tau_s: float) -> Posture:
        """See class docstring."""
        posture = self._standing()
        body = self._body(tau_s)
        posture.waist_m = posture.waist_m + body[:3]
        posture.waist_rpy_rad = np.array([0.0, body[3], 0.0])
        posture.left_hand_m = self._hands[0](tau_s)
        posture.right_hand_m = self._hands[1](tau_s)
        posture.left_hand_q = _IDENTITY_Q
        posture.right_hand_q = _IDENTITY_Q
        return posture


# --------------------------------------------------------------------------- registry

#: Generator name → scenario class (``walk_forward`` is ``sway_then_walk``).
SCENARIOS: Mapping[str, type[Scenario]] = MappingProxyType(
    {
        cls.name: cls
        for cls in (
            StandingIdle,
            StepInPlaceRising,
            SpiralComStep,
            SwayThenWalk,
            WalkForward,
            TennisSwing,
            HighKick,
            ReachAndLift,
        )
    }
)


def make_scenario(
    name: str, params: Mapping[str, Any] | None = None, source: str = "scenario"
) -> Scenario:
    """Build generator ``name`` with ``params`` (its Params fields; missing = default).

    Raises:
        ConfigError: unknown name, unknown parameter key or a bad value,
            naming ``source`` (e.g. the scenario file).

    """
    cls = SCENARIOS.get(name)
    if cls is None:
        raise ConfigError(
            source, "scenario", name, f"unknown scenario (known: {sorted(SCENARIOS)})"
        )
    if params is not None and not isinstance(params, Mapping):
        raise ConfigError(source, "parameters", params, "expected a mapping")
    config = config_from_mapping(cls.Params, params or {}, source, prefix="parameters.")
    return cls(config)


@dataclass(frozen=True)
class ScenarioFile:
    """A ``config/scenarios/<name>.yaml`` file, checked."""

    path: Path
    generator: str
    parameters: Mapping[str, Any]
    duration_s: float
    description: str = ""

    @property
    def name(self) -> str:
        """File name without ``.yaml``."""
        return self.path.stem


_FILE_KEYS = {"scenario", "parameters", "duration_s", "params", "description"}


def resolve_scenario_path(name_or_path: str | Path) -> Path:
    """``config/scenarios/<name>.yaml`` for a bare name, else the path itself."""
    text = str(name_or_path)
    if text and "/" not in text and not text.endswith((".yaml", ".yml")):
        return SCENARIO_DIR / f"{text}.yaml"
    return Path(text)


def load_scenario_file(name_or_path: str | Path) -> ScenarioFile:
    """Read and check a scenario file (keys in the module docstring).

    Raises:
        ConfigError: missing file, YAML error, unknown key, wrong types,
            unknown generator or generator parameter — naming the file.

    """
    path = resolve_scenario_path(name_or_path)
    source = str(path)
    if not str(name_or_path):
        raise ConfigError("parameters", "scenario", "", "no scenario given")
    if not path.is_file():
        known = sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))
        raise ConfigError(
            source,
            "<file>",
            str(name_or_path),
            f"no such scenario file (config/scenarios has {known})",
        )
    try:
        data = safe_load_unique(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(source, "<yaml>", None, str(exc).replace("\n", " ")) from None
    if not isinstance(data, Mapping):
        raise ConfigError(source, "<root>", data, "expected a mapping")
    unknown = sorted(set(data) - _FILE_KEYS)
    if unknown:
        raise ConfigError(
            source, unknown[0], data[unknown[0]], f"unknown key (known: {sorted(_FILE_KEYS)})"
        )
    generator = data.get("scenario")
    if not isinstance(generator, str):
        raise ConfigError(source, "scenario", generator, "expected a generator name")
    parameters = data.get("parameters") or {}
    if not isinstance(parameters, Mapping):
        raise ConfigError(source, "parameters", parameters, "expected a mapping")
    scenario = make_scenario(generator, parameters, source)  # checks name and parameters
    duration = data.get("duration_s", scenario.duration_s)
    if isinstance(duration, bool) or not isinstance(duration, int | float) or not duration > 0:
        raise ConfigError(source, "duration_s", duration, "expected a number > 0")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ConfigError(source, "description", description, "expected a string")
    return ScenarioFile(path, generator, dict(parameters), float(duration), description)


def scenario_from_file(name_or_path: str | Path) -> Scenario:
    """The scenario a file describes (see :func:`load_scenario_file`)."""
    spec = load_scenario_file(name_or_path)
    scenario = make_scenario(spec.generator, spec.parameters, str(spec.path))
    scenario.description = f"scenario {spec.name} ({spec.generator})"
    return scenario
