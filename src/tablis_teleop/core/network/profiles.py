"""Wi-Fi link-impairment profiles and a deterministic model of one emulated link.

A :class:`LinkProfile` describes what the link between the two emulated hosts
(master and slave) does to every Ethernet frame: a one-way delay per
direction, jitter with a chosen distribution, random or bursty loss, a finite
bandwidth with a FIFO queue, Wi-Fi interference stalls, periodic background
load and scheduled outages. Profiles are read from ``config/netem/*.yaml`` by :func:`load_profile`.

:class:`LinkModel` turns a profile into a delivery time for each frame given
the instant it entered the link; it reads no clock, so the same seed and the
same arrival times always give the same answer. The user-space link emulator
(``tablis_teleop.orchestrator.link_emulator``) feeds it real frames.

Directions: ``FORWARD`` is from the first host of the pair to the second one
(master -> slave in the thesis set-up, the direction of the iperf load of
Fig 5.5), ``REVERSE`` the other way.

Delay of a frame entering the link at ``t`` in direction ``d`` (all in s):

0. outage: a frame entering the link during a scheduled outage, or due to
   leave it during one, is dropped (both directions; see :class:`Outage`);
1. loss: Bernoulli ``loss_pct``, or a Gilbert-Elliott chain when ``burst`` is
   set (per-frame transitions, so bursts are counted in frames);
2. queue: transmission starts at ``max(t, end of previous transmission)``;
   the frame is tail-dropped when ``queue_limit_frames`` frames wait already;
3. stall: if the start falls inside an interference stall, it moves to the
   stall's end (so delays over a stall form a sawtooth up to the stall size);
4. serialisation ``8 * size_bytes / bandwidth`` (bandwidth reduced by the
   background load while it is on), then the propagation delay
   ``max(0, delay_ms[d] + jitter) + load extra delay``;
5. FIFO: a frame is never delivered before the previous frame of the same
   direction. Frames are not reordered, unlike ``tc netem`` with jitter:
   DDS tolerates reordering, but real Wi-Fi (one MAC queue per station,
   in-order block-ack delivery) does not reorder either, and an in-order link
   keeps the measured delay of each message a plain function of the profile.
   The price: a frame that follows its predecessor closely (gap < jitter)
   inherits part of its delay, so dense traffic sees a slightly higher mean
   than :func:`expected_one_way_stats` predicts.

``jitter_ms`` is the standard deviation of the one-way jitter for every
distribution, so statistics do not depend on the shape chosen.

Outage and stall times (``outages[].start_s``, the seeded stall schedule)
are counted from the model's time zero (the link emulator's start) plus the
model's ``schedule_origin_s``: the emulator moves that origin to "now" when
it is told to ``arm`` (stdin command or SIGHUP), so a run places them after
its nodes are ready, however long their start-up took (before an arm at a
later origin, no stall happens). Load periods count from time zero. The
``expected_*`` statistics below leave outages out (they are not a delay).
"""

from __future__ import annotations

import collections
import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from enum import IntEnum
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from tablis_teleop.core.config import config_from_mapping, require, safe_load_unique
from tablis_teleop.core.errors import ConfigError

DISTRIBUTIONS = ("normal", "uniform", "pareto", "paretonormal", "none")
LOAD_DIRECTIONS = ("forward", "reverse", "both")

# Stalls are drawn per block of this length so the schedule can be evaluated
# at any time in any order and still be the same for a given seed; a stall
# may therefore not be longer than one block.
STALL_BLOCK_S = 1.0
# Shape of the Pareto jitter: a heavy power-law tail (Wi-Fi retransmissions
# add rare long delays) that still has a finite fourth moment (> 4), so the
# sample std of a run converges to jitter_ms.
PARETO_SHAPE = 5.0
# Random draws are made in batches: cheap per frame and independent of the
# order in which the two directions are queried.
_DRAW_BATCH = 256


class Direction(IntEnum):
    """Direction of travel over the link between the host pair (a, b)."""

    FORWARD = 0  # a -> b (master -> slave)
    REVERSE = 1  # b -> a


