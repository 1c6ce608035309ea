"""Setting the machine's stalls apart from the link's delays in wall-clock probe runs.

A wall-clock round trip across the emulated link is the link's delay plus
whatever held the processes up: on this shared 2-core VM a stall of a few
hundred milliseconds happens now and then (seen in CI: one nominal run with 4.6 %
of its probes over 100 ms, the emulator idle at 1 ms a frame). Such a stall is
not the link's, and a test of the link must not fail on it, nor excuse a real
link spike because of it. So the stall is measured by three witnesses that
do not cross the link, and only the time they saw stalled is taken off a
probe's round trip:

* a thread of the test process that wakes every 2 ms (a whole-VM stall or a
  starved scheduler shows as a gap in its wake-ups);
* the link emulator's late releases (``late_windows_wall_s`` of
  ``link_stats.json``: windows in which it could not forward a frame on time);
* the master segment's slow probes (two local hops that never cross the link).

What is left is the link's part. A profile's spike (a stall inside the link
model) is not seen by any witness, so it stays in full.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterable

import numpy as np

from tablis_teleop.analysis.delay import DelaySamples

WAKE_PERIOD_S = 0.002
GAP_MIN_S = 0.020  # a wake-up this late is a stall, not timer noise
MASTER_SLOW_MS = 30.0  # a master-segment probe this slow crossed a stall


class StallWitness:
    """A thread that wakes every 2 ms and keeps the wall-clock windows it overslept."""

    def __init__(self) -> None:
        self.windows_wall_s: list[tuple[float, float]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._watch, name="stall-witness", daemon=True)

    def __enter__(self) -> StallWitness:
        self._thread.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)

    def _watch(self) -> None:
        last = time.time()
        while not self._stop.wait(WAKE_PERIOD_S):
            now = time.time()
            if now - last >= GAP_MIN_S:
                self.windows_wall_s.append((last + WAKE_PERIOD_S, now))
            last = now


def _union(windows: Iterable[tuple[float, float]]) -> list[tuple[float, float]]:
    merged: list[list[float]] = []
    for start, end in sorted((float(a), float(b)) for a, b in windows if b > a):
        if merged and start <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], end)
        else:
            merged.append([start, end])
    return [(a, b) for a, b in merged]


def sent_and_returned_wall_s(samples: DelaySamples) -> tuple[np.ndarray, np.ndarray]:
    """Each probe's wall send and return time (Unix s)."""
    sent = samples.t0_wall_ns * 1e-9 + samples.t_s
    return sent, sent + samples.rtt_s


def master_stall_windows(master: DelaySamples) -> list[tuple[float, float]]:
    """The flights of master-segment probes slower than MASTER_SLOW_MS, less a typical trip."""
    sent, returned = sent_and_returned_wall_s(master)
    typical_s = float(np.median(master.rtt_s)) if len(master.rtt_s) else 0.0
    slow = master.rtt_s * 1e3 >= MASTER_SLOW_MS
    return [(s + typical_s, r) for s, r in zip(sent[slow], returned[slow], strict=True)]


def stall_windows(
    witness: StallWitness, link_stats: dict, master: DelaySamples | None
) -> list[tuple[float, float]]:
    """The union of what the witnesses saw stalled (wall s, merged).

    ``master`` None: the thread and the emulator only (to judge the master
    segment itself).
    """
    emulator = [tuple(w) for w in link_stats.get("late_windows_wall_s", [])]
    own = master_stall_windows(master) if master is not None else []
    return _union([*witness.windows_wall_s, *emulator, *own])


def _less_stalls_s(sent: np.ndarray, rtt_s: np.ndarray, windows) -> np.ndarray:
    returned = sent + rtt_s
    out = rtt_s.copy()
    for start, end in windows:
        out -= np.clip(np.minimum(returned, end) - np.maximum(sent, start), 0.0, None)
    return out


def link_part_of_round_trips_ms(
    samples: DelaySamples, windows: list[tuple[float, float]]
) -> np.ndarray:
    """Each probe's round trip (ms) less the witnessed stall time inside its flight."""
    sent, _ = sent_and_returned_wall_s(samples)
    return _less_stalls_s(sent, samples.rtt_s, windows) * 1e3


def link_part_ms(
    sent_wall_s: list[float | None], rtt_ms: list[float | None], windows
) -> list[float | None]:
    """:func:`link_part_of_round_trips_ms` for plain lists (a lost probe stays None)."""
    out: list[float | None] = list(rtt_ms)
    done = [i for i, (s, r) in enumerate(zip(sent_wall_s, rtt_ms, strict=True))
            if s is not None and r is not None]  # fmt: skip
    if done:
        sent = np.array([sent_wall_s[i] for i in done])
        less = _less_stalls_s(sent, np.array([rtt_ms[i] for i in done]) * 1e-3, windows)
        for i, v in zip(done, less * 1e3, strict=True):
            out[i] = float(v)
    return out


def stalled_fraction(windows: list[tuple[float, float]], samples: DelaySamples) -> float:
    """Share of the probing time that the witnesses saw stalled."""
    sent, returned = sent_and_returned_wall_s(samples)
    t0, t1 = float(sent.min()), float(returned.max())
    inside = sum(max(0.0, min(end, t1) - max(start, t0)) for start, end in windows)
    return inside / max(t1 - t0, 1e-9)


def describe(windows: list[tuple[float, float]], samples: DelaySamples, floor_ms: float) -> str:
    """Failure text: the witnessed stalls and the probes over ``floor_ms``, from the first probe."""
    t0 = samples.t0_wall_ns * 1e-9  # what t_s counts from
    slow = samples.rtt_s * 1e3 >= floor_ms
    stalls = [(round(a - t0, 3), round((b - a) * 1e3, 1)) for a, b in windows]
    t_slow, rtt_slow = np.round(samples.t_s[slow], 3), np.round(samples.rtt_s[slow] * 1e3, 1)
    probes = list(zip(t_slow.tolist(), rtt_slow.tolist(), strict=True))
    return (f"witnessed stalls (start s from the first probe, ms): {stalls}; "
            f"probes >= {floor_ms} ms (s, ms): {probes}")  # fmt: skip
