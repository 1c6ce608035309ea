"""Where a graph's time goes: RTF, lockstep counters, CPU per process per sim second.

    ./bringup_scripts/teleop bench timing [--graph unilateral] [--duration 5]
        [--scenario walk_forward] [--link PROFILE] [--seed N] [--set NODE.KEY=VALUE ...]
        [--checkout DIR] [--foxglove PORT [--viewer]]

Runs ``teleop run`` as a user would (a subprocess, every node its own
process) and samples ``/proc`` of its process tree every 0.5 s. Prints:

* the humanoid sim's summary: sim seconds, wall seconds, real-time factor
  (sim / wall, from the sim's first step), its stale-command and overrun
  counters (0 in every lockstep run);
* per process (node name): CPU seconds up to "graph ready" (start-up:
  imports, models, discovery, and the sim steps taken before the last node
  was up), CPU seconds during the run phase (from "graph ready" to the end)
  and CPU milliseconds per sim second; their sum is the machine's cost of
  one second of robot time;
* the wall time to graph readiness (process start, imports, discovery);
* with ``--record BAG`` and a link profile: the link delay asked (the
  profile's one-way delay each way) against what the loops saw in sim time:
  the tracker's ``master_sample_age_s`` and the master's ``feedback_age_s``
  (medians).

``--foxglove PORT`` runs the graph with its live view; ``--viewer`` also
connects a headless Foxglove client that subscribes to every channel
(:mod:`~tablis_teleop.benchmarks.foxglove_viewer`) and prints what it
received: the live view's cost with somebody watching (without a client
it sends nothing).

``--one-process`` (graph unilateral only) then runs the same chain in one
process (:mod:`~tablis_teleop.benchmarks.one_process`: the nodes' stages in
their per-cycle order, same scenario and duration, same checkout) and prints
the graph's RTF over the one-process loop's: the node graph's overhead,
measured side by side in one sitting.

``--checkout DIR`` runs another checkout of this project (a git worktree of
an older commit, say) with this set-up's environment, for before/after
numbers from one machine in one sitting.

CPU is utime + stime of all threads (DDS threads included). On a shared
machine the RTF is the load's as much as the code's; the CPU per sim second
is the steadier number. Run one benchmark at a time.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import time
from pathlib import Path

from tablis_teleop.benchmarks.foxglove_viewer import HeadlessViewer, format_stats
from tablis_teleop.orchestrator.graph import REPO_ROOT
from tablis_teleop.topics import MASTER_HAPTIC_STATE, OPERATOR_STATUS

TELEOP = REPO_ROOT / "bringup_scripts" / "teleop"
CLK_TCK = os.sysconf("SC_CLK_TCK")
SUMMARY = re.compile(
    r"summary: sim (?P<sim>[\d.]+) s in (?P<wall>[\d.]+) s wall \(RTF (?P<rtf>[\d.]+)\), "
    r"(?P<steps>\d+) steps, (?P<stale>\d+) stale commands, (?P<overruns>\d+) overruns"
)
NODE = re.compile(r"__node:=(\S+)")
LIVE_VIEW_URL = re.compile(r"live view: (ws://\S+)")


def _name(cmdline: str) -> str:
    """The node name (``__node:=``), else the module run with ``-m``, else the program."""
    node = NODE.search(cmdline)
    if node:
        return node.group(1)
    parts = cmdline.split()
    if "-m" in parts[:-1]:
        return parts[parts.index("-m") + 1]
    return Path(parts[0]).name if parts else "?"


def _tree_cpu(root: int) -> dict[int, tuple[str, float]]:
    """{pid: (name, cpu seconds)} of ``root`` and its descendants."""
    parents: dict[int, int] = {}
    stats: dict[int, tuple[str, float]] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        fields = stat[stat.rfind(")") + 2 :].split()
        pid = int(entry.name)
        parents[pid] = int(fields[1])
        stats[pid] = (_name(cmdline), (int(fields[11]) + int(fields[12])) / CLK_TCK)
    tree, frontier = {root}, [root]
    while frontier:
        parent = frontier.pop()
        for pid, ppid in parents.items():
            if ppid == parent and pid not in tree:
                tree.add(pid)
                frontier.append(pid)
    return {pid: stats[pid] for pid in tree if pid in stats}


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``teleop bench timing``."""
    ap = argparse.ArgumentParser(prog="teleop bench timing", description=__doc__.split("\n")[0])
    ap.add_argument("--graph", default="unilateral")
    ap.add_argument("--duration", type=float, default=5.0, help="sim seconds (default 5)")
    ap.add_argument("--scenario", default=None)
    ap.add_argument("--link", default=None)
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--set", action="append", default=[], metavar="NODE.KEY=VALUE")
    ap.add_argument("--checkout", type=Path, default=None, help="run this checkout's code")
    ap.add_argument(
        "--foxglove",
        type=int,
        default=None,
        metavar="PORT",
        help="with the live view (teleop run --foxglove PORT; 0 = a free port)",
    )
    ap.add_argument(
        "--viewer",
        action="store_true",
        help="with --foxglove: connect a headless viewer subscribed to every channel",
    )
    ap.add_argument(
        "--record",
        type=Path,
        default=None,
        metavar="BAG",
        help="record the run (then also print the link delay seen in sim time)",
    )
    ap.add_argument(
        "--one-process",
        action="store_true",
        help="graph unilateral: then time the same chain in one process and print the RTF ratio",
    )
    args = ap.parse_args(argv)
    if args.one_process and args.graph != "unilateral":
        print(f"timing: --one-process: only the unilateral chain has a one-process loop "
              f"(graph {args.graph!r})", file=sys.stderr)  # fmt: skip
        return 2
    if args.viewer and args.foxglove is None:
        print("timing: --viewer needs --foxglove PORT (the live view it watches)", file=sys.stderr)
        return 2
    cmd = [str(TELEOP), "run", "--graph", args.graph, "--duration", f"{args.duration:g}"]
    for flag, value in (
        ("--scenario", args.scenario),
        ("--link", args.link),
        ("--seed", args.seed),
        ("--foxglove", args.foxglove),
    ):
        if value is not None:
            cmd += [flag, str(value)]
    for item in args.set:
        cmd += ["--set", item]
    if args.record is not None:
        cmd += ["--record", str(args.record)]
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    cwd = None
    if args.checkout is not None:
        root = args.checkout.resolve()
        if not (root / "src" / "tablis_teleop").is_dir():
            print(f"timing: --checkout {root}: no src/tablis_teleop there", file=sys.stderr)
            return 2
        env["PYTHONPATH"] = os.pathsep.join([str(root / "src"), str(root)])
        cwd = root  # ``python -m`` puts the working directory first on sys.path
    started = time.monotonic()
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
        stdin=subprocess.DEVNULL,
        cwd=cwd,
        bufsize=1,
    )
    lines: list[str] = []
    at_ready: dict[int, tuple[str, float]] | None = None
    ready_s = None
    last: dict[int, tuple[str, float]] = {}
    viewer = None
    os.set_blocking(proc.stdout.fileno(), False)
    while proc.poll() is None:
        for line in iter(proc.stdout.readline, ""):
            lines.append(line)
            if at_ready is None and " ready in " in line:
                ready_s = time.monotonic() - started
                at_ready = _tree_cpu(proc.pid)
            url = LIVE_VIEW_URL.search(line) if args.viewer and viewer is None else None
            if url is not None:
                viewer = HeadlessViewer(url.group(1))
        sample = _tree_cpu(proc.pid)
        for pid, (name, cpu_s) in sample.items():
            known = last.get(pid, (name, 0.0))[0]
            last[pid] = (known if name == "?" else name, cpu_s)  # an exited one has no cmdline
        time.sleep(0.5)
    lines += proc.stdout.read().splitlines(keepends=True)
    output = "".join(lines)
    summary = SUMMARY.search(output)
    if proc.returncode != 0 or summary is None or at_ready is None:
        print(output[-4000:], file=sys.stderr)
        print(f"timing: the run failed (exit {proc.returncode})", file=sys.stderr)
        return 1
    sim_s = float(summary["sim"])
    print(
        f"graph {args.graph}, {sim_s:.2f} s sim in {float(summary['wall']):.1f} s wall "
        f"(RTF {float(summary['rtf']):.3f}), ready after {ready_s:.1f} s; "
        f"{summary['steps']} steps, {summary['stale']} stale commands, "
        f"{summary['overruns']} overruns"
    )
    rows = []
    for pid, (name, cpu_s) in last.items():
        start_s = at_ready.get(pid, (name, 0.0))[1]
        rows.append((cpu_s - start_s, start_s, name))
    rows.sort(reverse=True)
    total = sum(r[0] for r in rows)
    total_start = sum(r[1] for r in rows)
    print(f"{'process':28s} {'CPU s (start)':>13s} {'CPU s (run)':>12s} {'CPU ms / sim s':>15s}")
    for run_s, start_s, name in rows:
        print(f"{name:28s} {start_s:13.2f} {run_s:12.2f} {1000.0 * run_s / sim_s:15.0f}")
    print(f"{'total':28s} {total_start:13.2f} {total:12.2f} {1000.0 * total / sim_s:15.0f}")
    if args.record is not None:
        _print_link_delay(args.record)
    if args.one_process:
        return _compare_one_process(args, float(summary["rtf"]), env, cwd)
    if args.viewer:
        return _report_viewer(viewer)
    return 0