@dataclass(frozen=True)
class PerDirection:
    """A value for each direction of the link (unit given by the parent key)."""

    forward: float = 0.0
    reverse: float = 0.0

    def __post_init__(self) -> None:
        for key in ("forward", "reverse"):
            value = getattr(self, key)
            require(value >= 0.0, "PerDirection", key, value, "must be >= 0")

    def get(self, direction: Direction) -> float:
        """Return the value for ``direction``."""
        return self.forward if direction == Direction.FORWARD else self.reverse


@dataclass(frozen=True)
class BurstLoss:
    """Gilbert-Elliott loss: a good and a bad state with per-frame transitions.

    In the good state frames are lost with the profile's ``loss_pct``; in the
    bad state with ``loss_pct`` of this block. The mean burst length is
    ``100 / exit_pct`` frames.
    """

    enter_pct: float = 0.0  # per-frame probability good -> bad, %
    exit_pct: float = 100.0  # per-frame probability bad -> good, %
    loss_pct: float = 100.0  # loss probability while bad, %

    def __post_init__(self) -> None:
        for key in ("enter_pct", "loss_pct"):
            value = getattr(self, key)
            require(0.0 <= value <= 100.0, "BurstLoss", key, value, "must be in [0, 100]")
        require(
            0.0 < self.exit_pct <= 100.0,
            "BurstLoss",
            "exit_pct",
            self.exit_pct,
            "must be in (0, 100] (0 would never leave a burst)",
        )


@dataclass(frozen=True)
class Spikes:
    """Wi-Fi interference: link stalls at Poisson times (thesis Fig 5.6).

    During a stall nothing is transmitted in either direction (the radio
    channel is shared); frames wait and leave when it ends, so the delay of
    frames over a stall falls linearly from its size to zero.
    """

    rate_hz: float = 0.0  # mean number of stalls per second
    min_ms: float = 0.0  # stall duration, uniform in [min_ms, max_ms]
    max_ms: float = 0.0

    def __post_init__(self) -> None:
        require(self.rate_hz >= 0.0, "Spikes", "rate_hz", self.rate_hz, "must be >= 0")
        require(self.min_ms >= 0.0, "Spikes", "min_ms", self.min_ms, "must be >= 0")
        require(self.max_ms >= self.min_ms, "Spikes", "max_ms", self.max_ms, "must be >= min_ms")
        require(
            self.max_ms <= STALL_BLOCK_S * 1e3,
            "Spikes",
            "max_ms",
            self.max_ms,
            f"must be <= {STALL_BLOCK_S * 1e3:.0f} (use a link cut for longer outages)",
        )
        stalled_fraction = self.rate_hz * self.max_ms * 1e-3
        require(
            stalled_fraction <= 0.5,
            "Spikes",
            "rate_hz",
            self.rate_hz,
            f"rate_hz * max_ms = {stalled_fraction:.2f} s/s: the link would be stalled "
            "more than half of the time",
        )

    @property
    def active(self) -> bool:
        """Whether any stall can occur."""
        return self.rate_hz > 0.0 and self.max_ms > 0.0


@dataclass(frozen=True)
class Load:
    """Periodic background traffic, like the iperf runs of thesis Fig 5.5.

    The load is on during ``[start_s + k * period_s, start_s + k * period_s +
    duty * period_s)`` for k = 0, 1, ... While on, frames in the loaded
    direction(s) see the bandwidth reduced by ``load_mbit`` (needs a finite
    ``bandwidth_mbit``) and a standing queue delay ``extra_delay_ms`` with
    standard deviation ``extra_jitter_ms``. Off, the link is as without load.
    """

    period_s: float = 20.0
    duty: float = 0.0  # fraction of the period the load is on; 0 = no load
    start_s: float = 0.0  # time of the first on phase
    load_mbit: float = 0.0
    extra_delay_ms: float = 0.0
    extra_jitter_ms: float = 0.0
    direction: str = "forward"  # forward | reverse | both

    def __post_init__(self) -> None:
        require(self.period_s > 0.0, "Load", "period_s", self.period_s, "must be > 0")
        require(0.0 <= self.duty <= 1.0, "Load", "duty", self.duty, "must be in [0, 1]")
        require(self.start_s >= 0.0, "Load", "start_s", self.start_s, "must be >= 0")
        for key in ("load_mbit", "extra_delay_ms", "extra_jitter_ms"):
            value = getattr(self, key)
            require(value >= 0.0, "Load", key, value, "must be >= 0")
        require(
            self.direction in LOAD_DIRECTIONS,
            "Load",
            "direction",
            self.direction,
            f"must be one of {LOAD_DIRECTIONS}",
        )

    @property
    def active(self) -> bool:
        """Whether the load is ever on."""
        return self.duty > 0.0

    def applies_to(self, direction: Direction) -> bool:
        """Whether the load shares the link in ``direction``."""
        if self.direction == "both":
            return True
        return (self.direction == "forward") == (direction == Direction.FORWARD)

    def is_on(self, time_s: float) -> bool:
        """Whether the load is running at ``time_s``."""
        if time_s < self.start_s:
            return False
        phase_s = (time_s - self.start_s) % self.period_s
        return phase_s < self.duty * self.period_s


