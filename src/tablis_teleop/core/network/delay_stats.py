"""Round-trip delay bookkeeping for the delay prober (thesis 5.3, Fig 5.3-5.6).

Probes are registered when sent and matched when they come back. A probe not
back within ``loss_timeout_s`` counts as lost (a late return after that is
ignored, so a probe is either received or lost, never both). ``summary``
reports the window since the previous summary.

Start-up: the probes sent before the first one that came back were sent
before the reflector was discovered; when that first timely echo arrives they are
dropped as ``unanswered_at_start``, not counted as link loss (a reflector that
never answers still shows as 100 % loss).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tablis_teleop.core.config import require
from tablis_teleop.core.types import DelayStatistics


@dataclass(frozen=True)
class DelayWindowConfig:
    """Settings of :class:`DelayWindow`."""

    loss_timeout_s: float = 1.0

    def __post_init__(self) -> None:
        require(self.loss_timeout_s > 0.0, "DelayWindowConfig", "loss_timeout_s",
                self.loss_timeout_s, "must be > 0")  # fmt: skip


class DelayWindow:
    """Matches sent and returned probes of one segment; summarises per window."""

    def __init__(self, segment: str, config: DelayWindowConfig | None = None) -> None:
        self.segment = segment
        self.config = config or DelayWindowConfig()
        self._pending: dict[int, float] = {}
        self._rtts_s: list[float] = []
        self._sent = 0
        self._lost = 0
        self._window_start_s: float | None = None
        self.total_sent = 0
        self.total_received = 0
        self.total_lost = 0
        self.unanswered_at_start = 0
        self._answered = False

    def reset(self) -> None:
        """Forget every probe and counter."""
        self.__init__(self.segment, self.config)  # type: ignore[misc]

    def on_sent(self, seq: int, t_s: float) -> None:
        """Register probe ``seq`` sent at ``t_s``."""
        if self._window_start_s is None:
            self._window_start_s = t_s
        self._pending[seq] = t_s
        self._sent += 1
        self.total_sent += 1

    def is_pending(self, seq: int) -> bool:
        """Whether probe ``seq`` was sent and is neither back nor expired yet."""
        return seq in self._pending

    def on_returned(self, seq: int, t_s: float) -> float | None:
        """Match probe ``seq`` back at ``t_s``; return its round trip (s), None if unknown/late."""
        sent_s = self._pending.pop(seq, None)
        if sent_s is None:
            return None
        rtt_s = t_s - sent_s
        if rtt_s > self.config.loss_timeout_s:
            self._lost += 1
            self.total_lost += 1
            return None
        if not self._answered:
            self._answered = True
            before = [s for s in self._pending if s < seq]
            for s in before:
                del self._pending[s]
            self.unanswered_at_start = len(before)
        self._rtts_s.append(max(rtt_s, 0.0))
        self.total_received += 1
        return rtt_s

    def _expire(self, t_s: float) -> None:
        deadline = t_s - self.config.loss_timeout_s
        expired = [seq for seq, sent_s in self._pending.items() if sent_s < deadline]
        for seq in expired:
            del self._pending[seq]
        self._lost += len(expired)
        self.total_lost += len(expired)

    def summary(self, t_s: float, stamp_ns: int) -> DelayStatistics:
        """Statistics since the previous summary, then start a new window at ``t_s``."""
        self._expire(t_s)
        rtts = np.asarray(self._rtts_s, dtype=np.float64)
        start = self._window_start_s if self._window_start_s is not None else t_s
        received, lost = len(rtts), self._lost
        due = received + lost
        if received:
            mean, p50, p99 = float(rtts.mean()), *np.percentile(rtts, [50.0, 99.0]).tolist()
            max_s, min_s = float(rtts.max()), float(rtts.min())
        else:
            mean = p50 = p99 = max_s = min_s = 0.0
        stats = DelayStatistics(
            stamp_ns=stamp_ns, segment=self.segment, window_s=max(t_s - start, 0.0),
            sent=self._sent, received=received, lost=lost,
            loss_ratio=(lost / due) if due else 0.0,
            mean_s=mean, p50_s=float(p50), p99_s=float(p99), max_s=max_s, min_s=min_s,
        )  # fmt: skip
        self._rtts_s = []
        self._sent = 0
        self._lost = 0
        self._window_start_s = t_s
        return stats
