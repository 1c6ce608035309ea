"""Faults injected into a running graph: kill a node process, or freeze it for a while.

``teleop run --fault SPEC`` (repeatable):

* ``kill:NODE@T`` — SIGKILL to NODE's process group when its host's clock
  reaches T; the orchestrator then applies NODE's restart policy (graph
  file, ``restart:``) as for any other exit;
* ``freeze:NODE@T`` or ``freeze:NODE@T+D`` — SIGSTOP at T, SIGCONT D wall
  seconds later (default 1 s): a process that hangs (swapping, a stuck
  driver) and comes back.

T is sim time on NODE's host clock in a lockstep graph (what the bags show),
wall seconds after readiness in a realtime one. The clock is read from the
host's graph_monitor reports (every 0.25 s of wall time), so a fault lands
within one report of T; what was done and when (sim and wall time) is
written to ``faults.json`` in the run directory and beside the bag. NODE is
any process of the run, the monitors (``graph_monitor_<host>``, the
recorders) included.

In a lockstep graph a frozen stage stops the chain: no sim time passes
until it comes back, and the run goes on as if nothing happened (the
deadlock guard waits 60 s of wall time by default).
"""

from __future__ import annotations

import json
import re
import signal
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from tablis_teleop.core.errors import ConfigError

KINDS = ("kill", "freeze")
DEFAULT_FREEZE_S = 1.0
_SPEC = re.compile(
    r"^(?P<kind>[a-z]+):(?P<node>[A-Za-z0-9_]+)@(?P<at>[0-9.]+)(\+(?P<hold>[0-9.]+))?$"
)


@dataclass(frozen=True)
class Fault:
    """One fault to inject (module doc)."""

    kind: str
    node: str
    at_s: float
    hold_s: float = 0.0  # freeze: wall seconds stopped

    @property
    def spec(self) -> str:
        """The command-line form."""
        hold = f"+{self.hold_s:g}" if self.kind == "freeze" else ""
        return f"{self.kind}:{self.node}@{self.at_s:g}{hold}"


def parse_fault(text: str) -> Fault:
    """``kind:NODE@T[+D]`` -> Fault; ConfigError naming the option and what is wrong."""
    match = _SPEC.match(text.strip())
    if match is None:
        reason = "expected kill:NODE@T or freeze:NODE@T[+D] (T sim s, D wall s)"
        raise ConfigError("command line", "--fault", text, reason)
    kind = match["kind"]
    if kind not in KINDS:
        raise ConfigError("command line", "--fault", text, f"kind not one of {list(KINDS)}")
    try:
        at_s = float(match["at"])
        hold_s = float(match["hold"]) if match["hold"] else DEFAULT_FREEZE_S
    except ValueError:
        raise ConfigError("command line", "--fault", text, "T and D must be numbers") from None
    if kind == "kill" and match["hold"]:
        raise ConfigError("command line", "--fault", text, "+D is for freeze only")
    if kind == "freeze" and not 0.0 < hold_s <= 600.0:
        raise ConfigError("command line", "--fault", text, "D must be within (0, 600] s")
    return Fault(kind, match["node"], at_s, hold_s if kind == "freeze" else 0.0)


def check_fault_nodes(faults: Sequence[Fault], process_names: Sequence[str]) -> None:
    """ConfigError when a fault names a process the run does not have."""
    for fault in faults:
        if fault.node not in process_names:
            raise ConfigError(
                "command line",
                "--fault",
                fault.spec,
                f"no process {fault.node!r} in this run (processes: {', '.join(process_names)})",
            )


class FaultInjector:
    """Injects the faults of a run as its clocks reach them (module doc).

    ``processes`` maps process names to objects with ``signal(sig)``,
    ``running`` and ``pid`` (:class:`~tablis_teleop.orchestrator.supervisor.ManagedProcess`).
    """

    def __init__(
        self,
        faults: Sequence[Fault],
        processes: Mapping[str, Any],
        host_of: Mapping[str, str],
        lockstep: bool,
        sink: Any,
    ) -> None:
        self._todo = sorted(faults, key=lambda f: f.at_s)
        self._processes, self._host_of = processes, host_of
        self.lockstep, self.sink = lockstep, sink
        self._frozen: list[tuple[float, str]] = []  # (wall time to continue, name)
        self.done: list[dict[str, Any]] = []

    def _clock_s(self, name: str, sim_time_s: Mapping[str, float], since_ready_s: float):
        if not self.lockstep:
            return since_ready_s
        return sim_time_s.get(self._host_of[name])

    def poll(self, now_s: float, sim_time_s: Mapping[str, float], since_ready_s: float) -> None:
        """Inject what is due; continue what has been frozen long enough."""
        for until_s, name in list(self._frozen):
            if now_s >= until_s:
                self._frozen.remove((until_s, name))
                self._processes[name].signal(signal.SIGCONT)
                self.sink.info(f"fault: {name} continued (SIGCONT)")
        for fault in list(self._todo):  # each on its own host's clock
            clock_s = self._clock_s(fault.node, sim_time_s, since_ready_s)
            if clock_s is not None and clock_s >= fault.at_s:
                self._todo.remove(fault)
                self._inject(fault, clock_s, now_s)

    def _inject(self, fault: Fault, clock_s: float, now_s: float) -> None:
        proc = self._processes[fault.node]
        record = asdict(fault) | {
            "clock_s": clock_s,
            "wall_monotonic_s": now_s,
            "pid": proc.pid,
            "injected": proc.running,
        }
        self.done.append(record)
        what = "sim" if self.lockstep else "wall, after readiness"
        if not proc.running:
            self.sink.info(f"fault: {fault.spec} not injected: {fault.node} is not running")
            return
        if fault.kind == "kill":
            proc.signal(signal.SIGKILL)
            self.sink.info(f"fault: killed {fault.node} (SIGKILL) at {clock_s:.3f} s ({what})")
        else:
            proc.signal(signal.SIGSTOP)
            self._frozen.append((now_s + fault.hold_s, fault.node))
            self.sink.info(
                f"fault: froze {fault.node} (SIGSTOP) at {clock_s:.3f} s ({what}) "
                f"for {fault.hold_s:g} s of wall time"
            )

    def release(self) -> None:
        """Continue every frozen process (the run is stopping)."""
        for _until, name in self._frozen:
            self._processes[name].signal(signal.SIGCONT)
        self._frozen.clear()

    def pending(self) -> list[Fault]:
        """Faults not injected yet."""
        return list(self._todo)

    def write(self, *dirs: Path | None) -> None:
        """``faults.json`` (what was injected, when; what never came due) into ``dirs``."""
        body = {
            "injected": self.done,
            "not_reached": [asdict(f) for f in self._todo],
            "written_unix_s": time.time(),
        }
        for d in dirs:
            if d is not None and d.is_dir():
                (d / "faults.json").write_text(json.dumps(body, indent=2) + "\n")