@dataclass(frozen=True)
class Outage:
    """A scheduled link cut: every frame, both directions, is dropped for a while.

    The link is down during ``[start_s, start_s + duration_s)`` of schedule
    time (module doc: counted from the emulator start or from the last
    ``arm``). A frame entering the link during the outage is dropped, and so
    is one already in flight that would leave during it (the radio link is
    gone, so is what it carried). Unlike a stall nothing is delivered late:
    the far end sees a gap, as with a Wi-Fi disassociation. ``tc netem``
    cannot schedule this (:mod:`tablis_teleop.orchestrator.tc_netem`
    refuses such profiles).
    """

    start_s: float = 0.0
    duration_s: float = 0.0

    def __post_init__(self) -> None:
        require(self.start_s >= 0.0, "Outage", "start_s", self.start_s, "must be >= 0")
        require(self.duration_s > 0.0, "Outage", "duration_s", self.duration_s, "must be > 0")

    @property
    def end_s(self) -> float:
        """End of the outage (exclusive), s of schedule time."""
        return self.start_s + self.duration_s

    def covers(self, time_s: float) -> bool:
        """Whether the link is down at ``time_s`` (schedule time)."""
        return self.start_s <= time_s < self.end_s


@dataclass(frozen=True)
class LinkProfile:
    """What the link between the two hosts does to every frame (module doc: semantics).

    Attributes:
        name: short identifier, e.g. ``"nominal"``.
        description: what the profile models and where the numbers come from.
        delay_ms: mean one-way propagation delay per direction, ms.
        jitter_ms: standard deviation of the one-way jitter, ms (both directions).
        distribution: jitter shape: normal, uniform, pareto, paretonormal or none.
        loss_pct: independent loss probability per frame, % (good state when
            ``burst`` is set).
        burst: Gilbert-Elliott burst loss (default: never enters a burst).
        spikes: interference stalls (default: none).
        bandwidth_mbit: link rate, Mbit/s; 0 = unlimited (no serialisation delay).
        queue_limit_frames: frames that may wait for transmission before tail drop.
        load: periodic background load (default: duty 0, never on).
        outages: scheduled link cuts (default: none), sorted and not overlapping.

    """

    name: str
    description: str = ""
    delay_ms: PerDirection = PerDirection()
    jitter_ms: float = 0.0
    distribution: str = "normal"
    loss_pct: float = 0.0
    burst: BurstLoss = BurstLoss()
    spikes: Spikes = Spikes()
    bandwidth_mbit: float = 0.0
    queue_limit_frames: int = 1000
    load: Load = Load()
    outages: tuple[Outage, ...] = ()

    def __post_init__(self) -> None:
        for i in range(1, len(self.outages)):
            previous, outage = self.outages[i - 1], self.outages[i]
            require(
                outage.start_s >= previous.end_s,
                "LinkProfile",
                f"outages[{i}].start_s",
                outage.start_s,
                f"must be >= the end of outages[{i - 1}] ({previous.end_s:g} s): "
                "sorted, not overlapping",
            )
        require(bool(self.name.strip()), "LinkProfile", "name", self.name, "must not be empty")
        require(self.jitter_ms >= 0.0, "LinkProfile", "jitter_ms", self.jitter_ms, "must be >= 0")
        require(
            self.distribution in DISTRIBUTIONS,
            "LinkProfile",
            "distribution",
            self.distribution,
            f"must be one of {DISTRIBUTIONS}",
        )
        require(
            self.distribution != "none" or self.jitter_ms == 0.0,
            "LinkProfile",
            "jitter_ms",
            self.jitter_ms,
            "must be 0 when distribution is none",
        )
        require(
            0.0 <= self.loss_pct <= 100.0,
            "LinkProfile",
            "loss_pct",
            self.loss_pct,
            "must be in [0, 100]",
        )
        require(
            self.bandwidth_mbit >= 0.0,
            "LinkProfile",
            "bandwidth_mbit",
            self.bandwidth_mbit,
            "must be >= 0 (0 = unlimited)",
        )
        require(
            self.queue_limit_frames >= 1,
            "LinkProfile",
            "queue_limit_frames",
            self.queue_limit_frames,
            "must be >= 1",
        )
        if self.load.load_mbit > 0.0:
            require(
                0.0 < self.load.load_mbit < self.bandwidth_mbit,
                "LinkProfile",
                "load.load_mbit",
                self.load.load_mbit,
                f"needs a finite bandwidth_mbit above it (bandwidth_mbit={self.bandwidth_mbit})",
            )

    def to_mapping(self) -> dict[str, Any]:
        """Plain-value form (YAML/JSON ready) that :func:`profile_from_mapping` reads back."""
        return dataclasses.asdict(self)


