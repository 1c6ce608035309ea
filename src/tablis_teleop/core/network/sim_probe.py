"""Delay-prober round trips in the robot's (sim) time, over the sim-time link.

With the link in sim time (:mod:`~tablis_teleop.core.network.sim_link`) the
DDS traffic between the hosts is unimpaired; the profile's delays are
applied by the stages that receive the link's streams. The delay prober
(thesis 5.3, Fig 5.3) must then report what those stages experience, so its
probes take the same path in sim time:

* the boundary stamps each probe with its sim send time ``s`` (a grid of the
  probe period) and, for a segment that crosses the link, the link model's
  delivery time of the probe on the far side (``due``, or lost);
* the segment's control process sees the probe in its first cycle at or
  after ``due`` (:func:`reflect_time_ns`), like any sample its inbox releases,
  and echoes it stamped with that cycle's time ``r``;
* the echo crosses back: it is back at the boundary at the link model's
  delivery time of ``r`` in the reverse direction (or lost).

The sim round trip is therefore the link's two one-way delays (with their
jitter, stalls, load and outages, drawn from the run's seed for the probe
topics) plus the control cycle's quantisation: the same rule the control
streams obey, reproducible bit for bit. The wall-clock round trip of the same
probe is measured beside it and shows the real DDS crossing.
"""

from __future__ import annotations

from tablis_teleop.core.network.profiles import Direction, LinkModel, LinkProfile
from tablis_teleop.core.network.sim_link import NS_PER_S, SimLink, stream_id
from tablis_teleop.topics import delay_probe_topics

LOST = -1  # a sim time of a probe the link dropped


def reflect_time_ns(due_ns: int, cycle_period_ns: int) -> int:
    """The first control cycle at or after ``due_ns`` on a grid of ``cycle_period_ns`` from 0."""
    if cycle_period_ns <= 0:
        raise ValueError(f"cycle_period_ns must be > 0, got {cycle_period_ns}")
    if due_ns < 0:
        return LOST
    return -(-due_ns // cycle_period_ns) * cycle_period_ns


class SimProbePath:
    """The sim-time path of one segment's probes (module doc).

    Args:
        segment: the segment's name (its probe topics pick the link's draws).
        profile: the link profile, or None for a segment that does not cross it.
        seed: the run's link seed.
        probe_period_ns: the boundary's probe period (the send grid).
        start_ns: the first probe's stamp.

    """

    def __init__(
        self,
        segment: str,
        profile: LinkProfile | None,
        seed: int,
        probe_period_ns: int,
        start_ns: int,
    ) -> None:
        self.segment = segment
        out_topic, back_topic = delay_probe_topics(segment)
        self._out: SimLink | None = None
        self._back: LinkModel | None = None
        if profile is not None:
            self._out = SimLink(
                profile, seed, Direction.FORWARD, out_topic, probe_period_ns, start_ns
            )
            self._back = LinkModel(profile, seed, stream_id(back_topic))
        self._last_back_ns = 0

    @property
    def crosses_link(self) -> bool:
        """Whether the segment's probes cross the emulated link."""
        return self._out is not None

    def outbound(self, sent_ns: int, size_bytes: int = 0) -> int:
        """When a probe sent at ``sent_ns`` reaches the segment's side (ns), or :data:`LOST`."""
        if self._out is None:
            return sent_ns
        due = self._out.receive(sent_ns, size_bytes)
        return LOST if due is None else due

    def inbound(self, reflected_ns: int, size_bytes: int = 0) -> int:
        """When an echo reflected at ``reflected_ns`` is back at the boundary (ns), or :data:`LOST`.

        Echoes enter the reverse link in the order they were reflected; one that
        comes out of order (a reordering on the real transport) enters at the
        latest time seen, as a FIFO link would take it.
        """
        if reflected_ns < 0:
            return LOST
        if self._back is None:
            return reflected_ns
        entry_ns = max(reflected_ns, self._last_back_ns)
        self._last_back_ns = entry_ns
        back_s = self._back.delivery_time_s(entry_ns / NS_PER_S, size_bytes, Direction.REVERSE)
        return LOST if back_s is None else max(round(back_s * NS_PER_S), entry_ns)
