"""Fault campaign: kill or freeze each process of a bilateral walk, one run per fault.

    ./bringup_scripts/teleop bench faults [--graph bilateral_local] [--duration 8]
        [--kind kill --kind freeze] [--node NAME ...] [--seed 0] [--out DIR]

One reference run of the graph (the walk from 4 s of sim time, as in
``tests/system/test_bilateral.py``), then one run per (kind, process) with
``--fault KIND:NODE@T`` (:mod:`tablis_teleop.orchestrator.faults`): T is
drawn per run from the walk (seeded: ``--seed``), so faults land in any gait
phase. A killed process is restarted per its graph's ``restart:`` policy; one
without a policy fails the run, which then stops (the robot's last command
stays applied until the sim stops). A frozen one is stopped 1 s (wall).
Everything is lockstep, so the reference and a faulted run are the same
bits until the fault; the table says, per run:

* exit code, restarts, whether the slave fell (ground truth);
* how far the run got in sim time after the fault;
* the largest difference from the reference after the fault, on the
  robot's joint position command (rad) and the master's torque command
  (N·m), and the largest one-step change of each within 0.5 s after the
  fault against the reference's over the same stamps (a jump on resume
  shows as a ratio well above 1);
* conflicting repeats (a restarted stage answering stamps again, with
  other values) and holes in those streams;
* for a killed recorder (``graph_monitor_local``): how much of the bag is
  readable (its last message's stamp against the kill time).

``--restart-all`` gives every node without a ``restart:`` entry the policy
``on-failure`` (3 restarts, 0.5 s back-off) in a copy of the graph, to see
how each stage rejoins a running chain; not the simulators (``sim.*``): a
restarted sim is a new world at t = 0, and the chain stalls on it.

Writes ``faults_bench.json`` and the bags under ``--out``. About 2-4 min of
wall time per run on a 2-core machine (8 s of sim time).
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from tablis_teleop.analysis.bags import read_topics
from tablis_teleop.analysis.compare import stream_by_stamp
from tablis_teleop.analysis.metrics import falls_metrics
from tablis_teleop.analysis.recording import load_recording
from tablis_teleop.orchestrator.graph import REPO_ROOT, load_graph
from tablis_teleop.orchestrator.run import RunOptions, execute, make_plan
from tablis_teleop.topics import (
    MASTER_JOINT_TORQUE_COMMAND,
    SLAVE_GROUND_TRUTH,
    SLAVE_JOINT_COMMAND,
)

GRAPH = "bilateral_local"
SETS = ("operator_tracker.tracker.countdown_s=1.5", "tablis_sim.intent_start_s=4.0")
WALK_FROM_S = 4.5  # sim s: faults land in the walk (SETS: first step at 4.0 s)
# The commands compared with the reference, and the field that is compared.
STREAMS = {SLAVE_JOINT_COMMAND: "positions_rad", MASTER_JOINT_TORQUE_COMMAND: "effort"}
RESUME_WINDOW_S = 0.5
RECORDER = "graph_monitor_local"


def fault_times(seed: int, count: int, lo_s: float, hi_s: float) -> list[float]:
    """``count`` fault times in [lo_s, hi_s), ms resolution, reproducible per seed."""
    rng = np.random.default_rng(seed)
    return [round(float(t), 3) for t in rng.uniform(lo_s, hi_s, size=count)]


def deviation(
    ref: dict[int, np.ndarray], run: dict[int, np.ndarray], from_ns: int
) -> dict[str, Any]:
    """How ``run`` differs from ``ref`` from ``from_ns`` on (see module doc)."""
    common = sorted(s for s in set(ref) & set(run) if s >= from_ns)
    worst, first = 0.0, None
    for s in common:
        if ref[s].shape != run[s].shape:
            worst, first = float("inf"), first if first is not None else s
            continue
        gap = float(np.max(np.abs(ref[s] - run[s]))) if ref[s].size else 0.0
        if gap > 0.0 and first is None:
            first = s
        worst = max(worst, gap)
    window = [s for s in common if s < from_ns + int(RESUME_WINDOW_S * 1e9)]

    def max_step(stream: dict[int, np.ndarray]) -> float:
        steps = [
            np.max(np.abs(stream[b] - stream[a]))
            for a, b in itertools.pairwise(window)
            if stream[a].shape == stream[b].shape and stream[a].size
        ]
        return float(max(steps, default=0.0))

    ref_step, run_step = max_step(ref), max_step(run)
    stamps = sorted(run)
    period = min(np.diff(stamps)) if len(stamps) > 1 else 0
    holes = sum(int((b - a) // period) - 1 for a, b in itertools.pairwise(stamps)) if period else 0
    return {
        "common_after": len(common),
        "max_difference": worst,
        "first_difference_s": None if first is None else first / 1e9,
        "max_step_after": run_step,
        "reference_max_step": ref_step,
        "jump_ratio": run_step / ref_step if ref_step > 0 else None,
        "holes": holes,
    }


def command_stream(bag: Path, topic: str) -> tuple[dict[int, np.ndarray], int]:
    """``{stamp_ns: STREAMS[topic] values}`` and the conflicting repeats (another value)."""
    return stream_by_stamp(bag, topic, STREAMS[topic])


def readable_until_s(bag: Path) -> float | None:
    """Stamp (s) of the last ground-truth sample readable from a bag (killed writers too)."""
    last = None
    for _host, _topic, _log, msg in read_topics(bag, (SLAVE_GROUND_TRUTH,), warnings=[]):
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        last = t if last is None else max(last, t)
    return last


class _Tee:
    """The run's terminal output, also kept (restarts are counted from it)."""

    def __init__(self) -> None:
        self.parts: list[str] = []

    def write(self, text: str) -> None:
        self.parts.append(text)
        sys.stdout.write(text)

    def flush(self) -> None:
        sys.stdout.flush()

    def isatty(self) -> bool:
        return False