def ideal_profile() -> LinkProfile:
    """A link that forwards every frame at once (for baselines and tests)."""
    return LinkProfile(
        name="ideal",
        description="no impairment",
        distribution="none",
    )


def profile_from_mapping(mapping: Mapping[str, Any], source: str) -> LinkProfile:
    """Build a profile from plain values; ``source`` names their origin in errors.

    Raises:
        ConfigError: on unknown keys, wrong types or out-of-range values.

    """
    return config_from_mapping(LinkProfile, mapping, source)


def load_profile(path: str | Path) -> LinkProfile:
    """Read a profile from a YAML file, checking it completely.

    Raises:
        ConfigError: naming ``path`` when the file cannot be read, is not valid
            YAML, is not a mapping, or holds an invalid profile.

    """
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(source, "<file>", None, f"cannot read: {exc}") from exc
    try:
        data = safe_load_unique(text)
    except yaml.YAMLError as exc:
        raise ConfigError(source, "<file>", None, f"invalid YAML: {exc}") from exc
    if not isinstance(data, Mapping):
        raise ConfigError(source, "<root>", data, "expected a mapping of profile keys")
    return profile_from_mapping(data, source)


# --------------------------------------------------------------------------- model


# Lower bound of the unit jitter of each distribution (normal has none: -inf).
_UNIT_JITTER_LOWER_BOUND = {
    "none": 0.0,
    "normal": -math.inf,
    "uniform": -math.sqrt(3.0),
    # (Lomax - mean) / std is bounded below by -mean / std = -sqrt((a - 2) / a).
    "pareto": -math.sqrt((PARETO_SHAPE - 2.0) / PARETO_SHAPE),
    "paretonormal": -math.inf,
}


def _unit_jitter(rng: np.random.Generator, distribution: str, n: int) -> np.ndarray:
    """Draw ``n`` zero-mean, unit-variance jitter samples of ``distribution``."""
    if distribution == "none":
        return np.zeros(n)
    if distribution == "normal":
        return rng.standard_normal(n)
    if distribution == "uniform":
        half_width = math.sqrt(3.0)  # U(-a, a) has variance a^2 / 3
        return rng.uniform(-half_width, half_width, n)
    a = PARETO_SHAPE
    # numpy's pareto() is Lomax: mean 1/(a-1), variance a/((a-1)^2 (a-2)).
    lomax_mean = 1.0 / (a - 1.0)
    lomax_std = math.sqrt(a / ((a - 1.0) ** 2 * (a - 2.0)))
    pareto = (rng.pareto(a, n) - lomax_mean) / lomax_std
    if distribution == "pareto":
        return pareto
    # paretonormal: a quarter of the variance normal, three quarters Pareto
    # (the mix tc netem's paretonormal table uses).
    return 0.5 * rng.standard_normal(n) + math.sqrt(0.75) * pareto


