"""One message stream over the emulated Wi-Fi link, in the robot's (sim) time.

In a lockstep run the two sims own time, so a link delay must be a sim-time
quantity: a sample stamped ``s`` (sender's sim time) that the link delays by
``d`` is seen by the receiver's cycle at the first ``t >= s + d``, whatever
the machine's real-time factor (DESIGN.md, "Timing"; wave one applied the
delay in wall time and the robot felt it times the RTF). The delay, jitter,
loss, stalls, load and outages are those of the profile's
:class:`~tablis_teleop.core.network.profiles.LinkModel`, fed with the sample
stamps as arrival times, so they are reproducible from the seed.

This is a conservative co-simulation link: the receiver may only run its
cycle at ``t`` when no sample it has not seen yet could be delivered by
``t``. The sender publishes one sample per period ``P`` on a grid of sim time
(lockstep stages answer every cycle), in order, over a reliable transport,
and no delivery is faster than the profile's lower bound ``d_min``; so after
the sample stamped ``s`` the next one, stamped ``s + P``, arrives no earlier
than ``s + P + d_min``, and :meth:`SimLink.complete_through` is
``s + P + d_min > t``. With ``d_min = 0`` this is still deadlock-free
because a sim publishes its sample of ``t`` before it waits for the command
of ``t``.

Schedule origin: sim time 0 (stalls, load periods and outages of the profile
are counted from the start of the run's time line).
"""

from __future__ import annotations

import math
import zlib

from tablis_teleop.core.network.profiles import Direction, LinkModel, LinkProfile

NS_PER_S = 1_000_000_000
# Margin under the lookahead bound: float rounding of a delivery time must never
# make a sample due earlier than the bound promised.
_BOUND_MARGIN_NS = 1_000


def stream_id(name: str) -> int:
    """A stable (process-independent) stream number for a topic name."""
    return zlib.crc32(name.encode()) + 1


class SimLink:
    """Deliveries of one stream in one direction (module doc).

    Args:
        profile: the link profile.
        seed: the run's link seed (stalls and outages are shared by all streams).
        direction: ``Direction.FORWARD`` (master -> slave) or ``REVERSE``.
        stream: the stream's name (its topic); picks its own jitter and loss draws.
        sender_period_ns: the sender's publish period (its stamps' grid).
        start_ns: the sender's first stamp (the run's start).

    """

    def __init__(
        self,
        profile: LinkProfile,
        seed: int,
        direction: Direction | int,
        stream: str,
        sender_period_ns: int,
        start_ns: int = 0,
    ) -> None:
        if sender_period_ns <= 0:
            raise ValueError(f"sender_period_ns must be > 0, got {sender_period_ns}")
        self.direction = Direction(direction)
        self.stream = stream
        self.model = LinkModel(profile, seed, stream_id(stream))
        self.period_ns = int(sender_period_ns)
        min_delay_ns = math.floor(self.model.min_delay_s(self.direction) * NS_PER_S)
        self.min_delay_ns = max(0, min_delay_ns - _BOUND_MARGIN_NS)
        self.start_ns = int(start_ns)
        self.last_stamp_ns: int | None = None
        self.received = 0
        self.delivered = 0
        self.dropped = 0
        self.gaps = 0  # grid stamps the sender never sent (must stay 0 in lockstep)
        self.max_delay_ns = 0

    @property
    def profile(self) -> LinkProfile:
        """The link profile."""
        return self.model.profile

    def next_stamp_ns(self) -> int:
        """The stamp of the next sample this link expects from the sender."""
        if self.last_stamp_ns is None:
            return self.start_ns
        return self.last_stamp_ns + self.period_ns

    def receive(self, stamp_ns: int, size_bytes: int = 0) -> int | None:
        """Take the sender's next sample; return its delivery time (ns), or None if lost.

        Raises:
            ValueError: a stamp not after the previous one, before the start, or
                off the sender's grid (the periods of the graph do not match).

        """
        if stamp_ns < self.start_ns or (stamp_ns - self.start_ns) % self.period_ns:
            raise ValueError(
                f"{self.stream}: stamp {stamp_ns} ns is off the sender's grid "
                f"({self.period_ns} ns from {self.start_ns} ns): check the graph's periods"
            )
        if self.last_stamp_ns is not None:
            if stamp_ns <= self.last_stamp_ns:
                raise ValueError(
                    f"{self.stream}: stamp {stamp_ns} ns not after the previous one "
                    f"({self.last_stamp_ns} ns)"
                )
            self.gaps += (stamp_ns - self.last_stamp_ns) // self.period_ns - 1
        self.last_stamp_ns = stamp_ns
        self.received += 1
        due_s = self.model.delivery_time_s(stamp_ns / NS_PER_S, size_bytes, self.direction)
        if due_s is None:
            self.dropped += 1
            return None
        due_ns = max(round(due_s * NS_PER_S), stamp_ns)
        self.delivered += 1
        self.max_delay_ns = max(self.max_delay_ns, due_ns - stamp_ns)
        return due_ns

    def complete_through(self, t_ns: int) -> bool:
        """Whether no sample not yet received can be delivered at or before ``t_ns``."""
        return self.next_stamp_ns() + self.min_delay_ns > t_ns

    def counters(self) -> dict[str, int]:
        """Samples received, delivered, dropped; grid gaps; the largest delay (ns)."""
        return {
            "received": self.received,
            "delivered": self.delivered,
            "dropped": self.dropped,
            "gaps": self.gaps,
            "max_delay_ns": self.max_delay_ns,
        }
