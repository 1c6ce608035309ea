"""Lockstep bookkeeping: which input samples a stage consumes in the cycle stamped t.

In a lockstep graph every stage runs one cycle per control period of sim time
and every cycle is a function of inputs with *exact* stamps, so a run gives
the same bits on a slow and on a fast machine (DESIGN.md, "Timing"). This
module says, for a cycle at ``t``, which sample of each input that is, and
whether it has arrived; it never reads a clock and never falls back to an
older sample. The nodes (over DDS) and the one-process loops (``sim/``) use
the same rules through the stages of :mod:`tablis_teleop.core.stages`.

Rules (one per input of a stage):

* :class:`Exact` — the sample stamped on a grid at or before ``t - lag``:
  ``Exact(P)`` is "the sample of this cycle" (the sensors of t),
  ``Exact(P, lag=P)`` "the previous cycle's" (feedback of t - P), and a
  coarser grid reads a producer that publishes every k-th period. Before the
  stage's first cycle the rule yields None (there was no such cycle).
* :class:`Released` — a stream from the other side of the emulated link:
  the newest sample the link has delivered by ``t``
  (:class:`~tablis_teleop.core.network.sim_link.SimLink`, delays in sim time).
  Waits until no unseen sample could still be delivered by ``t``.
* :class:`Latest` — the newest sample received, never waits (realtime runs
  and per-host runs on two real machines, where time is wall time).

The cycle stamps themselves come from one *primary* input (the sim's sensor
sample for the stabilizer, the targets for the IK, ...): an :class:`Inbox`
offers the primary's stamps in order, each once, with every other input per
its rule, or says what it still waits for (:class:`Waiting`), which the node
turns into a deadlock-guard error past its wall-time limit
(:class:`LockstepStall`).

``dt`` of a cycle is :func:`cycle_dt_s`: the stamp difference, clamped to
[0.5, max_periods] periods; the first cycle is one period.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from tablis_teleop.core.errors import TeleopError
from tablis_teleop.core.network.sim_link import SimLink

NS_PER_S = 1_000_000_000


class LockstepStall(TeleopError):
    """A lockstep stage waited longer than its deadlock guard for an input.

    Attributes:
        stage: node / stage name.
        topic: the input (topic) it waits for.
        stamp_ns: the stamp it needs (or the cycle it cannot complete).
        waited_s: how long it waited (wall time).

    """

    def __init__(self, stage: str, topic: str, stamp_ns: int, waited_s: float) -> None:
        self.stage = stage
        self.topic = topic
        self.stamp_ns = stamp_ns
        self.waited_s = waited_s
        super().__init__(
            f"lockstep stall: {stage} waited {waited_s:.1f} s for {topic} stamped "
            f"{stamp_ns / NS_PER_S:.3f} s (deadlock guard)"
        )


def cycle_dt_s(t_ns: int, last_ns: int | None, period_ns: int, max_periods: float = 5.0) -> float:
    """Cycle length from consecutive cycle stamps (s), within [0.5, max_periods] periods.

    The first cycle (no previous stamp) is one period. The clamp keeps a stamp
    jump (a restarted producer, a realtime hiccup) from feeding a huge or zero
    ``dt`` to a core; in a lockstep run every cycle is exactly one period.
    """
    if last_ns is None:
        return period_ns / NS_PER_S
    dt_ns = min(max(t_ns - last_ns, period_ns // 2), int(max_periods * period_ns))
    return dt_ns / NS_PER_S


def grid_floor(stamp_ns: int, period_ns: int) -> int:
    """The largest multiple of ``period_ns`` at or below ``stamp_ns``."""
    return stamp_ns - stamp_ns % period_ns


@dataclass(frozen=True)
class Exact:
    """The sample stamped ``grid_floor(t - lag_ns, period_ns)`` (module doc)."""

    period_ns: int
    lag_ns: int = 0

    def __post_init__(self) -> None:
        if self.period_ns <= 0 or self.lag_ns < 0:
            raise ValueError(f"Exact needs period > 0 and lag >= 0, got {self}")

    def stamp_for(self, t_ns: int) -> int:
        """The stamp this rule needs for the cycle at ``t_ns``."""
        return grid_floor(t_ns - self.lag_ns, self.period_ns)


@dataclass(frozen=True)
class Released:
    """The newest sample ``link`` delivered by t (a stream across the emulated link)."""

    link: SimLink


@dataclass(frozen=True)
class Latest:
    """The newest sample received; never waits (realtime and per-host runs)."""


Rule = Exact | Released | Latest


@dataclass(frozen=True)
class Waiting:
    """What a cycle still needs: ``topic`` (an input name) stamped ``stamp_ns``."""

    input: str
    stamp_ns: int


@dataclass(frozen=True)
class Cycle:
    """One cycle ready to run: its stamp, inputs by name (None: no such sample)."""

    t_ns: int
    inputs: dict[str, Any]
    repeat: bool = False  # the primary offered an already-run stamp again


class _Buffer:
    """Samples of one input by stamp (release time too for Released inputs)."""

    def __init__(self, rule: Rule) -> None:
        self.rule = rule
        self.samples: dict[int, Any] = {}
        self.released: list[tuple[int, int]] = []  # (release_ns, stamp_ns), Released only
        self.newest_ns: int | None = None

    def put(self, stamp_ns: int, value: Any, size_bytes: int) -> None:
        rule = self.rule
        if self.newest_ns is not None and stamp_ns <= self.newest_ns and stamp_ns in self.samples:
            return  # a repeat: the first copy counts
        if isinstance(rule, Released):
            if self.newest_ns is not None and stamp_ns <= self.newest_ns:
                return  # the link's order is the sender's: a late copy changes nothing
            self.newest_ns = stamp_ns
            release_ns = rule.link.receive(stamp_ns, size_bytes)
            if release_ns is None:
                return  # lost on the link (counted by it)
            self.released.append((release_ns, stamp_ns))
        elif isinstance(rule, Latest):
            # The newest received, even if stamped earlier (a restarted producer): the
            # consumer judges its stamp. (Keeping the larger newest_ns left it unheld.)
            self.samples.clear()
            self.samples[stamp_ns] = value
            self.newest_ns = stamp_ns
            return
        self.samples[stamp_ns] = value
        if self.newest_ns is None or stamp_ns > self.newest_ns:
            self.newest_ns = stamp_ns

    def get(self, t_ns: int, start_ns: int) -> tuple[bool, Any, int]:
        """(available, value, needed stamp) for the cycle at ``t_ns``."""
        rule = self.rule
        if isinstance(rule, Exact):
            stamp = rule.stamp_for(t_ns)
            if stamp < start_ns:
                return True, None, stamp
            if stamp in self.samples:
                return True, self.samples[stamp], stamp
            return False, None, stamp
        if isinstance(rule, Latest):
            if self.newest_ns is None:
                return True, None, t_ns
            return True, self.samples[self.newest_ns], self.newest_ns
        link = rule.link
        if not link.complete_through(t_ns):
            return False, None, link.next_stamp_ns()
        stamp = None
        for release_ns, sample_ns in self.released:
            if release_ns > t_ns:
                break
            stamp = sample_ns
        if stamp is None:
            return True, None, t_ns
        return True, self.samples[stamp], stamp

    def prune(self, t_ns: int) -> None:
        """Forget samples no later cycle (stamp > t_ns) can need."""
        rule = self.rule
        if isinstance(rule, Exact):
            keep_from = rule.stamp_for(t_ns + 1)
            for stamp in [s for s in self.samples if s < keep_from]:
                del self.samples[stamp]
        elif isinstance(rule, Released):
            released = self.released
            cut = 0
            # Keep the newest sample delivered by t_ns (it stays current) and all later.
            while cut + 1 < len(released) and released[cut + 1][0] <= t_ns:
                cut += 1
            for _, stamp in released[:cut]:
                self.samples.pop(stamp, None)
            del released[:cut]


class Inbox:
    """Inputs of one lockstep stage; offers its cycles in stamp order (module doc).

    ``primary`` names the input whose stamps are the cycles. A primary sample
    older than the last cycle is stale (counted, dropped); one with the last
    cycle's stamp is offered again as a ``repeat`` cycle (the producer asks for
    an answer it may have missed; the stage republishes its output).
    """

    def __init__(self, primary: str, rules: dict[str, Rule]) -> None:
        if primary not in rules:
            raise ValueError(f"primary input {primary!r} has no rule")
        self.primary = primary
        self._buffers = {name: _Buffer(rule) for name, rule in rules.items()}
        self._pending: list[int] = []  # primary stamps not yet run, ascending
        self.start_ns: int | None = None  # the first cycle's stamp
        self.last_ns: int | None = None  # the last cycle run
        self.stale = 0  # primary samples older than the last cycle
        self.waiting: Waiting | None = None
        self._repeat = False

    @property
    def inputs(self) -> tuple[str, ...]:
        """Names of the inputs."""
        return tuple(self._buffers)

    def link(self, name: str) -> SimLink | None:
        """The link of a Released input (its counters), else None."""
        rule = self._buffers[name].rule
        return rule.link if isinstance(rule, Released) else None

    def latest(self, name: str) -> Any:
        """The newest sample of input ``name`` held (None if none): realtime watchdogs."""
        buffer = self._buffers[name]
        return None if buffer.newest_ns is None else buffer.samples.get(buffer.newest_ns)

    def put(self, name: str, stamp_ns: int, value: Any, size_bytes: int = 0) -> None:
        """Store one received sample of input ``name``."""
        if name == self.primary:
            if self.last_ns is not None and stamp_ns <= self.last_ns:
                if stamp_ns == self.last_ns:
                    self._repeat = True
                else:
                    self.stale += 1
                return
            if stamp_ns in self._pending:
                return
            self._pending.append(stamp_ns)
            self._pending.sort()
        self._buffers[name].put(stamp_ns, value, size_bytes)

    def cycles(self) -> Iterator[Cycle]:
        """The cycles whose inputs are all here, in order; stops at the first incomplete one.

        Each yielded cycle counts as run. After the loop, :attr:`waiting` says
        what the next cycle needs (None when no primary sample is pending).
        """
        if self._repeat:
            self._repeat = False
            if self.last_ns is not None:
                yield Cycle(self.last_ns, {}, repeat=True)
        while self._pending:
            t_ns = self._pending[0]
            start_ns = self.start_ns if self.start_ns is not None else t_ns
            inputs: dict[str, Any] = {}
            for name, buffer in self._buffers.items():
                ok, value, stamp = buffer.get(t_ns, start_ns)
                if not ok:
                    self.waiting = Waiting(name, stamp)
                    return
                inputs[name] = value
            self._pending.pop(0)
            self.waiting = None
            if self.start_ns is None:
                self.start_ns = t_ns
            self.last_ns = t_ns
            for buffer in self._buffers.values():
                buffer.prune(t_ns)
            yield Cycle(t_ns, inputs)
        self.waiting = None