def _run(
    out: Path, name: str, duration_s: float, faults: tuple[str, ...], graph: str, timeout_s: float
) -> tuple[int, Path, str]:
    bag = out / name
    options = RunOptions(
        graph=graph,
        duration_s=duration_s,
        record=bag,
        sets=SETS,
        run_dir=out / f"run-{name}",
        faults=faults,
        readiness_timeout_s=timeout_s,
    )
    tee = _Tee()
    code = execute(make_plan(options), stream=tee)
    return code, bag, "".join(tee.parts)


def assess(
    ref: dict[str, dict[int, np.ndarray]], bag: Path, fault: dict[str, Any], code: int
) -> dict[str, Any]:
    """One faulted run's row (module doc)."""
    at_ns = round(fault["clock_s"] * 1e9)
    row: dict[str, Any] = {"exit_code": code, "fault_at_s": fault["clock_s"]}
    try:
        rec = load_recording(bag)
        falls = falls_metrics(rec)
        row["fallen"] = bool(falls.get("fallen", False))
    except Exception as exc:  # any reading error of a killed recorder's bag is the finding
        row["fallen"], row["bag_error"] = None, f"{type(exc).__name__}: {exc}"
    row["readable_until_s"] = readable_until_s(bag)
    for topic in STREAMS:
        stream, conflicts = command_stream(bag, topic)
        dev = deviation(ref[topic], stream, at_ns)
        dev["conflicting_repeats"] = conflicts
        dev["last_s"] = max(stream) / 1e9 if stream else None
        row[topic] = dev
    return row


def format_table(rows: dict[str, dict[str, Any]]) -> str:
    """The campaign as a markdown table."""
    head = (
        "| fault | exit | restarts | fell | sim s after | joint cmd max diff rad "
        "(jump ratio) | torque cmd max diff N m (jump ratio) | conflicts | bag until |"
    )
    lines = [head, "|" + "---|" * 9]
    for name, r in rows.items():
        if "error" in r:
            lines.append(f"| {name} | {r['error']} |" + " |" * 7)
            continue
        cells = []
        for topic in STREAMS:
            d = r[topic]
            ratio = "-" if d["jump_ratio"] is None else f"{d['jump_ratio']:.2f}"
            cells.append(f"{d['max_difference']:.3g} ({ratio})")
        after = max((r[t]["last_s"] or 0.0) for t in STREAMS) - r["fault_at_s"]
        conflicts = sum(r[t]["conflicting_repeats"] for t in STREAMS)
        until = "-" if r["readable_until_s"] is None else f"{r['readable_until_s']:.2f}"
        lines.append(
            f"| {name} @ {r['fault_at_s']:.3f} s | {r['exit_code']} | "
            f"{r['restarts']} | {r['fallen']} | {after:.2f} | {cells[0]} | {cells[1]} | "
            f"{conflicts} | {until} |"
        )
    return "\n".join(lines)


def restart_all_copy(graph_file: Path, target: Path) -> Path:
    """A copy of ``graph_file`` in which every node restarts on failure (``--restart-all``)."""
    data = yaml.safe_load(graph_file.read_text())
    for node in data["nodes"]:
        if str(node["executable"]).startswith("sim."):
            continue  # module doc: a restarted sim starts a new world at t = 0
        node.setdefault("restart", {"policy": "on-failure", "max_restarts": 3, "backoff_s": 0.5})
    target.write_text(yaml.safe_dump(data, sort_keys=False))
    return target


