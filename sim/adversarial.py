"""Adversarial operator streams through the whole one-process chain (issue: "only the operator").

A hostile or broken operator input is a mix of faults on an ordinary motion.
:class:`AdversarialSource` wraps an operator scenario and applies a schedule
of :class:`Fault` s to the samples it hands the tracker:

* ``nan``: one tracker's pose (or a foot force) is NaN;
* ``teleport``: one tracker is ``offset_m`` (1-3 m) away from where it is;
* ``swap``: the left and right hands (or feet) exchange their rows;
* ``stamp_jump``: the sample's time is ``jump_s`` off (ahead or behind);
* ``duplicate``: the previous sample is handed again (no new data);
* ``reorder``: the sample of ``reorder_lag`` cycles ago is handed (an older time);
* ``dropout``: nothing new for the fault's duration (the last sample again).

:func:`run_adversarial` runs tracker + balance assist + IK/smoother +
stabilizer + PyBullet sim (:class:`sim.unilateral.UnilateralLoop`, the
lockstep graph's cycle order) on such a stream and returns what a safety
review asks: did the robot fall, did a non-finite value reach the assisted
targets or the joint command, how far did a hand target get from the robot,
and how many samples did the tracker reject (per kind) against how many
faulty samples were handed to it.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from sim.unilateral import UnilateralLoop
from sim.world import NS_PER_S
from tablis_teleop.core.operator.sample import (
    LEFT_FOOT,
    LEFT_HAND,
    RIGHT_FOOT,
    RIGHT_HAND,
    TRACKERS,
    OperatorSample,
)
from tablis_teleop.core.operator.scenarios import make_scenario
from tablis_teleop.core.operator.source import OperatorSource
from tablis_teleop.core.operator.tracker import STAMP_TOLERANCE_S

# A teleport guard rejection may come from a teleport or swap fault, or within
# this long after one: a swap the swap guard does not undo is a jump of the
# pair, and a tracker that stays off is followed again after ~0.35 s, so its
# coming back is a jump too.
JUMP_AFTERMATH_S = 1.0
FAULT_KINDS = ("nan", "teleport", "swap", "stamp_jump", "duplicate", "reorder", "dropout")
# Faults the tracker must see and count as rejected samples (the others are
# handled without a rejection: a swap is swapped back, a repeat is no new data).
REJECTED_KINDS = {"nan": "invalid", "teleport": "teleport"}


@dataclass(frozen=True)
class Fault:
    """One fault of a stream: ``kind`` from ``start_s`` for ``duration_s`` (tracker time)."""

    kind: str
    start_s: float
    duration_s: float
    tracker: int = 0  # row of TRACKERS (nan, teleport); swap: 0 hands, 1 feet
    offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)  # teleport
    jump_s: float = 0.0  # stamp_jump
    reorder_lag: int = 2  # reorder: cycles back

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise ValueError(f"Fault.kind {self.kind!r}: one of {FAULT_KINDS}")
        if not (self.duration_s > 0.0 and np.isfinite(self.start_s)):
            raise ValueError(f"Fault {self.kind}: start {self.start_s}, duration {self.duration_s}")

    def active(self, t_s: float) -> bool:
        """Whether the fault acts at tracker time ``t_s``."""
        return self.start_s <= t_s < self.start_s + self.duration_s


def random_faults(seed: int, start_s: float, end_s: float, count: int = 8) -> tuple[Fault, ...]:
    """``count`` faults of random kinds, times and sizes in [start_s, end_s) (seeded)."""
    rng = np.random.default_rng(seed)
    faults = []
    for _ in range(count):
        kind = FAULT_KINDS[int(rng.integers(len(FAULT_KINDS)))]
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        faults.append(
            Fault(
                kind=kind,
                start_s=float(rng.uniform(start_s, end_s)),
                duration_s=float(rng.uniform(0.01, 0.6)),
                tracker=int(rng.integers(2 if kind == "swap" else len(TRACKERS))),
                offset_m=tuple(float(v) for v in rng.uniform(1.0, 3.0) * direction),
                jump_s=float(rng.choice([-1.0, 1.0]) * rng.uniform(0.05, 30.0)),
                reorder_lag=int(rng.integers(1, 6)),
            )
        )
    return tuple(sorted(faults, key=lambda f: f.start_s))


class AdversarialSource(OperatorSource):
    """``base`` with ``faults`` applied to its samples (module doc); counts what it did."""

    def __init__(self, base: OperatorSource, faults: tuple[Fault, ...]) -> None:
        self.base = base
        self.faults = faults
        self.description = f"adversarial({base.description}, {len(faults)} faults)"
        self._history: deque[OperatorSample] = deque(maxlen=8)
        self._last: OperatorSample | None = None
        self.faulty_samples = dict.fromkeys(FAULT_KINDS, 0)  # handed with that fault
        # Per rejection kind, how many handed samples the tracker must reject
        # (_classify); teleports depend on its state, so only candidates are counted.
        self.must_reject = {"invalid": 0, "stale": 0, "future": 0}
        self.teleport_candidates = 0
        self._jump_fault_t_s: float | None = None  # last time a teleport or swap acted
        self._handed_t_s: float | None = None
        self._newest_t_s: float | None = None

    def finished(self, t_s: float) -> bool:
        """The base source's end."""
        return self.base.finished(t_s)

    def sample(self, t_s: float) -> OperatorSample | None:
        """The base sample at ``t_s`` with the faults active then applied."""
        clean = self.base.sample(t_s)
        if clean is not None:
            self._history.append(clean)
        active = [f for f in self.faults if f.active(t_s)]
        out = clean
        for fault in active:
            if out is None:
                break
            out = self._apply(fault, out)
        self._last = out
        if any(f.kind in ("teleport", "swap") for f in active):
            self._jump_fault_t_s = t_s
        if out is not None:
            since = None if self._jump_fault_t_s is None else t_s - self._jump_fault_t_s
            self._classify(t_s, out, jumpy=since is not None and since <= JUMP_AFTERMATH_S)
        return out

    def _classify(self, t_s: float, sample: OperatorSample, jumpy: bool) -> None:
        """What the tracker's rules (its module doc) must make of this sample."""
        if self._handed_t_s is not None and sample.t_s == self._handed_t_s:
            return  # the same sample again: no new data
        self._handed_t_s = sample.t_s
        newest = self._newest_t_s
        if not np.isfinite(sample.t_s):
            self.must_reject["invalid"] += 1
        elif newest is not None and sample.t_s <= newest:
            self.must_reject["stale"] += 1
        elif sample.t_s > t_s + STAMP_TOLERANCE_S:
            self.must_reject["future"] += 1
        else:
            self._newest_t_s = sample.t_s
            forces = (sample.left_foot_force_n, sample.right_foot_force_n)
            if not (np.isfinite(sample.poses).all() and np.isfinite(forces).all()):
                self.must_reject["invalid"] += 1
            elif jumpy:
                self.teleport_candidates += 1

    def _apply(self, fault: Fault, sample: OperatorSample) -> OperatorSample:
        self.faulty_samples[fault.kind] += 1
        kind = fault.kind
        if kind in ("duplicate", "dropout"):
            return self._last if self._last is not None else sample
        if kind == "reorder":
            return self._history[max(len(self._history) - 1 - fault.reorder_lag, 0)]
        if kind == "stamp_jump":
            return OperatorSample(
                sample.t_s + fault.jump_s,
                sample.poses,
                sample.left_foot_force_n,
                sample.right_foot_force_n,
            )
        if kind == "swap":
            pair = (LEFT_HAND, RIGHT_HAND) if fault.tracker == 0 else (LEFT_FOOT, RIGHT_FOOT)
            return sample.with_rows_swapped(*pair)
        poses = sample.poses.copy()
        if kind == "nan":
            poses[fault.tracker, :] = np.nan
        else:  # teleport
            poses[fault.tracker, :3] += np.asarray(fault.offset_m)
        return OperatorSample(
            sample.t_s, poses, sample.left_foot_force_n, sample.right_foot_force_n
        )