class _DirectionState:
    """Mutable per-direction state of a :class:`LinkModel`."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.draws = np.empty((0, 4))
        self.next_draw = 0
        self.last_arrival_s = -math.inf
        self.last_delivery_s = -math.inf
        self.tx_free_s = -math.inf  # end of the last transmission
        self.tx_ends_s: collections.deque[float] = collections.deque()  # queued frames
        self.burst_bad = False
        self.frames = 0
        self.delivered = 0
        self.dropped_loss = 0
        self.dropped_queue = 0
        self.dropped_outage = 0


class LinkModel:
    """Delivery time of each frame over a link with a given profile.

    The model is fed frames in arrival order per direction and answers when
    each one leaves the far end, or that it is dropped. It keeps the state a
    real link has (queue, burst state, last delivery for FIFO order) and reads
    no clock: times are the caller's, in seconds, ``>= 0``.

    Determinism: per-frame random numbers come from one stream per direction,
    and stalls from a stream keyed by (seed, 1 s block), so a given seed and
    the same arrival times per direction give the same delivery times,
    whatever the interleaving of the two directions.
    """

    def __init__(self, profile: LinkProfile, seed: int, stream: int = 0) -> None:
        """Create the model; ``seed`` (>= 0) fixes every random choice.

        ``stream`` (>= 0) selects independent per-frame draws (jitter, loss) for
        one of several message streams sharing the link, while stalls, load
        periods and outages, which belong to the link, depend on ``seed`` only.
        """
        if seed < 0 or stream < 0:
            raise ValueError(f"seed and stream must be >= 0, got {seed}, {stream}")
        self.profile = profile
        self.seed = seed
        self.stream = stream
        # Outage times are counted from here (model time, s); see module doc.
        self.schedule_origin_s = 0.0
        self._stall_cache: dict[int, list[tuple[float, float]]] = {}
        self.reset()

    def reset(self) -> None:
        """Forget all frames; the model behaves as freshly created."""
        entropy = self.seed if self.stream == 0 else [self.seed, self.stream]
        children = np.random.SeedSequence(entropy).spawn(2)
        self._dirs = [_DirectionState(np.random.default_rng(child)) for child in children]
        self._stall_cache.clear()

    # -- public queries -------------------------------------------------------

    def delivery_time_s(
        self, arrival_time_s: float, size_bytes: int, direction: Direction | int
    ) -> float | None:
        """Return when a frame entering the link at ``arrival_time_s`` leaves it, or None.

        Args:
            arrival_time_s: time the frame enters the link, s; not earlier than
                the previous frame of the same direction.
            size_bytes: whole frame length (Ethernet header included), bytes.
            direction: ``Direction.FORWARD`` or ``Direction.REVERSE`` (0 or 1).

        Returns:
            The delivery time in s (``>= arrival_time_s``), or None when dropped.

        Raises:
            ValueError: on a negative or non-finite time, a negative size, an
                unknown direction, or an arrival earlier than the previous one.

        """
        direction = Direction(direction)
        if not math.isfinite(arrival_time_s) or arrival_time_s < 0.0:
            raise ValueError(f"arrival_time_s must be finite and >= 0, got {arrival_time_s}")
        if size_bytes < 0:
            raise ValueError(f"size_bytes must be >= 0, got {size_bytes}")
        state = self._dirs[direction]
        if arrival_time_s < state.last_arrival_s:
            raise ValueError(
                f"arrival_time_s={arrival_time_s} is earlier than the previous frame "
                f"({state.last_arrival_s}) in direction {direction.name}"
            )
        state.last_arrival_s = arrival_time_s
        state.frames += 1
        u_loss, u_burst, jitter_unit, load_unit = self._draw(state)
        profile = self.profile

        if self.outage_at(arrival_time_s) is not None:
            state.dropped_outage += 1
            return None
        if self._lost(state, u_loss, u_burst):
            state.dropped_loss += 1
            return None

        while state.tx_ends_s and state.tx_ends_s[0] <= arrival_time_s:
            state.tx_ends_s.popleft()
        if len(state.tx_ends_s) >= profile.queue_limit_frames:
            state.dropped_queue += 1
            return None

        start_s = max(arrival_time_s, state.tx_free_s)
        start_s = self.stall_release_time_s(start_s)
        load_on = self.load_active(start_s, direction)
        bandwidth_mbit = profile.bandwidth_mbit
        if load_on:
            bandwidth_mbit -= profile.load.load_mbit
        serialisation_s = 8.0 * size_bytes / (bandwidth_mbit * 1e6) if bandwidth_mbit > 0 else 0.0
        tx_end_s = start_s + serialisation_s
        state.tx_free_s = tx_end_s
        state.tx_ends_s.append(tx_end_s)

        delay_ms = max(0.0, profile.delay_ms.get(direction) + profile.jitter_ms * jitter_unit)
        if load_on:
            load = profile.load
            delay_ms += max(0.0, load.extra_delay_ms + load.extra_jitter_ms * load_unit)
        delivery_s = max(tx_end_s + delay_ms * 1e-3, state.last_delivery_s)
        if self.outage_at(delivery_s) is not None:
            # In flight when the link went down. The transmission slot was
            # used, so the queue state above stays as it is.
            state.dropped_outage += 1
            return None
        state.last_delivery_s = delivery_s
        state.delivered += 1
        return delivery_s

    def min_delay_s(self, direction: Direction | int) -> float:
        """A lower bound of every delivery delay in ``direction`` (s): the lookahead.

        Jitter can only shorten the propagation delay down to its
        distribution's lower bound (normal: unbounded, so 0); queueing,
        stalls, load and serialisation only add.
        """
        profile = self.profile
        base_ms = profile.delay_ms.get(Direction(direction))
        if profile.jitter_ms > 0.0:
            low = _UNIT_JITTER_LOWER_BOUND[profile.distribution]
            base_ms = max(0.0, base_ms + profile.jitter_ms * low)
        return base_ms * 1e-3

    def outage_at(self, time_s: float) -> Outage | None:
        """The outage covering model time ``time_s``, or None when the link is up."""
        schedule_s = time_s - self.schedule_origin_s
        for outage in self.profile.outages:
            if outage.covers(schedule_s):
                return outage
        return None

    def outage_windows_s(self) -> list[tuple[float, float]]:
        """(start, end) of every outage in model time (the origin applied)."""
        origin = self.schedule_origin_s
        return [(origin + o.start_s, origin + o.end_s) for o in self.profile.outages]

    def stall_release_time_s(self, time_s: float) -> float:
        """Return when a transmission wanting to start at ``time_s`` may start.

        That is ``time_s`` itself outside stalls, else the end of the stall
        (or chain of overlapping stalls) covering it.
        """
        spikes = self.profile.spikes
        if not spikes.active:
            return time_s
        origin = self.schedule_origin_s
        release_s = time_s - origin  # in schedule time
        moved = True
        while moved:
            moved = False
            block = math.floor(release_s / STALL_BLOCK_S)
            for k in (block - 1, block):
                if k < 0:
                    continue
                for start_s, end_s in self._stalls(k):
                    if start_s <= release_s < end_s:
                        release_s = end_s
                        moved = True
        return release_s + origin

    def stalls_between(self, begin_s: float, end_s: float) -> list[tuple[float, float]]:
        """Return the (start_s, end_s) stalls that start in ``[begin_s, end_s)``, sorted.

        Model times (the schedule origin applied).
        """
        spikes = self.profile.spikes
        if not spikes.active or end_s <= begin_s:
            return []
        origin = self.schedule_origin_s
        begin_s, end_s = begin_s - origin, end_s - origin
        first = max(0, math.floor(begin_s / STALL_BLOCK_S))
        last = math.floor(end_s / STALL_BLOCK_S)
        found = [
            (start + origin, stop + origin)
            for k in range(first, last + 1)
            for start, stop in self._stalls(k)
            if begin_s <= start < end_s
        ]
        return sorted(found)

    def load_active(self, time_s: float, direction: Direction | int) -> bool:
        """Whether the background load slows ``direction`` at ``time_s``."""
        load = self.profile.load
        return load.active and load.applies_to(Direction(direction)) and load.is_on(time_s)

    def counters(self) -> dict[str, dict[str, int]]:
        """Frames seen, delivered and dropped (by cause) per direction name."""
        return {
            Direction(i).name.lower(): {
                "frames": s.frames,
                "delivered": s.delivered,
                "dropped_loss": s.dropped_loss,
                "dropped_queue": s.dropped_queue,
                "dropped_outage": s.dropped_outage,
            }
            for i, s in enumerate(self._dirs)
        }

    # -- internals ------------------------------------------------------------

    def _draw(self, state: _DirectionState) -> tuple[float, float, float, float]:
        """Return this frame's (u_loss, u_burst, unit jitter, unit load jitter)."""
        if state.next_draw >= len(state.draws):
            rng = state.rng
            n = _DRAW_BATCH
            # Column order is fixed so the stream does not depend on which
            # branches earlier frames took.
            state.draws = np.column_stack(
                (
                    rng.random(n),
                    rng.random(n),
                    _unit_jitter(rng, self.profile.distribution, n),
                    rng.standard_normal(n),
                )
            )
            state.next_draw = 0
        row = state.draws[state.next_draw]
        state.next_draw += 1
        return float(row[0]), float(row[1]), float(row[2]), float(row[3])

    def _lost(self, state: _DirectionState, u_loss: float, u_burst: float) -> bool:
        """Advance the loss chain for one frame and say whether the frame is lost."""
        burst = self.profile.burst
        loss_pct = self.profile.loss_pct
        if burst.enter_pct > 0.0:
            if state.burst_bad:
                state.burst_bad = u_burst >= burst.exit_pct * 1e-2
            else:
                state.burst_bad = u_burst < burst.enter_pct * 1e-2
            if state.burst_bad:
                loss_pct = burst.loss_pct
        return u_loss < loss_pct * 1e-2

    def _stalls(self, block: int) -> list[tuple[float, float]]:
        """Stalls starting in block ``block`` (drawn once, cached for nearby blocks)."""
        cached = self._stall_cache.get(block)
        if cached is not None:
            return cached
        spikes = self.profile.spikes
        rng = np.random.default_rng([self.seed, 0x57A11, block])
        count = int(rng.poisson(spikes.rate_hz * STALL_BLOCK_S))
        starts_s = block * STALL_BLOCK_S + rng.random(count) * STALL_BLOCK_S
        sizes_s = rng.uniform(spikes.min_ms, spikes.max_ms, count) * 1e-3
        stalls = sorted((float(s), float(s + d)) for s, d in zip(starts_s, sizes_s, strict=True))
        if len(self._stall_cache) >= 8:
            # Queries move forward in time; keep the recent blocks only.
            del self._stall_cache[min(self._stall_cache)]
        self._stall_cache[block] = stalls
        return stalls