def _campaign(args: argparse.Namespace, out: Path, jobs: list[tuple[str, str]]) -> bool:
    """The reference and the faulted runs; each run's exit code and restarts in result.json."""
    print(f"=== reference: {args.graph}, {args.duration:g} s of sim time ===", flush=True)
    code, _bag, _text = _run(
        out, "reference", args.duration, (), args.graph, args.readiness_timeout
    )
    if code != 0:
        print(f"the reference run failed (exit {code}); logs in {out / 'run-reference'}")
        return False
    # Faults land in the walk and leave >= 2 s of sim time after them (readiness ~1 s).
    hi_s = max(WALK_FROM_S + 0.1, args.duration - 1.0)
    times = fault_times(args.seed, len(jobs), WALK_FROM_S, hi_s)
    for (kind, name), at_s in zip(jobs, times, strict=True):
        spec = f"{kind}:{name}@{at_s:g}"
        print(f"=== {spec} ===", flush=True)
        wall0 = time.monotonic()
        code, _bag, text = _run(
            out, f"{kind}-{name}", args.duration, (spec,), args.graph, args.readiness_timeout
        )
        result = {
            "spec": spec,
            "exit_code": code,
            "restarts": text.count(f"restarting {name} ("),
            "wall_s": time.monotonic() - wall0,
        }
        (out / f"run-{kind}-{name}" / "result.json").write_text(json.dumps(result, indent=2))
    return True


def assess_campaign(out: Path, jobs: list[tuple[str, str]]) -> dict[str, dict[str, Any]]:
    """Every faulted run of ``out`` against its reference (module doc)."""
    ref = {topic: command_stream(out / "reference", topic)[0] for topic in STREAMS}
    rows: dict[str, dict[str, Any]] = {}
    for kind, name in jobs:
        bag, run_dir = out / f"{kind}-{name}", out / f"run-{kind}-{name}"
        faults_file, result_file = bag / "faults.json", run_dir / "result.json"
        injected = json.loads(faults_file.read_text())["injected"] if faults_file.is_file() else []
        result = json.loads(result_file.read_text()) if result_file.is_file() else {}
        if not injected:
            rows[f"{kind} {name}"] = {"error": f"fault not injected ({result or 'no run'})"}
            continue
        row = assess(ref, bag, injected[0], result.get("exit_code"))
        row["restarts"], row["wall_s"] = result.get("restarts"), result.get("wall_s")
        rows[f"{kind} {name}"] = row
    return rows


def main(argv: list[str] | None = None) -> int:
    """Benchmark entry point; 1 if the slave fell in a faulted run or the reference failed."""
    p = argparse.ArgumentParser(prog="teleop bench faults", description=__doc__.split("\n\n")[0])
    p.add_argument("--graph", default=GRAPH, help=f"graph (default {GRAPH})")
    p.add_argument("--duration", type=float, default=8.0, help="sim s per run after readiness")
    p.add_argument(
        "--kind", action="append", choices=("kill", "freeze"), help="fault kinds (default: kill)"
    )
    p.add_argument("--node", action="append", help="processes to fault (default: every one)")
    p.add_argument("--seed", type=int, default=0, help="seed of the fault times")
    p.add_argument(
        "--restart-all",
        action="store_true",
        help="restart every node on failure (a copy of the graph; module doc)",
    )
    p.add_argument("--readiness-timeout", type=float, default=300.0)
    p.add_argument("--out", type=Path, default=None, help="output directory")
    p.add_argument(
        "--bags",
        type=Path,
        default=None,
        help="assess the runs of an earlier campaign in this directory, run nothing",
    )
    args = p.parse_args(argv)
    if args.duration < 4.0:
        p.error(f"--duration must be >= 4 s (the walk starts at 4 s), got {args.duration}")
    graph = load_graph(args.graph)
    names = args.node or [n.name for n in graph.nodes] + [RECORDER]
    jobs = [(kind, name) for kind in args.kind or ["kill"] for name in names]
    out = args.bags or args.out or REPO_ROOT / "runs" / f"faults-{time.strftime('%Y%m%d-%H%M%S')}"
    if args.bags is None:
        out.mkdir(parents=True, exist_ok=True)
        if args.restart_all:
            args.graph = str(restart_all_copy(graph.path, out / "graph.yaml"))
        if not _campaign(args, out, jobs):
            return 1
    rows = assess_campaign(out, jobs)
    print(format_table(rows))
    (out / "faults_bench.json").write_text(json.dumps(rows, indent=2, default=float))
    print(f"bags, logs and faults_bench.json: {out}")
    return int(any(bool(r.get("fallen")) for r in rows.values()))


if __name__ == "__main__":
    raise SystemExit(main())