def _compare_one_process(args: argparse.Namespace, graph_rtf: float, env: dict[str, str],
                         cwd: Path | None) -> int:  # fmt: skip
    """Run the one-process loop on the graph's scenario and duration; print both RTFs."""
    from tablis_teleop.benchmarks.one_process import RESULT_PREFIX

    scenario = args.scenario or _graph_scenario(args.graph)
    cmd = [sys.executable, "-m", "tablis_teleop.benchmarks.one_process",
           "--scenario", scenario, "--duration", f"{args.duration:g}"]  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=cwd, check=False)
    line = next((x for x in done.stdout.splitlines() if x.startswith(RESULT_PREFIX)), None)
    rtf = re.search(r"\(RTF ([\d.]+)\)", line or "")
    if done.returncode != 0 or rtf is None:
        print(done.stdout[-2000:] + done.stderr[-2000:], file=sys.stderr)
        print(f"timing: the one-process loop failed (exit {done.returncode})", file=sys.stderr)
        return 1
    print(line)
    print(f"graph RTF / one-process RTF: {graph_rtf / float(rtf.group(1)):.2f} (goal >= 0.5)")
    return 0


def _graph_scenario(graph: str) -> str:
    """The operator_tracker's scenario in ``graph`` (what its run drives without --scenario)."""
    from tablis_teleop.orchestrator.graph import load_graph

    for node in load_graph(graph).nodes:
        if node.name == "operator_tracker" and node.params.get("source") == "scenario":
            return str(node.params["scenario"])
    raise SystemExit(f"timing: graph {graph}: no operator_tracker with a scenario")