# --------------------------------------------------------------------------- analysis


@dataclass(frozen=True)
class DelayStats:
    """Mean and standard deviation of a delay, ms."""

    mean_ms: float
    std_ms: float


def _uniform_moment(low: float, high: float, k: int) -> float:
    """E[X^k] for X uniform on [low, high]."""
    if high == low:
        return low**k
    return (high ** (k + 1) - low ** (k + 1)) / ((k + 1) * (high - low))


def _stall_extra_moments(spikes: Spikes, window_ms: float) -> tuple[float, float]:
    """Mean (ms) and second moment (ms^2) of the stall delay of one exchange.

    A random arrival lands in a stall of size L with probability r L and then
    waits uniform [0, L]: mean ``r E[L^2] / 2``, second moment ``r E[L^3] / 3``.
    ``window_ms`` > 0 adds the stalls that start during that window after
    the arrival (the reply of a round trip waits for them, about L each):
    ``r window E[L]`` and ``r window E[L^2]``. Stalls are taken as rare
    enough not to overlap.
    """
    if not spikes.active:
        return 0.0, 0.0
    rate_per_ms = spikes.rate_hz * 1e-3
    moment2 = _uniform_moment(spikes.min_ms, spikes.max_ms, 2)
    moment3 = _uniform_moment(spikes.min_ms, spikes.max_ms, 3)
    mean = rate_per_ms * (
        moment2 / 2.0 + window_ms * _uniform_moment(spikes.min_ms, spikes.max_ms, 1)
    )
    second = rate_per_ms * (moment3 / 3.0 + window_ms * moment2)
    return mean, second


