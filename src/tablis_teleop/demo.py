"""``teleop demo``: the main job — the largest graphs that exist, with their results.

1. ``config/graphs/delay_probe.yaml`` on two emulated hosts, once per link
   profile (nominal, loaded, interference by default): the measured delay
   table next to the thesis' values and a delay-over-time figure like thesis
   Fig 5.4-5.6.
2. ``config/graphs/unilateral.yaml`` (operator tracker -> balance assist ->
   IK/smoother -> stabilizer -> humanoid sim, lockstep) on the
   ``walk_forward`` scenario (thesis Fig 3.17): fall, tracking lags against
   the thesis' 0.6 s COM lag, per-hop latency.

Every run is recorded under ``runs/demo-<time>/``. ``--graph`` runs only one
of the two. When the bilateral system lands, it becomes the demo (README).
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
DEFAULT_GRAPH = "delay_probe"
UNILATERAL_SCENARIO = "walk_forward"


def seed_with_stall(profile_name: str, begin_s: float, end_s: float, min_ms: float = 100.0) -> int:
    """Smallest link seed whose profile schedules a stall >= ``min_ms`` in [begin_s, end_s).

    Interference stalls are rare (thesis: sporadic), so a short run sees one
    only if the seeded schedule puts it there; times are seconds since the
    link emulator started. Seed 0 when the profile has no stalls.
    """
    profile = load_profile(CONFIG_DIR / "netem" / f"{profile_name}.yaml")
    if not profile.spikes.active:
        return 0
    for seed in range(10_000):
        stalls = LinkModel(profile, seed).stalls_between(begin_s, end_s)
        if any((b - a) * 1e3 >= min_ms for a, b in stalls):
            return seed
    return 0


def scheduled_stalls(profile_name: str, seed: int, end_s: float) -> list[tuple[float, float]]:
    """(start s, length ms) of the stalls the emulator will inject in [0, end_s)."""
    profile = load_profile(CONFIG_DIR / "netem" / f"{profile_name}.yaml")
    return [(a, (b - a) * 1e3) for a, b in LinkModel(profile, seed).stalls_between(0.0, end_s)]


def run_demo(links: list[str] | None = None, duration_s: float | None = None,
             graph: str | None = None) -> int:  # fmt: skip
    """Run the demo (see module docstring); returns the exit code."""
    if os.geteuid() != 0:
        print("teleop demo: the two emulated hosts are network namespaces, which need root "
              "(CAP_NET_ADMIN). Run as root, or try the one-host graph: "
              "./bringup_scripts/teleop run --graph delay_probe_local --duration 10")  # fmt: skip
        return 2
    out_dir = REPO_ROOT / "runs" / f"demo-{time.strftime('%Y%m%d-%H%M%S')}"
    code = 0
    if graph in (None, DEFAULT_GRAPH):
        code = _delay_part(links, 15.0 if duration_s is None else duration_s, out_dir)
    if code == 0 and graph in (None, "unilateral"):
        code = _unilateral_part(out_dir, duration_s)
    print(f"\nbags and logs: {out_dir}")
    return code


def _unilateral_part(out_dir: Path, duration_s: float | None) -> int:
    from tablis_teleop.analysis.unilateral import unilateral_metrics
    from tablis_teleop.benchmarks.unilateral import format_table
    from tablis_teleop.core.kinematics.robot_model import load_robot
    from tablis_teleop.orchestrator.graph import load_yaml

    scenario = UNILATERAL_SCENARIO
    if duration_s is None:
        duration_s = float(load_yaml(CONFIG_DIR / "scenarios" / f"{scenario}.yaml")["duration_s"])
    print(
        f"\n=== unilateral graph, scenario {scenario!r}, {duration_s:g} s of sim time "
        "(lockstep) ==="
    )
    bag = out_dir / f"bag-unilateral-{scenario}"
    options = RunOptions(graph="unilateral", scenario=scenario, duration_s=duration_s, record=bag,
                         run_dir=out_dir / "run-unilateral")  # fmt: skip
    code = execute(make_plan(options))
    if code != 0:
        print(f"teleop demo: the unilateral run failed (exit {code}); logs in {out_dir}")
        return code
    metrics = unilateral_metrics(bag, load_robot("talos"))
    print(format_table({scenario: metrics}))
    return 1 if metrics.get("fall", {}).get("fallen") else 0


def _delay_part(links: list[str] | None, duration_s: float, out_dir: Path) -> int:
    """The delay-prober graph under each link profile, with its table and figure."""
    links = list(links or DEFAULT_LINKS)
    graph = DEFAULT_GRAPH
    results = {}
    for link in links:
        print(
            f"\n=== {graph or DEFAULT_GRAPH} under link profile {link!r} for {duration_s:g} s ==="
        )
        bag = out_dir / f"bag-{link}"
        # Hosts are ready ~4-8 s after the emulator starts: put a stall in the run.
        seed = seed_with_stall(link, 10.0, 6.0 + duration_s)
        stalls = scheduled_stalls(link, seed, 10.0 + duration_s)
        if stalls:
            print(f"link seed {seed}: the emulator injects stalls at "
                  + ", ".join(f"{t:.1f} s ({ms:.0f} ms)" for t, ms in stalls))  # fmt: skip
        options = RunOptions(graph=graph or DEFAULT_GRAPH, link=link, duration_s=duration_s,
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
