r"""Per-cycle operator → robot whole-body targets (thesis 3.6, [impl] defaults).

:class:`OperatorTracker` ``.step(t_s, sample)`` runs once per control cycle
(500 Hz) with the newest source sample (or None) and returns the robot's
:class:`~tablis_teleop.core.types.WholeBodyTargets` plus its state.

Per new sample, in this order:

0. **time** — a source stamps its samples on the tracker's time line, at or
   before the cycle's time. A sample older than one already seen (a reordered
   or repeated-late sample, a clock that jumped back) is rejected (kind
   ``stale``), one stamped after the cycle's time (a clock that jumped ahead)
   too (kind ``future``): accepted, it would hide every real sample until
   time caught up with it and widen the teleport guard by the jump. The same
   sample again (equal time) is "no new data", not a rejection;
1. **validate** — non-finite values, non-unit quaternions, negative forces:
   the sample is rejected (counted, kind ``invalid``).
2. **left/right swap guard** ([impl]: swapped automatically if the input
   crosses). In the waist's heading frame the left hand (foot) must be to the
   left of the right one. When the pair crosses by more than
   ``swap_margin_m`` the pair's two rows are exchanged — e.g. two tracker IDs
   assigned the wrong way round — until it uncrosses by the same margin
   (hysteresis). Hands and feet are checked independently; the foot forces
   are separate sensors and are never exchanged.
3. **teleport guard** — a tracker farther than ``teleport_distance_m +
   max_tracker_speed_mps · Δt`` from its last accepted position (Δt between
   the two samples' times) is a tracking glitch: the sample is rejected
   (kind ``teleport``). The allowance grows with Δt so an operator who moved
   during a dropout is picked up again; a tracker that stays 1 m off is
   therefore followed again after ≈ (1 − 0.3)/2 = 0.35 s, blended in.
4. **contact intent** from the sole forces, per foot with hysteresis
   ([impl]): LIFTED below ``lift_force_n`` (20 N), LANDED above
   ``land_force_n`` (50 N), unchanged in between (UNKNOWN until first decided).
5. **retargeting** with the kinematics
   :class:`~tablis_teleop.core.kinematics.retarget.Retargeter`:
   ``p_robot = p_robot,0 + scale (p_op − p_op,0)``, relative rotations.

Phases (``TrackerPhase``):

* WAITING — no valid sample yet: the robot's initial pose.
* COUNTDOWN — ``countdown_s`` (5 s [impl]) from the first valid sample:
  still the robot's initial pose. At its end the current input becomes the
  operator's initial pose (unless :meth:`calibrate` set one meanwhile) and
  following starts, blended in over ``blend_s`` (smoothstep, positions
  linear, orientations slerp). A countdown that ends during a dropout waits
  for input.
* SYNC — following. :meth:`calibrate` takes the current input as the new
  operator initial pose (so the robot returns to its initial pose, blended).
* IDLE / HOLD — requested with :meth:`set_mode` (the ``/teleop/set_mode``
  hook): IDLE blends to the robot's initial pose and forgets the
  calibration (SYNC again restarts the countdown); HOLD freezes the targets
  (leaving it blends back into following).

**Dropout**: no accepted sample for more than ``input_timeout_s`` (0.1 s).
The last targets are held with both contact intents LANDED — the operator's
intent is unknown, and both feet on the floor is the safe one — and the
targets say for how long (``WholeBodyTargets.held_s``, the time since the
last accepted sample; 0 while following). The safe posture itself is the
balance assist's: once ``held_s`` passes its input timeout it centres the
COM between the *robot's* feet and lands them (the tracker cannot: it knows
the operator's feet, and after a stop mid-swing the operator's held swing
foot is not where the robot's foot is). When valid input returns, following
resumes blended from the held targets. Rejected samples never reach the
output: the previous targets are repeated.

Outside SYNC (WAITING, COUNTDOWN, IDLE, HOLD) both intents are LANDED too,
matching the double-support posture being commanded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

from tablis_teleop.core.config import param, require
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.kinematics.retarget import RetargetConfig, Retargeter
from tablis_teleop.core.kinematics.whole_body_ik import (
    FrameTarget,
    IkTargets,
    quaternion_xyzw_from_rotation,
    rotation_from_quaternion_xyzw,
)
from tablis_teleop.core.operator.sample import (
    HEAD,
    LEFT_FOOT,
    LEFT_HAND,
    RIGHT_FOOT,
    RIGHT_HAND,
    TRACKERS,
    WAIST,
    OperatorSample,
    quat_slerp,
    yaw_from_quat,
)
from tablis_teleop.core.types import ContactIntent, Pose, WholeBodyTargets

Vec = NDArray[np.float64]

REJECTION_KINDS = ("invalid", "teleport", "stale", "future")
# A sample may be stamped this far after the cycle's time (float rounding of a
# replay's playback time); anything later is from a clock that jumped ahead.
STAMP_TOLERANCE_S = 1e-6


@dataclass(frozen=True)
class TrackerConfig:
    """Settings of :class:`OperatorTracker` (module docstring)."""

    scale: float = param(0.96, "human→robot displacement scale ([impl] 0.96)", lo=0.1, hi=10.0)
    lateral_scale: float = param(
        0.0, "world-y displacement scale instead of scale (0: scale)", lo=0.0, hi=10.0
    )
    countdown_s: float = param(
        5.0, "countdown before sync starts (s) ([impl] 5 s)", lo=0.0, hi=600.0
    )
    blend_s: float = param(
        1.0,
        "blend time into following, after calibration, dropout and mode changes (s)",
        lo=0.0,
        hi=60.0,
    )
    input_timeout_s: float = param(
        0.1, "no valid input for longer than this is a dropout (s)", lo=0.001, hi=60.0
    )
    teleport_distance_m: float = param(
        0.3,
        "largest jump of a tracker between samples (m), plus the speed allowance",
        lo=0.01,
        hi=10.0,
    )
    max_tracker_speed_mps: float = param(
        2.0, "jump allowance per second since the last accepted sample (m/s)", lo=0.0, hi=100.0
    )
    swap_guard: bool = param(True, "swap crossed left/right hands or feet back")
    swap_margin_m: float = param(0.05, "crossing needed to swap, and to unswap (m)", lo=0.0, hi=1.0)
    lift_force_n: float = param(
        20.0, "operator foot lifted below this sole force (N)", lo=0.0, hi=5000.0
    )
    land_force_n: float = param(
        50.0, "operator foot landed above this sole force (N)", lo=0.0, hi=5000.0
    )

    def __post_init__(self) -> None:
        require(
            self.lift_force_n < self.land_force_n,
            type(self).__name__,
            "land_force_n",
            self.land_force_n,
            "must be > lift_force_n (hysteresis)",
        )


class TrackerPhase(IntEnum):
    """What the tracker is doing (module docstring)."""

    WAITING = 0
    COUNTDOWN = 1
    SYNC = 2
    IDLE = 3
    HOLD = 4


class TrackerMode(IntEnum):
    """Requested following mode (``/teleop/set_mode`` maps onto these)."""

    SYNC = 0
    IDLE = 1
    HOLD = 2


class SampleRejected(InputRejected):
    """A sample the tracker did not use; ``kind`` is one of :data:`REJECTION_KINDS`."""

    def __init__(self, kind: str, field: str, value: object, reason: str) -> None:
        self.kind = kind
        super().__init__(field, value, reason)


class ContactHysteresis:
    """Operator foot contact intent from the sole force, with hysteresis."""

    def __init__(self, lift_force_n: float, land_force_n: float) -> None:
        self.lift_force_n = lift_force_n
        self.land_force_n = land_force_n
        self.intent = ContactIntent.UNKNOWN

    def reset(self, intent: ContactIntent = ContactIntent.UNKNOWN) -> None:
        """Forget the history."""
        self.intent = intent

    def step(self, force_n: float) -> ContactIntent:
        """Update with one sole force (N) and return the intent."""
        if force_n < self.lift_force_n:
            self.intent = ContactIntent.LIFTED
        elif force_n > self.land_force_n:
            self.intent = ContactIntent.LANDED
        return self.intent


@dataclass(frozen=True, eq=False)
class TrackerOutput:
    """One cycle's result.

    Attributes:
        targets: robot targets (``stamp_ns``, ``seq`` and ``trace`` are left
            0/empty for the caller to fill).
        phase: see :class:`TrackerPhase`.
        countdown_remaining_s: time left before sync (0 outside the countdown).
        blend_ratio: 0 = the blend's start pose, 1 = fully at the goal.
        dropout: no accepted sample for more than ``input_timeout_s``.
        input_age_s: time since the last accepted sample (inf if none).
        hands_swapped, feet_swapped: the swap guard is exchanging that pair.
        rejected: counts per kind since start (``REJECTION_KINDS``).
        rejection: this cycle's rejection, or None.
        accepted: a new sample was accepted this cycle.

    """

    targets: WholeBodyTargets
    phase: TrackerPhase
    countdown_remaining_s: float
    blend_ratio: float
    dropout: bool
    input_age_s: float
    hands_swapped: bool
    feet_swapped: bool
    rejected: dict[str, int] = field(default_factory=dict)
    rejection: SampleRejected | None = None
    accepted: bool = False

    @property
    def rejected_total(self) -> int:
        """All rejected samples since start."""
        return sum(self.rejected.values())


# --------------------------------------------------------------------------- pose arrays


def poses_from_ik_targets(targets: IkTargets) -> Vec:
    """(6, 7) rows in TRACKERS order; the waist row is the COM position + base rotation."""
    rows = np.empty((len(TRACKERS), 7))
    frames = {
        HEAD: targets.head,
        LEFT_HAND: targets.left_hand,
        RIGHT_HAND: targets.right_hand,
        LEFT_FOOT: targets.left_foot,
        RIGHT_FOOT: targets.right_foot,
    }
    for index, frame in frames.items():
        if frame is None or frame.position_m is None:
            raise ValueError(f"robot targets need a {TRACKERS[index]} pose")
        rows[index, :3] = frame.position_m
        rows[index, 3:] = quaternion_xyzw_from_rotation(frame.rotation)
    if targets.com_position_m is None or targets.base is None:
        raise ValueError("robot targets need a COM position and a base rotation")
    rows[WAIST, :3] = targets.com_position_m
    rows[WAIST, 3:] = quaternion_xyzw_from_rotation(targets.base.rotation)
    return rows


def ik_targets_from_sample(sample: OperatorSample) -> IkTargets:
    """Operator poses as IK targets: waist → COM position and base rotation."""
    p = sample.poses

    def frame(i: int, with_position: bool = True) -> FrameTarget:
        return FrameTarget(
            p[i, :3].copy() if with_position else None, rotation_from_quaternion_xyzw(p[i, 3:])
        )

    return IkTargets(
        com_position_m=p[WAIST, :3].copy(),
        left_foot=frame(LEFT_FOOT),
        right_foot=frame(RIGHT_FOOT),
        left_hand=frame(LEFT_HAND),
        right_hand=frame(RIGHT_HAND),
        head=frame(HEAD),
        base=frame(WAIST, with_position=False),
    )


def blend_poses(start: Vec, goal: Vec, ratio: float) -> Vec:
    """Rows of ``start`` moved ``ratio`` of the way to ``goal`` (lerp + slerp)."""
    if ratio >= 1.0:
        return goal
    if ratio <= 0.0:
        return start
    out = np.empty_like(goal)
    out[:, :3] = start[:, :3] + ratio * (goal[:, :3] - start[:, :3])
    out[:, 3:] = quat_slerp(start[:, 3:], goal[:, 3:], ratio)
    return out


def _smoothstep(u: float) -> float:
    u = min(max(u, 0.0), 1.0)
    return u * u * (3.0 - 2.0 * u)


# --------------------------------------------------------------------------- tracker


class OperatorTracker:
    """Operator samples in, robot whole-body targets out (module docstring).

    Args:
        robot_initial: the robot's initial targets, e.g.
            ``targets_from_posture(robot, robot.q_initial)`` (needs COM,
            base rotation, head, hands, feet).
        config: settings.

    """

    def __init__(self, robot_initial: IkTargets, config: TrackerConfig | None = None) -> None:
        self.config = config or TrackerConfig()
        self.robot_initial = robot_initial
        self.robot_initial_poses = poses_from_ik_targets(robot_initial)
        self.reset()

    def reset(self) -> None:
        """Back to WAITING: forget input, calibration, counts and mode."""
        c = self.config
        self._mode = TrackerMode.SYNC
        self._latest: OperatorSample | None = None
        self._last_seen_t_s: float | None = None  # newest time-valid sample
        self._handed_t_s: float | None = None  # time of the sample handed last cycle
        self._accept_t_s: float | None = None
        self._countdown_start_s: float | None = None
        self._synced = False
        self._retargeter: Retargeter | None = None
        self._live: Vec | None = None  # retargeted latest sample
        self._output = self.robot_initial_poses.copy()
        self._blend_from = self._output
        self._blend_start_s = -math.inf
        self._held = False
        self._hands_swapped = False
        self._feet_swapped = False
        self._rejected = dict.fromkeys(REJECTION_KINDS, 0)
        self._intents = (
            ContactHysteresis(c.lift_force_n, c.land_force_n),
            ContactHysteresis(c.lift_force_n, c.land_force_n),
        )

    # ------------------------------------------------------------------ public
    @property
    def phase(self) -> TrackerPhase:
        """The current phase (as of the last step)."""
        if self._mode == TrackerMode.HOLD:
            return TrackerPhase.HOLD
        if self._mode == TrackerMode.IDLE:
            return TrackerPhase.IDLE
        if self._synced:
            return TrackerPhase.SYNC
        return TrackerPhase.WAITING if self._latest is None else TrackerPhase.COUNTDOWN

    @property
    def operator_initial(self) -> IkTargets | None:
        """The operator's initial pose in use (None before sync or calibration)."""
        return None if self._retargeter is None else self._retargeter.operator_initial

    def step(self, t_s: float, sample: OperatorSample | None) -> TrackerOutput:
        """One control cycle at tracker time ``t_s`` with the source's newest sample."""
        rejection = None
        accepted = False
        if sample is not None and sample.t_s != self._handed_t_s:
            self._handed_t_s = sample.t_s
            try:
                self._check_time(t_s, sample)
                self._last_seen_t_s = sample.t_s
                self._accept(t_s, *self._check(sample))
                accepted = True
            except SampleRejected as exc:
                self._rejected[exc.kind] += 1
                rejection = exc
        age_s = math.inf if self._accept_t_s is None else t_s - self._accept_t_s
        dropout = age_s > self.config.input_timeout_s
        remaining_s, ratio, following = self._advance(t_s, dropout)
        return TrackerOutput(
            targets=self._targets(following, age_s if dropout and math.isfinite(age_s) else 0.0),
            phase=self.phase,
            countdown_remaining_s=remaining_s,
            blend_ratio=ratio,
            dropout=dropout,
            input_age_s=age_s,
            hands_swapped=self._hands_swapped,
            feet_swapped=self._feet_swapped,
            rejected=dict(self._rejected),
            rejection=rejection,
            accepted=accepted,
        )

    def calibrate(self, t_s: float) -> tuple[bool, str]:
        """Take the current input as the operator's initial pose; returns (done, why).

        Refused when there is no valid input within ``input_timeout_s``.
        While following, the robot blends back to its initial pose (that is
        what the current input now means); during the countdown the pose is
        kept for the start of sync.
        """
        if self._latest is None or self._accept_t_s is None:
            return False, "no valid operator input yet"
        age_s = t_s - self._accept_t_s
        if age_s > self.config.input_timeout_s:
            return False, f"operator input is stale ({age_s:.3f} s old: dropout)"
        self._set_operator_initial(self._latest)
        if self._synced and self._mode == TrackerMode.SYNC:
            self._start_blend(t_s)
        return True, f"operator initial pose taken from the sample at t={self._latest.t_s:.3f} s"

    def set_mode(self, mode: TrackerMode, t_s: float) -> None:
        """Switch following mode (the hook for ``/teleop/set_mode``; module docstring)."""
        mode = TrackerMode(mode)
        if mode == self._mode:
            return
        previous, self._mode = self._mode, mode
        if mode == TrackerMode.IDLE:
            self._synced = False
            self._retargeter = None
            self._live = None
            self._countdown_start_s = None
        elif mode == TrackerMode.SYNC and previous == TrackerMode.IDLE:
            self._countdown_start_s = t_s if self._latest is not None else None
        if mode != TrackerMode.HOLD:
            self._start_blend(t_s)

    # ----------------------------------------------------------------- helpers
    def _check_time(self, t_s: float, sample: OperatorSample) -> None:
        """Reject a sample older than one seen, or stamped after the cycle (module doc)."""
        if not math.isfinite(sample.t_s):
            raise SampleRejected("invalid", "t_s", sample.t_s, "non-finite time")
        last = self._last_seen_t_s
        if last is not None and sample.t_s <= last:
            reason = f"not after the newest sample seen ({last:.6f} s)"
            raise SampleRejected("stale", "t_s", sample.t_s, reason)
        if sample.t_s > t_s + STAMP_TOLERANCE_S:
            reason = f"stamped after the cycle's time {t_s:.6f} s"
            raise SampleRejected("future", "t_s", sample.t_s, reason)

    def _check(self, sample: OperatorSample) -> tuple[OperatorSample, bool, bool]:
        """Validate, un-swap and jump-check ``sample``; raise SampleRejected."""
        try:
            sample.validated()
        except InputRejected as exc:
            raise SampleRejected("invalid", exc.field, exc.value, exc.reason) from None
        hands, feet = self._hands_swapped, self._feet_swapped
        if self.config.swap_guard:
            yaw = yaw_from_quat(sample.poses[WAIST, 3:])
            hands = self._crossed(sample, LEFT_HAND, RIGHT_HAND, yaw, hands)
            feet = self._crossed(sample, LEFT_FOOT, RIGHT_FOOT, yaw, feet)
        corrected = sample
        if hands:
            corrected = corrected.with_rows_swapped(LEFT_HAND, RIGHT_HAND)
        if feet:
            corrected = corrected.with_rows_swapped(LEFT_FOOT, RIGHT_FOOT)
        if self._latest is not None:
            dt_s = max(corrected.t_s - self._latest.t_s, 0.0)
            limit_m = self.config.teleport_distance_m + self.config.max_tracker_speed_mps * dt_s
            jumps = np.linalg.norm(corrected.poses[:, :3] - self._latest.poses[:, :3], axis=1)
            worst = int(np.argmax(jumps))
            if jumps[worst] > limit_m:
                raise SampleRejected(
                    "teleport",
                    f"{TRACKERS[worst]}.position",
                    round(float(jumps[worst]), 4),
                    f"moved {jumps[worst]:.3f} m in {dt_s:.3f} s (limit {limit_m:.3f} m)",
                )
        return corrected, hands, feet

    def _crossed(
        self, sample: OperatorSample, left: int, right: int, yaw_rad: float, current: bool
    ) -> bool:
        """Whether the raw pair is crossed, with ``swap_margin_m`` hysteresis."""
        d = sample.poses[left, :2] - sample.poses[right, :2]
        lateral_m = -math.sin(yaw_rad) * d[0] + math.cos(yaw_rad) * d[1]
        if lateral_m < -self.config.swap_margin_m:
            return True
        if lateral_m > self.config.swap_margin_m:
            return False
        return current

    def _accept(self, t_s: float, sample: OperatorSample, hands: bool, feet: bool) -> None:
        if self._latest is None and self._countdown_start_s is None:
            self._countdown_start_s = t_s
        self._latest = sample
        self._accept_t_s = t_s
        self._hands_swapped, self._feet_swapped = hands, feet
        self._intents[0].step(sample.left_foot_force_n)
        self._intents[1].step(sample.right_foot_force_n)
        if self._retargeter is not None:
            self._live = poses_from_ik_targets(
                self._retargeter.retarget(ik_targets_from_sample(sample))
            )

    def _set_operator_initial(self, sample: OperatorSample) -> None:
        retarget = RetargetConfig(self.config.scale, self.config.lateral_scale or None)
        self._retargeter = Retargeter(self.robot_initial, ik_targets_from_sample(sample), retarget)
        self._live = self.robot_initial_poses.copy()  # the initial pose maps onto the robot's

    def _start_blend(self, t_s: float) -> None:
        self._blend_from = self._output
        self._blend_start_s = t_s

    def _ratio(self, t_s: float) -> float:
        if self.config.blend_s <= 0.0:
            return 1.0
        return _smoothstep((t_s - self._blend_start_s) / self.config.blend_s)

    def _advance(self, t_s: float, dropout: bool) -> tuple[float, float, bool]:
        """Update the output; return (countdown remaining, blend ratio, following live)."""
        if self._mode == TrackerMode.HOLD:
            return 0.0, 1.0, False
        ratio = self._ratio(t_s)
        if self._mode == TrackerMode.IDLE or self._latest is None:
            self._output = blend_poses(self._blend_from, self.robot_initial_poses, ratio)
            return 0.0, ratio, False
        remaining_s = 0.0
        if not self._synced:
            if self._countdown_start_s is None:
                self._countdown_start_s = t_s
            remaining_s = max(self.config.countdown_s - (t_s - self._countdown_start_s), 0.0)
            if remaining_s > 0.0 or dropout:
                self._output = blend_poses(self._blend_from, self.robot_initial_poses, ratio)
                return remaining_s, ratio, False
            if self._retargeter is None:
                self._set_operator_initial(self._latest)
            self._synced = True
            self._start_blend(t_s)
            ratio = self._ratio(t_s)
        if dropout:
            self._held = True
            return 0.0, ratio, False
        if self._held:
            self._held = False
            self._start_blend(t_s)
            ratio = self._ratio(t_s)
        live = self._live if self._live is not None else self.robot_initial_poses
        self._output = blend_poses(self._blend_from, live, ratio)
        return remaining_s, ratio, True

    def _targets(self, live_intent: bool, held_s: float) -> WholeBodyTargets:
        rows = self._output
        latest = self._latest
        forces = (
            (0.0, 0.0) if latest is None else (latest.left_foot_force_n, latest.right_foot_force_n)
        )
        if live_intent:
            intents = (self._intents[0].intent, self._intents[1].intent)
        else:
            intents = (ContactIntent.LANDED, ContactIntent.LANDED)

        def pose(i: int) -> Pose:
            return Pose(rows[i, :3].copy(), rows[i, 3:].copy())

        return WholeBodyTargets(
            stamp_ns=0,
            seq=0,
            com=pose(WAIST),
            head=pose(HEAD),
            left_hand=pose(LEFT_HAND),
            right_hand=pose(RIGHT_HAND),
            left_foot=pose(LEFT_FOOT),
            right_foot=pose(RIGHT_FOOT),
            left_foot_force_n=forces[0],
            right_foot_force_n=forces[1],
            left_contact_intent=intents[0],
            right_contact_intent=intents[1],
            held_s=held_s,
        )
