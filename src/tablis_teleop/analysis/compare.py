"""Compare one stream of two recordings stamp by stamp (reproducibility, A/B runs).

``compare_stream(a, b, topic)`` reads ``topic`` from both runs, keys each
message by its header stamp (sim time in lockstep runs) and compares the
numeric payload element-wise at every stamp the two have in common: the
joint positions and velocities of a ``WholeBodyCommand``, the efforts of a
``JointState``, or every float field for other types. Two lockstep runs of the
same graph, scenario, parameters and seed must be identical at every common
stamp (difference exactly 0), with each run's stamps a prefix of the other's
(a run stops at a wall-clock moment, so one may have a few more).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tablis_teleop.analysis.bags import read_topics


@dataclass(frozen=True)
class StreamComparison:
    """Result of :func:`compare_stream` (stamps in ns)."""

    topic: str
    count_a: int
    count_b: int
    common: int
    identical: int
    first_difference_ns: int | None
    max_abs_difference: float
    duplicate_stamps: int  # the same stamp twice within one run with different content
    missing_inside: int  # stamps of one run inside the other's span but absent from it

    @property
    def reproducible(self) -> bool:
        """Every common stamp identical, neither run has holes or conflicting repeats."""
        return (
            self.common > 0
            and self.identical == self.common
            and self.duplicate_stamps == 0
            and self.missing_inside == 0
        )

    def summary(self) -> str:
        """One line for a report or a test failure."""
        first = "-" if self.first_difference_ns is None else f"{self.first_difference_ns / 1e9:.3f}"
        return (
            f"{self.topic}: {self.count_a} / {self.count_b} samples, {self.common} common, "
            f"{self.identical} identical ({100.0 * self.identical / max(self.common, 1):.1f} %), "
            f"first difference at {first} s, max |difference| {self.max_abs_difference:.3g}, "
            f"{self.duplicate_stamps} conflicting repeats, {self.missing_inside} holes"
        )


def _payload(msg: Any) -> np.ndarray:
    """The numeric content of a message as one flat float array."""
    for names in (("positions_rad", "velocities_radps"), ("position", "velocity", "effort")):
        if all(hasattr(msg, n) for n in names):
            return np.concatenate([np.asarray(getattr(msg, n), dtype=float) for n in names])
    values: list[float] = []
    _collect(msg, values)
    return np.asarray(values, dtype=float)


def _collect(value: Any, out: list[float]) -> None:
    if isinstance(value, bool | int | float | np.floating | np.integer):
        out.append(float(value))
    elif isinstance(value, np.ndarray):
        out.extend(np.asarray(value, dtype=float).ravel().tolist())
    elif isinstance(value, list | tuple):
        for item in value:
            _collect(item, out)
    elif hasattr(value, "__dataclass_fields__"):
        for name in value.__dataclass_fields__:
            if name in ("header", "trace", "__msgtype__"):
                continue  # stamps and wall-clock traces differ by nature
            _collect(getattr(value, name), out)


def stream_by_stamp(
    path: Path, topic: str, field: str | None = None
) -> tuple[dict[int, np.ndarray], int]:
    """``{stamp_ns: payload}`` of ``topic`` in a recording, and conflicting repeats.

    The payload is the message's numeric content (module doc), or only its
    ``field`` when given. A repeated stamp with the same payload (a stage
    answering a repeated input) is kept once; one with a different payload is
    counted.
    """
    out: dict[int, np.ndarray] = {}
    conflicts = 0
    for _host, _topic, _log_ns, msg in read_topics(Path(path), (topic,)):
        stamp = msg.header.stamp
        stamp_ns = int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
        payload = _payload(msg) if field is None else np.asarray(getattr(msg, field), dtype=float)
        previous = out.get(stamp_ns)
        if previous is not None:
            if previous.shape != payload.shape or not np.array_equal(previous, payload):
                conflicts += 1
            continue
        out[stamp_ns] = payload
    return out, conflicts


def compare_stream(a: Path, b: Path, topic: str) -> StreamComparison:
    """Compare ``topic`` of recordings ``a`` and ``b`` at every common stamp (module doc)."""
    stream_a, conflicts_a = stream_by_stamp(a, topic)
    stream_b, conflicts_b = stream_by_stamp(b, topic)
    common = sorted(set(stream_a) & set(stream_b))
    identical = 0
    first = None
    worst = 0.0
    for stamp in common:
        x, y = stream_a[stamp], stream_b[stamp]
        if x.shape == y.shape and np.array_equal(x, y):
            identical += 1
            continue
        if first is None:
            first = stamp
        gap = float(np.nanmax(np.abs(x - y))) if x.shape == y.shape else float("inf")
        worst = max(worst, gap)
    missing = 0
    for mine, other in ((stream_a, stream_b), (stream_b, stream_a)):
        if other:
            lo, hi = min(other), max(other)
            missing += sum(1 for s in mine if lo <= s <= hi and s not in other)
    return StreamComparison(
        topic, len(stream_a), len(stream_b), len(common), identical, first, worst,
        conflicts_a + conflicts_b, missing,
    )  # fmt: skip
