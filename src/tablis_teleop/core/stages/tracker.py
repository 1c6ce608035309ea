"""The operator-tracker stage: operator input at t -> whole-body targets of t (thesis 3.6).

One cycle per control period of sim time (lockstep) or of the wall-clock
timer (realtime). The source (a scenario, a replayed recording, or the TABLIS
master's state) is sampled at the stage's time, which is the time since the
first cycle; a master state, when the source is TABLIS, is the one the
link delivered by t (``master_state``; None: the newest so far is kept).
A clock that goes back (a restarted sim) restarts the tracker.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from tablis_teleop.core.haptics.types import MasterState
from tablis_teleop.core.lockstep import NS_PER_S
from tablis_teleop.core.operator.source import OperatorSource
from tablis_teleop.core.operator.tablis_source import TablisSource
from tablis_teleop.core.operator.tracker import OperatorTracker, TrackerOutput
from tablis_teleop.core.types import StageStamp


@dataclass(frozen=True)
class TrackerStageOutput:
    """One cycle: the tracker output (targets stamped t), its time, the master age."""

    out: TrackerOutput
    t_s: float  # the tracker's time: since the first cycle
    master_age_s: float  # t - the used master sample's stamp (NaN: none / not TABLIS)
    restarted: bool = False


class TrackerStage:
    """:class:`OperatorTracker` fed by its source once per cycle (module doc)."""

    def __init__(self, tracker: OperatorTracker, source: OperatorSource) -> None:
        self.tracker = tracker
        self.source = source
        self.tablis = source if isinstance(source, TablisSource) else None
        self.t0_ns: int | None = None
        self.last_ns: int | None = None
        self.seq = 0

    def t_s(self, t_ns: int) -> float:
        """The tracker's time at stamp ``t_ns`` (0 before the first cycle)."""
        return 0.0 if self.t0_ns is None else (t_ns - self.t0_ns) / NS_PER_S

    def cycle(
        self, t_ns: int, master_state: MasterState | None = None, trace: tuple[StageStamp, ...] = ()
    ) -> TrackerStageOutput:
        """Run the cycle at ``t_ns``."""
        restarted = False
        if self.last_ns is not None and t_ns < self.last_ns:
            self.tracker.reset()
            if self.tablis is not None:
                self.tablis.reset()
            self.t0_ns = None
            restarted = True
        if self.t0_ns is None:
            self.t0_ns = t_ns
        self.last_ns = t_ns
        if self.tablis is not None and master_state is not None:
            latest = self.tablis.latest
            if latest is None or latest.stamp_ns != master_state.stamp_ns:
                self.tablis.push(master_state)
        t_s = self.t_s(t_ns)
        out = self.tracker.step(t_s, self.source.sample(t_s))
        age_s = float("nan")
        if self.tablis is not None and self.tablis.sample_stamp_ns is not None:
            age_s = (t_ns - self.tablis.sample_stamp_ns) / NS_PER_S
        self.seq += 1
        targets = replace(out.targets, stamp_ns=t_ns, seq=self.seq, trace=trace)
        return TrackerStageOutput(replace(out, targets=targets), t_s, age_s, restarted)