def expected_one_way_stats(
    profile: LinkProfile,
    direction: Direction | int,
    size_bytes: int = 0,
    *,
    include_spikes: bool = True,
    include_load: bool = True,
) -> DelayStats:
    """Long-run mean and std of the one-way delay of sparse frames, ms.

    Frames are assumed sparse (gap well above jitter and serialisation time, no
    queueing behind other frames) and arriving at random times with respect
    to stalls and load periods; clipping of the jitter at zero delay is
    ignored (exact when ``delay_ms`` is several ``jitter_ms``). A stall of
    size L hit by a random arrival adds a delay uniform in [0, L], so with
    stall rate r the extra delay has mean ``r E[L^2] / 2`` and second moment
    ``r E[L^3] / 3`` (stalls rare enough not to overlap).
    """
    direction = Direction(direction)
    serialisation_ms = (
        8.0 * size_bytes / (profile.bandwidth_mbit * 1e3) if profile.bandwidth_mbit > 0 else 0.0
    )
    mean_ms = profile.delay_ms.get(direction) + serialisation_ms
    var_ms2 = profile.jitter_ms**2
    if include_spikes:
        extra_mean, extra_m2 = _stall_extra_moments(profile.spikes, window_ms=0.0)
        mean_ms += extra_mean
        var_ms2 += extra_m2 - extra_mean**2
    load = profile.load
    if include_load and load.active and load.applies_to(direction):
        on_serialisation_ms = serialisation_ms
        if load.load_mbit > 0:
            on_serialisation_ms = (
                8.0 * size_bytes / ((profile.bandwidth_mbit - load.load_mbit) * 1e3)
            )
        on_mean = load.extra_delay_ms + on_serialisation_ms - serialisation_ms
        extra_mean = load.duty * on_mean
        extra_m2 = load.duty * (on_mean**2 + load.extra_jitter_ms**2)
        mean_ms += extra_mean
        var_ms2 += extra_m2 - extra_mean**2
    return DelayStats(mean_ms=mean_ms, std_ms=math.sqrt(max(var_ms2, 0.0)))


