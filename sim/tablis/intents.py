"""Built-in operator intents: where the virtual operator wants its hands and feet (master frame).

An intent is a function of time giving, per end effector (``LIMBS`` order),
a target position and rotation plus the force the operator adds on its own
(a foot pressing on the floor). The virtual operator
(:mod:`sim.tablis.operator`) pulls the grips and pedals towards the targets
through a human-like impedance. Intents:

* :class:`StandIntent` — rest at the home posture, feet lightly on the floor;
* :class:`WalkIntent` — walk on the virtual floor, in place (``step_length_m``
  0) or forward as on a treadmill: the swing foot is carried forward and
  set down, the stance foot slides back under the saddle at the walking
  speed; :meth:`WalkIntent.walked_distance_m` is the distance the operator
  means to walk (the integral of the stance feet's backward slide), the
  ground truth for the odometry;
* :class:`ShakeLegIntent` — shake one pedal along x, y, z and in yaw, as
  the back-drivability test of thesis Fig 4.16 shakes the leg by hand;
* :class:`ReachIntent` — reach out with one hand and come back;
* :class:`HouseworkIntent` — push a box aside with one hand, then step into
  the freed space with one foot (thesis 6.2, Fig 6.5);
* :class:`OperatorScenarioIntent` — any motion of the operator scenario
  library (``tablis_teleop.core.operator.scenarios``: tennis swing, high
  kick, walking, ...), mapped onto the seated operator.

Motions are smooth (minimum-jerk segments, cubic Hermite swings) so the
targets have continuous velocities like a human's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from tablis_teleop.core.types import LIMBS

Vec = NDArray[np.float64]
LEFT_HAND, RIGHT_HAND, LEFT_FOOT, RIGHT_FOOT = range(4)


@dataclass(frozen=True, eq=False)
class LimbTargets:
    """Targets of the four end effectors at one instant (master frame, ``LIMBS`` order).

    Attributes:
        position_m: (4, 3) target positions.
        rotation: (4, 3, 3) target rotations.
        feedforward_wrench: (4, 6) force / moment the operator applies on its
            own, on the device (N, N m): e.g. a foot pressing down is −z.
        stance: (left, right) the operator means this foot to be on the floor.

    """

    position_m: Vec
    rotation: Vec
    feedforward_wrench: Vec
    stance: tuple[bool, bool] = (True, True)


@dataclass(frozen=True)
class HomePose:
    """Home end-effector positions (level grips and pedals), ``LIMBS`` order."""

    position_m: Vec  # (4, 3)

    @staticmethod
    def of(positions_m: object) -> HomePose:
        """From a (4, 3) array-like."""
        return HomePose(np.asarray(positions_m, dtype=np.float64).reshape(len(LIMBS), 3))


def min_jerk(u: float) -> float:
    """Minimum-jerk blend 10u³ − 15u⁴ + 6u⁵ on [0, 1]."""
    u = min(max(u, 0.0), 1.0)
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))


def smoothstep(u: float) -> float:
    """3u² − 2u³ on [0, 1]."""
    u = min(max(u, 0.0), 1.0)
    return u * u * (3.0 - 2.0 * u)


def _level(n: int = len(LIMBS)) -> Vec:
    return np.repeat(np.eye(3)[None, :, :], n, axis=0)


class Intent:
    """Base: a named, timed target generator."""

    name = "intent"
    duration_s = 0.0

    def targets(self, t_s: float) -> LimbTargets:
        """Targets at time ``t_s`` (s from the start of the intent)."""
        raise NotImplementedError


class StandIntent(Intent):
    """Rest at home; each foot presses down with ``foot_load_n``."""

    name = "stand"

    def __init__(self, home: HomePose, duration_s: float = 5.0, foot_load_n: float = 10.0) -> None:
        self.home = home
        self.duration_s = duration_s
        self.foot_load_n = foot_load_n

    def targets(self, t_s: float) -> LimbTargets:
        """Constant targets."""
        ff = np.zeros((len(LIMBS), 6))
        ff[LEFT_FOOT, 2] = ff[RIGHT_FOOT, 2] = -self.foot_load_n
        return LimbTargets(self.home.position_m.copy(), _level(), ff, (True, True))


class WalkIntent(Intent):
    """Walk ``steps`` steps on the virtual floor (see module docstring).

    Args:
        home: home pose (feet on the floor).
        steps: number of steps (swing phases; two per gait cycle).
        step_length_m: distance walked per step (0: walking in place).
        period_s: gait cycle (two steps).
        stance_fraction: share of a cycle each foot is on the floor (> 0.5:
            double stance in between).
        lift_m: swing foot clearance.
        foot_load_n: how hard a stance foot presses on the floor (N).
        start_s: standing still before the first step (and after the last).

    """

    name = "walk"

    def __init__(
        self,
        home: HomePose,
        steps: int = 10,
        step_length_m: float = 0.2,
        period_s: float = 1.6,
        stance_fraction: float = 0.6,
        lift_m: float = 0.08,
        foot_load_n: float = 10.0,
        start_s: float = 1.0,
    ) -> None:
        if not 0.5 < stance_fraction < 1.0:
            raise ValueError(f"stance_fraction {stance_fraction} must be within (0.5, 1)")
        self.home = home
        self.steps = steps
        self.step_length_m = step_length_m
        self.period_s = period_s
        self.beta = stance_fraction
        self.lift_m = lift_m
        self.foot_load_n = foot_load_n
        self.start_s = start_s
        self.walk_s = 0.5 * steps * period_s
        self.duration_s = start_s + self.walk_s + start_s
        self.name = "walk_forward" if step_length_m > 0.0 else "walk_in_place"
        # Stance slide: a foot moves 2a back during β T, i.e. the walking
        # speed; per step (half a cycle) the operator walks speed · T / 2.
        speed = step_length_m / (0.5 * period_s)
        self.amplitude_m = 0.5 * speed * stance_fraction * period_s
        self._truth_t, self._truth = self._integrate_truth()

    def _envelope(self, t_walk: float) -> float:
        """0 → 1 over the first half cycle, 1 → 0 over the last (smoothstep)."""
        ramp = 0.5 * self.period_s
        return smoothstep(t_walk / ramp) * smoothstep((self.walk_s - t_walk) / ramp)

    def _foot(self, phase: float, envelope: float) -> tuple[float, float, bool, float]:
        """(x offset, z, stance, load share) of one foot at gait ``phase``."""
        beta = self.beta
        if phase < beta:
            u = phase / beta
            load = smoothstep(u / 0.15) * smoothstep((1.0 - u) / 0.15)
            return envelope * self.amplitude_m * (1.0 - 2.0 * u), 0.0, True, load
        u = (phase - beta) / (1.0 - beta)
        # Cubic Hermite from -1 to +1 whose end slopes match the stance slide.
        slope = -2.0 * (1.0 - beta) / beta
        h00, h10 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u
        h01, h11 = -2 * u**3 + 3 * u**2, u**3 - u**2
        x = -h00 + slope * h10 + h01 + slope * h11
        z = self.lift_m * min(1.0, 2.0 * envelope + 0.2) * math.sin(math.pi * u) ** 2
        return envelope * self.amplitude_m * x, z, False, 0.0

    def _feet(self, t_s: float) -> tuple[tuple[float, float, bool, float], ...]:
        t_walk = t_s - self.start_s
        if t_walk <= 0.0 or t_walk >= self.walk_s:
            return (0.0, 0.0, True, 1.0), (0.0, 0.0, True, 1.0)
        envelope = self._envelope(t_walk)
        phase = (t_walk / self.period_s) % 1.0
        return self._foot(phase, envelope), self._foot((phase + 0.5) % 1.0, envelope)

    def targets(self, t_s: float) -> LimbTargets:
        """Targets at ``t_s``: hands at home, feet walking."""
        position = self.home.position_m.copy()
        ff = np.zeros((len(LIMBS), 6))
        stance = []
        for limb, (dx, z, on_floor, load) in zip(
            (LEFT_FOOT, RIGHT_FOOT), self._feet(t_s), strict=True
        ):
            position[limb, 0] += dx
            position[limb, 2] += z
            ff[limb, 2] = -self.foot_load_n * load
            stance.append(on_floor)
        return LimbTargets(position, _level(), ff, (stance[0], stance[1]))

    def _integrate_truth(self, dt_s: float = 1e-3) -> tuple[Vec, Vec]:
        t = np.arange(0.0, self.duration_s + dt_s, dt_s)
        xs = np.array([[f[0] for f in self._feet(ti)] for ti in t])
        on = np.array([[f[2] for f in self._feet(ti)] for ti in t])
        slide = -np.diff(xs, axis=0)  # backward slide of each foot per step
        both = on[1:] & on[:-1]
        count = both.sum(axis=1)
        increment = np.where(count > 0, (slide * both).sum(axis=1) / np.maximum(count, 1), 0.0)
        return t, np.concatenate([[0.0], np.cumsum(increment)])

    def walked_distance_m(self, t_s: float) -> float:
        """Distance the operator means to have walked by ``t_s`` (m)."""
        return float(np.interp(t_s, self._truth_t, self._truth))


class ShakeLegIntent(Intent):
    """Shake one pedal along x, y, z, then in yaw, around a base pose (thesis Fig 4.16).

    Each axis: ``settle_s`` still, ``cycles`` sine cycles at ``frequency_hz``
    under a raised-cosine envelope. The pedal first moves (minimum jerk,
    ``approach_s``) from home to ``base_offset_m`` from home.
    """

    name = "shake_leg"
    AXES = ("x", "y", "z", "yaw")

    def __init__(
        self,
        home: HomePose,
        limb: str = "left_foot",
        base_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
        amplitude_m: float = 0.06,
        amplitude_rad: float = 0.3,
        frequency_hz: float = 1.0,
        cycles: int = 3,
        settle_s: float = 0.5,
        approach_s: float = 1.5,
        axes: tuple[str, ...] = AXES,
    ) -> None:
        self.home = home
        self.limb = LIMBS.index(limb)
        self.base_offset_m = np.asarray(base_offset_m, dtype=np.float64)
        self.amplitude_m = amplitude_m
        self.amplitude_rad = amplitude_rad
        self.frequency_hz = frequency_hz
        self.cycles = cycles
        self.settle_s = settle_s
        self.approach_s = approach_s
        self.axes = axes
        self.segment_s = settle_s + cycles / frequency_hz
        self.duration_s = approach_s + len(axes) * self.segment_s + settle_s

    def window(self, axis: str) -> tuple[float, float]:
        """(start, end) time of the shaking of ``axis`` (s)."""
        k = self.axes.index(axis)
        start = self.approach_s + k * self.segment_s + self.settle_s
        return start, start + self.cycles / self.frequency_hz

    def targets(self, t_s: float) -> LimbTargets:
        """Targets at ``t_s``: the shaken pedal moves, the rest rests at home."""
        position = self.home.position_m.copy()
        rotation = _level()
        position[self.limb] += self.base_offset_m * min_jerk(t_s / self.approach_s)
        for axis in self.axes:
            start, end = self.window(axis)
            if start <= t_s < end:
                tau = (t_s - start) / (end - start)
                value = (
                    0.5
                    * (1.0 - math.cos(2 * math.pi * tau))
                    * math.sin(2 * math.pi * self.frequency_hz * (t_s - start))
                )
                if axis == "yaw":
                    rotation[self.limb] = pin.exp3(np.array([0.0, 0.0, self.amplitude_rad * value]))
                else:
                    position[self.limb, "xyz".index(axis)] += self.amplitude_m * value
        ff = np.zeros((len(LIMBS), 6))
        return LimbTargets(position, rotation, ff, (False, False))


class ReachIntent(Intent):
    """Reach with one hand to ``offset_m`` from home and back (minimum jerk), then rest."""

    name = "reach"

    def __init__(
        self,
        home: HomePose,
        limb: str = "right_hand",
        offset_m: tuple[float, float, float] = (0.2, 0.0, 0.1),
        move_s: float = 1.0,
        hold_s: float = 1.0,
        foot_load_n: float = 10.0,
    ) -> None:
        self.home = home
        self.limb = LIMBS.index(limb)
        self.offset_m = np.asarray(offset_m, dtype=np.float64)
        self.move_s = move_s
        self.hold_s = hold_s
        self.foot_load_n = foot_load_n
        self.duration_s = 0.5 + 2 * move_s + 2 * hold_s

    def targets(self, t_s: float) -> LimbTargets:
        """Targets at ``t_s``."""
        t = t_s - 0.5
        out = min_jerk(t / self.move_s)
        back = min_jerk((t - self.move_s - self.hold_s) / self.move_s)
        position = self.home.position_m.copy()
        position[self.limb] += self.offset_m * (out - back)
        ff = np.zeros((len(LIMBS), 6))
        ff[LEFT_FOOT, 2] = ff[RIGHT_FOOT, 2] = -self.foot_load_n
        return LimbTargets(position, _level(), ff, (True, True))


class PressIntent(Intent):
    """Both grips down by ``depth_m`` (minimum jerk), held, and back up (thesis Fig 5.10-5.11).

    Through the bilateral graph the slave's hands follow the grips down onto
    the blocks of the ``contact_blocks`` scene; the hold is where the
    fed-back contact force shows whether the loop rings. The feet stay on the
    virtual floor with ``foot_load_n`` each, so the slave keeps double support.
    """

    name = "press"

    def __init__(
        self,
        home: HomePose,
        depth_m: float = 0.12,
        move_s: float = 0.6,
        hold_s: float = 3.0,
        rest_s: float = 0.5,
        foot_load_n: float = 150.0,
    ) -> None:
        self.home = home
        self.depth_m = depth_m
        self.move_s = move_s
        self.hold_s = hold_s
        self.rest_s = rest_s
        self.foot_load_n = foot_load_n
        self.duration_s = rest_s + 2 * move_s + hold_s + rest_s

    def targets(self, t_s: float) -> LimbTargets:
        """Targets at ``t_s``: the grips go down, stay, come back; the feet rest."""
        t = t_s - self.rest_s
        down = min_jerk(t / self.move_s) - min_jerk((t - self.move_s - self.hold_s) / self.move_s)
        position = self.home.position_m.copy()
        position[LEFT_HAND, 2] -= self.depth_m * down
        position[RIGHT_HAND, 2] -= self.depth_m * down
        ff = np.zeros((len(LIMBS), 6))
        ff[LEFT_FOOT, 2] = ff[RIGHT_FOOT, 2] = -self.foot_load_n
        return LimbTargets(position, _level(), ff, (True, True))


class CarryIntent(Intent):
    """Dual-arm carry (thesis 6.4): reach both grips, hold, lift, then walk forward carrying.

    Both grips move by the same offsets (minimum jerk) and keep their level
    rotation, so their relative pose never changes: ``reach_offset_m`` over
    ``move_s`` (down onto the object's handles; a reach forward of 5 cm let the
    slave, its 7 kg load held further out, lean forward onto the table within
    3 s through the graph), ``hold_s`` still (the slave grasps it
    then: ``humanoid_sim``'s ``grasp_at_s``), ``lift_m`` up over ``move_s``,
    ``settle_s`` still holding it up, and from ``walk_start_s`` (intent time)
    on the feet walk forward exactly as
    :class:`WalkIntent`'s (``steps``, ``step_length_m``, ``period_s``) while
    the grips stay lifted. :meth:`walked_distance_m` is the walk's.
    """

    name = "carry"

    def __init__(
        self,
        home: HomePose,
        reach_offset_m: tuple[float, float, float] = (0.0, 0.0, -0.02),
        lift_m: float = 0.05,
        move_s: float = 1.0,
        hold_s: float = 1.5,
        settle_s: float = 5.0,
        steps: int = 10,
        step_length_m: float = 0.1,
        period_s: float = 3.2,
        foot_load_n: float = 150.0,
    ) -> None:
        self.home = home
        self.reach_offset_m = np.asarray(reach_offset_m, dtype=np.float64)
        self.lift_m = lift_m
        self.move_s = move_s
        self.hold_s = hold_s
        self.walk_start_s = 2 * move_s + hold_s + settle_s
        self.walk = WalkIntent(home, steps=steps, step_length_m=step_length_m, period_s=period_s,
                               foot_load_n=foot_load_n, start_s=self.walk_start_s)  # fmt: skip
        self.duration_s = self.walk.duration_s

    def hands_offset_m(self, t_s: float) -> Vec:
        """Offset of both grips from home at ``t_s`` (m)."""
        reach = min_jerk(t_s / self.move_s)
        lift = min_jerk((t_s - self.move_s - self.hold_s) / self.move_s)
        return self.reach_offset_m * reach + np.array([0.0, 0.0, self.lift_m * lift])

    def targets(self, t_s: float) -> LimbTargets:
        """The walk's feet; both grips at home plus :meth:`hands_offset_m`."""
        out = self.walk.targets(t_s)
        position = out.position_m.copy()
        position[[LEFT_HAND, RIGHT_HAND]] += self.hands_offset_m(t_s)
        return LimbTargets(position, out.rotation, out.feedforward_wrench, out.stance)

    def walked_distance_m(self, t_s: float) -> float:
        """Distance the operator means to have walked by ``t_s`` (m)."""
        return self.walk.walked_distance_m(t_s)


class HouseworkIntent(Intent):
    """Push a chair-sized box aside with one hand, then step into the freed space (thesis Fig 6.5).

    Made for the ``chair_box`` scene (the box stands in front of the robot,
    its left face just inside the left hand's gripper): the pushing grip moves
    (minimum jerk) by ``approach_offset_m`` over ``approach_s`` to the pre-push
    point beside the box, rests ``hold_s``, moves by ``push_offset_m`` over
    ``push_s`` (the push: the box slides on the floor), rests ``hold_s`` and
    goes straight back home over ``return_s``. The other grip goes up by
    ``clear_lift_m`` during the approach and stays up, clear of the pushed
    box (whose right face ends a few cm from that gripper's home). From :attr:`step_start_s`
    (hands done) the ``step_limb`` pedal steps alone: its load ramps off over
    ``shift_s`` (the slave shifts its COM onto the other foot meanwhile), it
    swings over ``swing_s`` by ``step_offset_m`` with ``step_lift_m``
    clearance: sideways during the first ``lateral_share`` of the swing,
    then forward (minimum jerk each; up over the first quarter, down over the
    last, smoothstep), so that the whole leg is beside the pushed box before
    the knee comes forward (a diagonal swing, through the graph, drove the
    thigh and shin into the box's back face and shoved it 0.1 m forward),
    and its load ramps back over ``shift_s``. A single step with no stance slide: the
    odometry does not move, the stepping foot lands ``step_offset_m`` (×
    the tracker scale) from where it stood; only that foot steps because the
    other foot's path is where the box was pushed to.

    Offsets are in the master frame (x forward, y left, z up); the slave's
    hand and foot move by the tracker's scale (0.96) times them.
    """

    name = "housework"

    def __init__(
        self,
        home: HomePose,
        push_limb: str = "left_hand",
        approach_offset_m: tuple[float, float, float] = (0.08, 0.0, -0.06),
        push_offset_m: tuple[float, float, float] = (0.0, -0.34, 0.0),
        clear_lift_m: float = 0.2,
        approach_s: float = 1.2,
        hold_s: float = 0.3,
        push_s: float = 2.0,
        return_s: float = 1.2,
        step_limb: str = "left_foot",
        step_offset_m: tuple[float, float, float] = (0.40, 0.13, 0.0),
        step_lift_m: float = 0.06,
        lateral_share: float = 0.4,
        shift_s: float = 0.6,
        swing_s: float = 2.5,
        rest_s: float = 1.0,
        foot_load_n: float = 150.0,
    ) -> None:
        if push_limb not in ("left_hand", "right_hand"):
            raise ValueError(f"push_limb {push_limb!r} must be left_hand or right_hand")
        if step_limb not in ("left_foot", "right_foot"):
            raise ValueError(f"step_limb {step_limb!r} must be left_foot or right_foot")
        self.home = home
        self.push_limb = LIMBS.index(push_limb)
        self.other_hand = RIGHT_HAND if self.push_limb == LEFT_HAND else LEFT_HAND
        self.step_limb = LIMBS.index(step_limb)
        self.approach_offset_m = np.asarray(approach_offset_m, dtype=np.float64)
        self.push_offset_m = np.asarray(push_offset_m, dtype=np.float64)
        self.clear_lift_m = clear_lift_m
        self.approach_s, self.hold_s = approach_s, hold_s
        self.push_s, self.return_s = push_s, return_s
        self.step_offset_m = np.asarray(step_offset_m, dtype=np.float64)
        self.step_lift_m = step_lift_m
        if not 0.0 < lateral_share < 1.0:
            raise ValueError(f"lateral_share {lateral_share} must be within (0, 1)")
        self.lateral_share = lateral_share
        self.shift_s, self.swing_s, self.rest_s = shift_s, swing_s, rest_s
        self.foot_load_n = foot_load_n
        self.push_start_s = approach_s + hold_s
        self.push_end_s = self.push_start_s + push_s
        self.return_start_s = self.push_end_s + hold_s
        self.step_start_s = self.return_start_s + return_s
        self.swing_start_s = self.step_start_s + shift_s
        self.swing_end_s = self.swing_start_s + swing_s
        self.duration_s = self.swing_end_s + shift_s + rest_s

    def hand_offset_m(self, t_s: float) -> Vec:
        """Offset of the pushing grip from home at ``t_s`` (m)."""
        out = self.approach_offset_m * min_jerk(t_s / self.approach_s)
        out = out + self.push_offset_m * min_jerk((t_s - self.push_start_s) / self.push_s)
        return out * (1.0 - min_jerk((t_s - self.return_start_s) / self.return_s))

    def foot_offset_m(self, t_s: float) -> Vec:
        """Offset of the stepping pedal from home at ``t_s`` (m): up, sideways, forward, down."""
        u = (t_s - self.swing_start_s) / self.swing_s
        share = self.lateral_share
        x, y, z = self.step_offset_m
        lift = self.step_lift_m * smoothstep(u / 0.25) * smoothstep((1.0 - u) / 0.25)
        return np.array([
            x * min_jerk((u - share) / (1.0 - share)),
            y * min_jerk(u / share),
            z * min_jerk(u) + (lift if 0.0 < u < 1.0 else 0.0),
        ])  # fmt: skip

    def step_load(self, t_s: float) -> float:
        """Share (0..1) of ``foot_load_n`` the stepping pedal presses with at ``t_s``."""
        off = smoothstep((t_s - self.step_start_s) / self.shift_s)
        on = smoothstep((t_s - self.swing_end_s) / self.shift_s)
        return 1.0 - off + on

    def targets(self, t_s: float) -> LimbTargets:
        """Targets at ``t_s``: push, withdraw, then one step (see class docstring)."""
        position = self.home.position_m.copy()
        position[self.push_limb] += self.hand_offset_m(t_s)
        position[self.other_hand, 2] += self.clear_lift_m * min_jerk(t_s / self.approach_s)
        position[self.step_limb] += self.foot_offset_m(t_s)
        ff = np.zeros((len(LIMBS), 6))
        ff[LEFT_FOOT, 2] = ff[RIGHT_FOOT, 2] = -self.foot_load_n
        ff[self.step_limb, 2] *= self.step_load(t_s)
        swinging = self.swing_start_s < t_s < self.swing_end_s
        stance = (
            not (swinging and self.step_limb == LEFT_FOOT),
            not (swinging and self.step_limb == RIGHT_FOOT),
        )
        return LimbTargets(position, _level(), ff, stance)


class OperatorScenarioIntent(Intent):
    """A motion of the operator scenario library (core/operator/scenarios.py) on TABLIS.

    The library gives a standing operator's trackers in the world; seated on
    TABLIS only their motion relative to the waist matters (the saddle
    carries the body). Each limb's target is its home pose plus the change
    of the limb's pose relative to the waist (in the waist's yaw frame)
    since the scenario's start; feet keep z ≥ 0 and press down with
    ``foot_load_n`` while the scenario's foot is on its floor. A walk in the
    world becomes a walk on the virtual floor: relative to the waist, a
    stance foot slides back exactly as on a treadmill.
    """

    def __init__(self, home: HomePose, scenario: object, foot_load_n: float = 10.0) -> None:
        from tablis_teleop.core.operator.sample import TRACKERS

        self.home = home
        self.scenario = scenario
        self.foot_load_n = foot_load_n
        self.name = f"scenario:{scenario.name}"  # type: ignore[attr-defined]
        self.duration_s = float(scenario.duration_s)  # type: ignore[attr-defined]
        self._rows = [TRACKERS.index(limb) for limb in LIMBS]
        self._waist = TRACKERS.index("waist")
        self._reference = self._relative(0.0)

    def _relative(self, t_s: float) -> tuple[Vec, Vec, Vec]:
        """Limb positions / rotations relative to the waist (yaw frame) and absolute foot z."""
        poses = self.scenario.sample(t_s).poses  # type: ignore[attr-defined]
        waist = poses[self._waist]
        qw = waist[3:]
        yaw = math.atan2(2 * (qw[3] * qw[2] + qw[0] * qw[1]), 1 - 2 * (qw[1] ** 2 + qw[2] ** 2))
        undo = pin.exp3(np.array([0.0, 0.0, -yaw]))
        positions = np.array([undo @ (poses[r, :3] - waist[:3]) for r in self._rows])
        rotations = np.array(
            [
                undo @ pin.Quaternion(poses[r, 6], *poses[r, 3:6]).toRotationMatrix()
                for r in self._rows
            ]
        )
        return positions, rotations, np.array([poses[r, 2] for r in self._rows])

    def targets(self, t_s: float) -> LimbTargets:
        """Home plus the scenario's limb motion relative to the waist."""
        positions, rotations, heights = self._relative(t_s)
        p0, r0, z0 = self._reference
        position = self.home.position_m + (positions - p0)
        rotation = np.array([rotations[i] @ r0[i].T for i in range(len(LIMBS))])
        ff = np.zeros((len(LIMBS), 6))
        stance = []
        for limb in (LEFT_FOOT, RIGHT_FOOT):
            lift = max(heights[limb] - z0[limb], 0.0)
            position[limb, 2] = self.home.position_m[limb, 2] + lift
            on_floor = lift < 0.01
            ff[limb, 2] = -self.foot_load_n if on_floor else 0.0
            stance.append(on_floor)
        return LimbTargets(position, rotation, ff, (stance[0], stance[1]))


INTENTS = ("stand", "walk_in_place", "walk_forward", "shake_leg", "reach", "scenario", "press",
           "carry", "housework")  # fmt: skip


def make_intent(name: str, home: HomePose, **kwargs: object) -> Intent:
    """An intent by name (one of :data:`INTENTS`); ``kwargs`` go to its constructor."""
    if name == "stand":
        return StandIntent(home, **kwargs)  # type: ignore[arg-type]
    if name == "walk_in_place":
        return WalkIntent(home, **{"step_length_m": 0.0, **kwargs})  # type: ignore[arg-type]
    if name == "walk_forward":
        return WalkIntent(home, **kwargs)  # type: ignore[arg-type]
    if name == "shake_leg":
        return ShakeLegIntent(home, **kwargs)  # type: ignore[arg-type]
    if name == "reach":
        return ReachIntent(home, **kwargs)  # type: ignore[arg-type]
    if name == "press":
        return PressIntent(home, **kwargs)  # type: ignore[arg-type]
    if name == "carry":
        return CarryIntent(home, **kwargs)  # type: ignore[arg-type]
    if name == "housework":
        return HouseworkIntent(home, **kwargs)  # type: ignore[arg-type]
    if name == "scenario" or name.startswith("scenario:"):
        from tablis_teleop.core.operator.scenarios import make_scenario

        generator = str(kwargs.pop("scenario", name.partition(":")[2]))
        parameters = kwargs.pop("parameters", None)
        scenario = make_scenario(generator, parameters)  # type: ignore[arg-type]
        return OperatorScenarioIntent(home, scenario, **kwargs)  # type: ignore[arg-type]
    raise ValueError(f"unknown intent {name!r} (known: {', '.join(INTENTS)})")