@dataclass
class AdversarialResult:
    """What one run showed (module doc)."""

    faults: tuple[Fault, ...]
    fallen: bool
    fall_time_s: float | None
    non_finite_targets: int  # cycles whose assisted targets had a non-finite value
    non_finite_commands: int  # cycles whose joint command had one
    max_hand_distance_m: float  # farthest assisted hand target from the robot's COM target
    rejected: dict[str, int] = field(default_factory=dict)  # tracker, per kind
    must_reject: dict[str, int] = field(default_factory=dict)  # per kind (the source's count)
    teleport_candidates: int = 0  # new valid samples in or just after a teleport / swap
    faulty_samples: dict[str, int] = field(default_factory=dict)  # handed, per fault kind
    max_tilt_rad: float = 0.0


# The operator stands through the tracker's countdown (5 s) and blend, then
# steps in place and walks (walk_forward without its sway: stepping from ~6 s).
SCENARIO = ("walk_forward", {"sway_cycles": 0})
FAULTS_FROM_S = 5.5  # faults land in [FAULTS_FROM_S, duration - 0.5 s)


def run_adversarial(faults: tuple[Fault, ...], duration_s: float = 12.0) -> AdversarialResult:
    """:data:`SCENARIO` with ``faults`` through the one-process chain for ``duration_s`` of sim."""
    source = AdversarialSource(make_scenario(*SCENARIO), faults)
    loop = UnilateralLoop(source)
    world = loop.slave.world
    end_ns = world.t_ns + round(duration_s * NS_PER_S)
    bad_targets = bad_commands = 0
    max_hand_m = max_tilt = 0.0
    fall_time_s = None
    while world.t_ns < end_ns:
        loop.cycle()
        assisted, command = loop.last_assisted, loop.last_command
        if assisted is not None:
            poses = [
                assisted.com,
                assisted.left_hand,
                assisted.right_hand,
                assisted.head,
                assisted.left_foot,
                assisted.right_foot,
            ]
            if not all(np.isfinite(p.position_m).all() for p in poses):
                bad_targets += 1
            else:
                com = assisted.com.position_m
                for hand in (assisted.left_hand, assisted.right_hand):
                    max_hand_m = max(max_hand_m, float(np.linalg.norm(hand.position_m - com)))
        if command is not None and not np.isfinite(command.positions_rad).all():
            bad_commands += 1
        max_tilt = max(max_tilt, world.tilt_rad(world.base_pose()))
        if world.fallen:
            fall_time_s = world.t_ns / NS_PER_S
            break
    return AdversarialResult(
        faults=faults,
        fallen=fall_time_s is not None,
        fall_time_s=fall_time_s,
        non_finite_targets=bad_targets,
        non_finite_commands=bad_commands,
        max_hand_distance_m=max_hand_m,
        rejected=dict(loop.last_tracker.rejected) if loop.last_tracker else {},
        must_reject=dict(source.must_reject),
        teleport_candidates=source.teleport_candidates,
        faulty_samples=dict(source.faulty_samples),
        max_tilt_rad=max_tilt,
    )
