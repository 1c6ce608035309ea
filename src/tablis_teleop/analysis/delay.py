"""Delay-prober results from a recording: statistics table and delay-over-time plot.

Mirrors thesis Fig 5.4-5.6 (master and slave segment delay over time under a
nominal, a loaded and an interfered Wi-Fi link). Round trips are read in wall
time (the real DDS crossing) or, for a run whose link was in sim time, in sim
time (what the control loops experienced; core/network/sim_probe.py).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tablis_teleop.analysis.bags import read_topics
from tablis_teleop.topics import DELAY_COMPLETED, DELAY_STATISTICS

# Thesis 5.3.2 (Fig 5.4-5.6): mean round trip master ~3 ms, slave ~4 ms with
# one Wi-Fi hop (ping ~2 ms); iperf load raises the slave delay while on;
# interference produces sporadic spikes up to ~120 ms.
THESIS_REFERENCE = {
    ("nominal", "master"): "mean ≈ 3 ms",
    ("nominal", "slave"): "mean ≈ 4 ms",
    ("loaded", "slave"): "rises while iperf runs",
    ("interference", "slave"): "spikes to ≈ 120 ms",
}


@dataclass(frozen=True)
class DelaySamples:
    """Completed probes of one segment: send time (s) and round trip (s), in one clock.

    Wall: send time from the first probe. Sim: the boundary's sim time.
    """

    segment: str
    t_s: np.ndarray
    rtt_s: np.ndarray
    sent: int
    lost: int
    t0_wall_ns: int = 0  # wall send time that t_s counts from (wall clock only)

    def summary(self) -> dict[str, float]:
        """Count, mean, p50, p99, max (ms) and loss ratio over the whole run."""
        r = self.rtt_s * 1e3
        due = len(r) + self.lost
        if len(r) == 0:
            return {"count": 0, "mean_ms": 0.0, "p50_ms": 0.0, "p99_ms": 0.0, "max_ms": 0.0,
                    "loss": (self.lost / due) if due else 0.0}  # fmt: skip
        p50, p99 = np.percentile(r, [50, 99])
        return {"count": len(r), "mean_ms": float(r.mean()), "p50_ms": float(p50),
                "p99_ms": float(p99), "max_ms": float(r.max()),
                "loss": (self.lost / due) if due else 0.0}  # fmt: skip


DELAY_TOPICS = (DELAY_COMPLETED, DELAY_STATISTICS)


def load_delay_samples(bag: Path, clock: str = "wall") -> dict[str, DelaySamples]:
    """Per-segment probes and loss counts from ``/delay/completed`` and ``/delay/statistics``.

    Loss is counted from the first statistics window in which the segment's
    reflector answered, so discovery at start-up is not reported as link loss.
    """
    messages = ((topic, msg) for _h, topic, _s, msg in read_topics(bag, DELAY_TOPICS))
    return delay_samples(messages, clock)


def _round_trip(msg: Any, clock: str) -> tuple[int, int] | None:
    """(sent ns, round trip ns) of a completed probe in ``clock``; None if it has none."""
    if clock == "wall":
        return msg.sent_wall_ns, msg.returned_wall_ns - msg.sent_wall_ns
    if not getattr(msg, "sim_time", False) or msg.returned_sim_ns < 0:
        return None  # lost in sim time: counted by the statistics
    return msg.sent_sim_ns, msg.returned_sim_ns - msg.sent_sim_ns


def delay_samples(
    messages: Iterable[tuple[str, Any]], clock: str = "wall"
) -> dict[str, DelaySamples]:
    """:func:`load_delay_samples` on already read ``(topic, message)`` pairs, in log order."""
    if clock not in ("wall", "sim"):
        raise ValueError(f"clock must be 'wall' or 'sim', got {clock!r}")
    times: dict[str, list[int]] = {}
    rtts: dict[str, list[float]] = {}
    sent: dict[str, int] = {}
    lost: dict[str, int] = {}
    t0 = None
    for topic, msg in messages:
        if topic == DELAY_COMPLETED:
            got = _round_trip(msg, clock)
            if got is None:
                continue
            sent_ns, rtt_ns = got
            t0 = sent_ns if t0 is None else min(t0, sent_ns)
            times.setdefault(msg.segment, []).append(sent_ns)
            rtts.setdefault(msg.segment, []).append(rtt_ns * 1e-9)
        elif (getattr(msg, "clock", "") or "wall") != clock:
            continue
        elif msg.received > 0 or msg.segment in sent:
            # Loss counts from the first window in which the segment answered:
            # before that the reflector was not discovered yet (start-up, not link loss).
            sent[msg.segment] = sent.get(msg.segment, 0) + msg.sent
            lost[msg.segment] = lost.get(msg.segment, 0) + msg.lost
    origin = (t0 or 0) if clock == "wall" else 0
    out = {}
    for segment in sorted(set(times) | set(sent)):
        t = (np.asarray(times.get(segment, []), dtype=np.int64) - origin) * 1e-9
        out[segment] = DelaySamples(segment, t, np.asarray(rtts.get(segment, [])),
                                    sent.get(segment, 0), lost.get(segment, 0),
                                    origin)  # fmt: skip
    return out


def plot_delay_over_time(
    runs: dict[str, dict[str, DelaySamples]],
    path: Path,
    clock: str = "wall",
    time_label: str | None = None,
) -> Path:
    """One panel per link profile: each segment's round trip (ms) over time, like Fig 5.4-5.6.

    ``time_label`` names the x axis when the samples' ``t_s`` were mapped to
    another time base than ``clock``'s (a run's sim time).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(runs), 1, figsize=(8, 2.4 * len(runs)), squeeze=False)
    for ax, (profile, segments) in zip(axes[:, 0], runs.items(), strict=True):
        for segment, s in segments.items():
            ax.plot(s.t_s, s.rtt_s * 1e3, ".", ms=2, label=f"{segment} segment")
        ax.set_title(f"link profile: {profile}")
        ax.set_ylabel(f"round trip ({clock} ms)")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel(
        time_label or ("sim time (s)" if clock == "sim" else "wall time from the first probe (s)")
    )
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
