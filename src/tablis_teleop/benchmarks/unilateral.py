"""Unilateral scenario sweep: every operator scenario through the node graph, with metrics.

    ./bringup_scripts/teleop bench unilateral [--scenario NAME ...] [--out DIR]

Runs ``config/graphs/unilateral.yaml`` (lockstep, one process per node) once
per scenario for the scenario's own ``duration_s`` of sim time, records each
run, and prints per scenario: fall, COM lag input -> modified (thesis ≈ 0.6
s) and input -> robot, hand lag and RMS error, foot-height lag, the kick's
reached foot height, the peak hand speed, and the end-to-end latency of the
chain. ``metrics.json`` per scenario lands beside its bag.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from tablis_teleop.analysis.recording import run_robot
from tablis_teleop.analysis.unilateral import unilateral_metrics
from tablis_teleop.core.kinematics.robot_model import load_robot
from tablis_teleop.orchestrator.graph import CONFIG_DIR, REPO_ROOT, load_yaml
from tablis_teleop.orchestrator.run import RunOptions, execute, make_plan

SCENARIOS = ("standing_idle", "walk_forward", "spiral_com_step", "tennis_swing", "high_kick",
             "reach_and_lift", "step_in_place_rising")  # fmt: skip


def _lag(m: dict, key: str) -> str:
    entry = m.get(key, {})
    return f"{entry['lag_s']:.2f}" if "lag_s" in entry else "-"


def _row(name: str, m: dict) -> str:
    fall = m.get("fall", {})
    fell = "FALL" if fall.get("fallen") else "no"
    hand_lag = max(m.get(h, {}).get("lag_s", 0.0) for h in ("left_hand", "right_hand"))
    hand_rms = max(m.get(h, {}).get("rms_error_m", 0.0) for h in ("left_hand", "right_hand"))
    speed = max(m.get(h, {}).get("peak_speed_mps", 0.0) for h in ("left_hand", "right_hand"))
    feet = ("left_foot_height", "right_foot_height")
    foot = max(m.get(f, {}).get("max_reached_m", 0.0) for f in feet)
    e2e = next(iter(v for k, v in m.get("latency", {}).get("end_to_end", {}).items()
                    if k.startswith("operator_tracker")), {})  # fmt: skip
    return (f"{name:22s} {fell:5s} {_lag(m, 'com_input_to_modified'):>8s} "
            f"{_lag(m, 'com_input_to_actual'):>8s} {hand_lag:8.2f} {1000 * hand_rms:8.1f} "
            f"{_lag(m, 'right_foot_height'):>8s} {foot:8.3f} {speed:8.2f} "
            f"{e2e.get('p50_ms', 0.0):7.1f}/{e2e.get('p99_ms', 0.0):.1f}")  # fmt: skip


def format_table(results: dict[str, dict]) -> str:
    """The per-scenario table (lags in s, hand error in mm, foot lift in m, speed in m/s)."""
    columns = ("COM lag", "COM→rob", "hand lag", "hand mm", "foot lag", "foot z", "hand v")
    header = f"{'scenario':22s} {'fall':5s} " + " ".join(f"{c:>8s}" for c in columns)
    header += " e2e ms p50/p99"
    lines = ["", header, *(_row(name, m) for name, m in results.items())]
    lines.append("(lags by cross-correlation; COM lag = operator COM -> assisted COM, "
                 "thesis ≈ 0.6 s;"
                 " foot z = highest slave foot lift; hand v = peak hand speed)")  # fmt: skip
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Benchmark entry point (see module docstring)."""
    p = argparse.ArgumentParser(
        prog="teleop bench unilateral", description=__doc__.split("\n\n")[0]
    )
    p.add_argument("--scenario", action="append", help="scenario(s) to run (default: all)")
    p.add_argument("--out", type=Path, default=None, help="output directory")
    args = p.parse_args(argv)
    out = args.out or REPO_ROOT / "runs" / f"unilateral-{time.strftime('%Y%m%d-%H%M%S')}"
    results: list[tuple[str, dict]] = []
    code = 0
    for name in args.scenario or SCENARIOS:
        duration_s = float(load_yaml(CONFIG_DIR / "scenarios" / f"{name}.yaml")["duration_s"])
        bag = out / name
        print(f"=== {name}: {duration_s:g} s of sim time ===", flush=True)
        options = RunOptions(graph="unilateral", scenario=name, duration_s=duration_s, record=bag,
                             run_dir=out / f"run-{name}")  # fmt: skip
        run_code = execute(make_plan(options))
        if run_code != 0:
            print(f"{name}: the run failed (exit {run_code}); logs in {out / f'run-{name}'}")
            code = 1
            continue
        metrics = unilateral_metrics(bag, load_robot(run_robot(bag)))
        (bag / "metrics.json").write_text(json.dumps(metrics, indent=2, default=float))
        results.append((name, metrics))
        code |= int(metrics.get("fall", {}).get("fallen", False))
    print(format_table(dict(results)))
    print(f"bags and metrics: {out}")
    return code


if __name__ == "__main__":
    raise SystemExit(main())