def _report_viewer(viewer: HeadlessViewer | None) -> int:
    """Print what the headless viewer received; 1 when it saw nothing (no measurement)."""
    if viewer is None:
        print("timing: --viewer: the run printed no live view URL", file=sys.stderr)
        return 1
    stats = viewer.close()
    for line in format_stats(stats):
        print(line)
    if viewer.error is not None or stats.messages == 0:
        print(f"timing: --viewer received nothing ({viewer.error!r})", file=sys.stderr)
        return 1
    return 0


def _print_link_delay(bag: Path) -> None:
    """Asked (profile) vs achieved (sim-time ages in the bag) link delay."""
    import numpy as np
    import yaml

    from tablis_teleop.analysis.bags import read_topics
    from tablis_teleop.analysis.delay import DELAY_TOPICS, delay_samples

    link = (yaml.safe_load((bag / "run.yaml").read_text()) or {}).get("link") or {}
    profile = link.get("parameters") or {}
    if not profile:
        print("link: none in this graph")
        return
    delay = profile.get("delay_ms", {})
    tracker, feedback, probes = [], [], []
    topics = (OPERATOR_STATUS, MASTER_HAPTIC_STATE, *DELAY_TOPICS)
    for _h, topic, _t, msg in read_topics(bag, topics):
        if topic in DELAY_TOPICS:
            probes.append((topic, msg))
            continue
        if topic == MASTER_HAPTIC_STATE:
            feedback.append(msg.feedback_age_s)
            continue
        for status in msg.status:
            for kv in status.values:
                if kv.key == "master_sample_age_s":
                    tracker.append(float(kv.value))

    def median_ms(values: list[float]) -> str:
        finite = np.asarray(values, dtype=float)
        finite = finite[np.isfinite(finite)]
        return f"{1000.0 * np.median(finite):.1f} ms" if finite.size else "-"

    print(
        f"link {profile.get('name')} (time {link.get('time', '?')}): asked one way "
        f"{delay.get('forward', 0):g} ms forward / {delay.get('reverse', 0):g} ms reverse; "
        f"sim-time median: tracker master_sample_age_s {median_ms(tracker)}, "
        f"master feedback_age_s {median_ms(feedback)}"
    )
    for clock in ("sim", "wall"):
        for segment, samples in delay_samples(probes, clock).items():
            got = samples.summary()
            print(
                f"delay prober {segment} segment, {clock} time: round trip median "
                f"{got['p50_ms']:.1f} ms, p99 {got['p99_ms']:.1f} ms, max {got['max_ms']:.1f} ms "
                f"({got['count']} probes, loss {100 * got['loss']:.1f} %)"
            )


if __name__ == "__main__":
    raise SystemExit(main())