def expected_rtt_stats(
    profile: LinkProfile,
    size_bytes: int = 0,
    *,
    include_spikes: bool = True,
    include_load: bool = True,
) -> DelayStats:
    """Long-run mean and std of a request/response round trip over the link, ms.

    A request goes FORWARD and its reply leaves as soon as it lands. Delays
    apart from stalls are the two one-way delays of
    :func:`expected_one_way_stats`, taken as independent. Stalls block both
    directions at once, so they are counted per round trip, not per
    direction: the request waits for a stall it meets, and the reply for
    stalls starting while the request is in flight. Host processing time is
    not included.
    """
    one_way = [
        expected_one_way_stats(
            profile, direction, size_bytes, include_spikes=False, include_load=include_load
        )
        for direction in (Direction.FORWARD, Direction.REVERSE)
    ]
    mean_ms = one_way[0].mean_ms + one_way[1].mean_ms
    var_ms2 = one_way[0].std_ms ** 2 + one_way[1].std_ms ** 2
    if include_spikes:
        extra_mean, extra_m2 = _stall_extra_moments(profile.spikes, one_way[0].mean_ms)
        mean_ms += extra_mean
        var_ms2 += extra_m2 - extra_mean**2
    return DelayStats(mean_ms=mean_ms, std_ms=math.sqrt(max(var_ms2, 0.0)))


def expected_loss_fraction(profile: LinkProfile) -> float:
    """Long-run fraction of frames lost by the loss model (queue drops excluded)."""
    good = profile.loss_pct * 1e-2
    burst = profile.burst
    if burst.enter_pct == 0.0:
        return good
    p_enter = burst.enter_pct * 1e-2
    p_exit = burst.exit_pct * 1e-2
    bad_fraction = p_enter / (p_enter + p_exit)
    return (1.0 - bad_fraction) * good + bad_fraction * burst.loss_pct * 1e-2
