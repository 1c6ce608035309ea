"""``teleop demo``: the main job — run the bilateral system, record it, analyse it.

Default (``--graph bilateral_two_host``): the whole system of the thesis on
two emulated hosts joined by the ``nominal`` link (``--link`` picks another
profile): TABLIS with its virtual operator walking forward drives the
humanoid; recorded under ``runs/demo-<time>/``, then ``teleop analyze``
writes ``metrics.json``, the figures and ``report.html`` beside the bag and
the report's path is printed. Exit 1 if the robot fell.

Other graphs (``--graph``):

* ``delay_probe``: the delay-prober graph once per link profile (nominal,
  loaded, interference by default): the delay table next to the thesis'
  values and a delay-over-time figure like thesis Fig 5.4-5.6;
* ``unilateral``: operator tracker -> balance assist -> IK/smoother ->
  stabilizer -> humanoid sim on an operator scenario (``--scenario``,
  default ``walk_forward``, thesis Fig 3.17), with the lag table and report.

``--foxglove [PORT]`` adds the live view (``teleop run --foxglove``) to the
run; the two-host graphs refuse it (see ``orchestrator/live_view.py``).

``--scenario`` on a bilateral graph drives the virtual operator on TABLIS
with that operator scenario (tablis_sim ``intent: scenario``).
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from tablis_teleop.analysis.delay import THESIS_REFERENCE, load_delay_samples, plot_delay_over_time
from tablis_teleop.core.network.profiles import LinkModel, load_profile
from tablis_teleop.orchestrator.graph import CONFIG_DIR, REPO_ROOT
from tablis_teleop.orchestrator.run import RunOptions, execute, make_plan

DEFAULT_LINKS = ("nominal", "loaded", "interference")
DEFAULT_GRAPH = "bilateral_two_host"
DELAY_GRAPH = "delay_probe"
UNILATERAL_SCENARIO = "walk_forward"
BILATERAL_GRAPHS = ("bilateral_two_host", "bilateral_local")
BILATERAL_DURATION_S = 20.0  # sim s: countdown + blend, then ~3 steps of the walking operator


WALK_START_S = 9.0  # sim s: the virtual operator's first step in the bilateral demo


def seed_with_stall(profile_name: str, begin_s: float, end_s: float, min_ms: float = 100.0) -> int:
    """Smallest link seed whose profile schedules a stall >= ``min_ms`` in [begin_s, end_s).

    Interference stalls are rare (thesis: sporadic), so a short run sees one
    only if the seeded schedule puts it there. Times are the link's: sim
    seconds of the run for a link in sim time (the bilateral graphs), wall
    seconds since the graph became ready for a realtime graph (the run arms
    the emulator's schedule then). Seed 0 when the
    profile has no stalls.
    """
    profile = load_profile(CONFIG_DIR / "netem" / f"{profile_name}.yaml")
    if not profile.spikes.active:
        return 0
    for seed in range(10_000):
        stalls = LinkModel(profile, seed).stalls_between(begin_s, end_s)
        if any((b - a) * 1e3 >= min_ms for a, b in stalls):
            return seed
    return 0


def delay_demo_seed(profile_name: str, duration_s: float) -> int:
    """The link seed of a delay-prober demo run: a stall inside its ``duration_s``.

    The run arms the link's schedule at readiness, so stall times count from
    there; the stall is kept clear of the run's first and last seconds.
    """
    return seed_with_stall(profile_name, min(2.0, duration_s / 4), max(1.0, duration_s - 2.0))


def scheduled_stalls(profile_name: str, seed: int, end_s: float) -> list[tuple[float, float]]:
    """(start s, length ms) of the stalls the emulator will inject in [0, end_s)."""
    profile = load_profile(CONFIG_DIR / "netem" / f"{profile_name}.yaml")
    return [(a, (b - a) * 1e3) for a, b in LinkModel(profile, seed).stalls_between(0.0, end_s)]


def run_demo(links: list[str] | None = None, duration_s: float | None = None,
             graph: str | None = None, scenario: str | None = None,
             out_dir: Path | None = None, foxglove_port: int | None = None) -> int:  # fmt: skip
    """Run the demo (see module docstring); returns the exit code."""
    graph = graph or DEFAULT_GRAPH
    if foxglove_port is not None:
        from tablis_teleop.orchestrator.graph import load_graph
        from tablis_teleop.orchestrator.live_view import live_view_spec

        live_view_spec(load_graph(graph), foxglove_port)  # refuses two-host graphs (exit 2)
    if graph not in (*BILATERAL_GRAPHS, DELAY_GRAPH, "unilateral"):
        print(f"teleop demo: no demo for graph {graph!r} "
              f"(choose {', '.join((*BILATERAL_GRAPHS, DELAY_GRAPH, 'unilateral'))})")  # fmt: skip
        return 2
    if graph in ("bilateral_two_host", DELAY_GRAPH) and os.geteuid() != 0:
        print("teleop demo: the two emulated hosts are network namespaces, which need root "
              "(CAP_NET_ADMIN). Run as root, or the one-host version: "
              "./bringup_scripts/teleop demo --graph bilateral_local")  # fmt: skip
        return 2
    out_dir = out_dir or REPO_ROOT / "runs" / f"demo-{time.strftime('%Y%m%d-%H%M%S')}"
    if graph == DELAY_GRAPH:
        code = _delay_part(links, 15.0 if duration_s is None else duration_s, out_dir)
    elif graph == "unilateral":
        code = _unilateral_part(out_dir, duration_s, scenario or UNILATERAL_SCENARIO,
                                foxglove_port)  # fmt: skip
    else:
        link = (links or ["nominal"])[0]
        code = _bilateral_part(graph, link, duration_s or BILATERAL_DURATION_S, scenario, out_dir,
                               foxglove_port)  # fmt: skip
    print(f"\nbags and logs: {out_dir}")
    return code


def _bilateral_part(graph: str, link: str, duration_s: float, scenario: str | None,
                    out_dir: Path, foxglove_port: int | None = None) -> int:  # fmt: skip
    """The bilateral graph: run, record, analyse, print the report's path."""
    sets: tuple[str, ...] = ()
    if scenario:
        sets = ("tablis_sim.intent=scenario", f"tablis_sim.scenario={scenario}")
    where = f"link {link!r}" if graph == "bilateral_two_host" else "one host"
    print(f"\n=== {graph}, {where}, operator {scenario or 'walk_forward'}, "
          f"{duration_s:g} s of sim time (lockstep per host) ===")  # fmt: skip
    bag = out_dir / f"bag-{graph}"
    # The link is in sim time: put a stall inside the walk (the operator walks from 9 s).
    seed = 0
    if graph == "bilateral_two_host":
        seed = seed_with_stall(link, WALK_START_S, max(WALK_START_S, duration_s - 1.0))
    options = RunOptions(graph=graph, link=link if graph == "bilateral_two_host" else None,
                         duration_s=duration_s, record=bag, sets=sets,
                         run_dir=out_dir / f"run-{graph}", seed=seed,
                         readiness_timeout_s=180.0, foxglove_port=foxglove_port)  # fmt: skip
    code = _execute(options)
    if code != 0:
        print(f"teleop demo: the {graph} run failed (exit {code}); logs in {out_dir}")
        return code
    return _analyse(bag)


def _execute(options: RunOptions) -> int:
    """Plan and run ``options``, saying where the live view is (``--foxglove``)."""
    from tablis_teleop.orchestrator.live_view import announce

    plan = make_plan(options)
    announce(plan.nodes)
    return execute(plan)


def _analyse(bag: Path) -> int:
    """``teleop analyze`` of ``bag``: print the headline numbers and the report path."""
    import json

    from tablis_teleop.analysis.report import analyze

    result = analyze(bag)
    metrics = json.loads(result.metrics.read_text())
    for warning in result.warnings:
        print(f"teleop demo: warning: {warning}")
    skipped = [f"{f.spec.name} ({f.skipped})" for f in result.figures if f.skipped]
    if skipped:
        print("figures skipped: " + "; ".join(skipped))
    fallen = bool(metrics.get("falls", {}).get("fallen"))
    print(f"fall: {'YES' if fallen else 'no'}")
    print(f"metrics: {result.metrics}")
    print(f"report: {result.report}")
    return 1 if fallen else 0


def _unilateral_part(out_dir: Path, duration_s: float | None, scenario: str,
                     foxglove_port: int | None = None) -> int:  # fmt: skip
    from tablis_teleop.analysis.recording import run_robot
    from tablis_teleop.analysis.unilateral import unilateral_metrics
    from tablis_teleop.benchmarks.unilateral import format_table
    from tablis_teleop.core.kinematics.robot_model import load_robot
    from tablis_teleop.orchestrator.graph import load_yaml

    if duration_s is None:
        duration_s = float(load_yaml(CONFIG_DIR / "scenarios" / f"{scenario}.yaml")["duration_s"])
    print(
        f"\n=== unilateral graph, scenario {scenario!r}, {duration_s:g} s of sim time "
        "(lockstep) ==="
    )
    bag = out_dir / f"bag-unilateral-{scenario}"
    options = RunOptions(graph="unilateral", scenario=scenario, duration_s=duration_s, record=bag,
                         run_dir=out_dir / "run-unilateral",
                         foxglove_port=foxglove_port)  # fmt: skip
    code = _execute(options)
    if code != 0:
        print(f"teleop demo: the unilateral run failed (exit {code}); logs in {out_dir}")
        return code
    metrics = unilateral_metrics(bag, load_robot(run_robot(bag)))
    print(format_table({scenario: metrics}))
    return max(_analyse(bag), 1 if metrics.get("fall", {}).get("fallen") else 0)


def _delay_part(links: list[str] | None, duration_s: float, out_dir: Path) -> int:
    """The delay-prober graph under each link profile, with its table and figure."""
    links = list(links or DEFAULT_LINKS)
    graph = DELAY_GRAPH
    results = {}
    for link in links:
        print(f"\n=== {graph} under link profile {link!r} for {duration_s:g} s ===")
        bag = out_dir / f"bag-{link}"
        seed = delay_demo_seed(link, duration_s)
        stalls = scheduled_stalls(link, seed, duration_s)
        if stalls:
            print(f"link seed {seed}: the emulator injects stalls at "
                  + ", ".join(f"{t:.1f} s ({ms:.0f} ms)" for t, ms in stalls))  # fmt: skip
        options = RunOptions(graph=graph, link=link, duration_s=duration_s,
                             record=bag, run_dir=out_dir / f"run-{link}", seed=seed)  # fmt: skip
        plan = make_plan(options)
        code = execute(plan)
        if code != 0:
            print(
                f"teleop demo: the run under {link!r} failed (exit {code}); logs in {plan.run_dir}"
            )
            return code
        results[link] = load_delay_samples(bag)
    figure = plot_delay_over_time(results, out_dir / "delay_over_time.png")
    print(format_table(results))
    print(f"\nfigure: {figure}")
    return 0


def format_table(results: dict) -> str:
    """The delay table printed by the demo."""
    header = (f"{'profile':13s} {'segment':8s} {'probes':>7s} {'mean ms':>8s} {'p50 ms':>8s} "
              f"{'p99 ms':>8s} {'max ms':>8s} {'loss %':>7s}  thesis")  # fmt: skip
    lines = ["", "Round-trip delay per segment (boundary -> control process -> boundary)",
             header, "-" * len(header)]  # fmt: skip
    for profile, segments in results.items():
        for segment, samples in segments.items():
            s = samples.summary()
            ref = THESIS_REFERENCE.get((profile, segment), "")
            lines.append(
                f"{profile:13s} {segment:8s} {s['count']:7d} {s['mean_ms']:8.2f} "
                f"{s['p50_ms']:8.2f} "
                f"{s['p99_ms']:8.2f} {s['max_ms']:8.2f} {100 * s['loss']:7.2f}  {ref}"
            )
    return "\n".join(lines)
