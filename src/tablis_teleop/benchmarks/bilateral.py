"""Bilateral walk per link profile: falls, link delay, master -> slave lags (thesis ch. 6).

    ./bringup_scripts/teleop bench bilateral [--link NAME ...] [--duration S] [--out DIR]

Runs ``config/graphs/bilateral_two_host.yaml`` (two emulated hosts, needs
root) once per link profile (default ``nominal``, ``loaded``,
``interference``, ``delay_150ms``) for ``--duration`` s of sim time (default 20), records
both hosts, analyses each bag with :mod:`tablis_teleop.analysis` (the
``metrics.json`` of ``teleop analyze`` lands in ``BAG/analysis``) and prints
one table:

* fall (slave ground truth);
* delay-prober round trips per segment (master: local; slave: across the
  link twice), mean / p99 / max ms of sim time (the link is applied in sim
  time; the wall-clock round trips are in ``bilateral_bench.json``);
* lag of the slave's foot height and hands behind the master's (thesis: foot
  height ≈ 2 s, hands 0.2–0.3 s), by cross-correlation of the master's
  world-frame end effectors (/master/state) with the slave's FK;
* the slave feet's forward advance (m);
* the sim-time age of the master sample used by the operator tracker
  (/operator/status ``master_sample_age_s``) and of the slave feedback used by
  the master's controller (/master/haptic_state ``feedback_age_s``), median /
  max ms over the second half of the run;
* wall time of the run (not a sim-time quantity: depends on the machine).

Interference stalls are rare (one per 20 s of link time on average), so the
``interference`` run uses the smallest link seed whose stall schedule puts a
stall of at least 100 ms inside the walk (:func:`tablis_teleop.demo.seed_with_stall`;
link time is the run's sim time). Lags, delays and ages are in sim time.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from tablis_teleop.analysis.bags import read_topics
from tablis_teleop.analysis.metrics import attach_motion, compute_metrics, to_json
from tablis_teleop.analysis.recording import Recording, load_recording
from tablis_teleop.analysis.signals import compare
from tablis_teleop.core.kinematics.robot_model import load_robot
from tablis_teleop.demo import scheduled_stalls, seed_with_stall
from tablis_teleop.orchestrator.graph import REPO_ROOT
from tablis_teleop.orchestrator.run import RunOptions, execute, make_plan
from tablis_teleop.topics import MASTER_HAPTIC_STATE, MASTER_STATE, OPERATOR_STATUS

GRAPH = "bilateral_two_host"
LINKS = ("nominal", "loaded", "interference", "delay_150ms")
# As in tests/system/test_bilateral.py: a short countdown, the master walks from 4 s.
SETS = ("operator_tracker.tracker.countdown_s=1.5", "tablis_sim.intent_start_s=4.0")
WALK_START_S = 4.0  # sim s: the virtual operator's first step (SETS)


def _lag_s(rec: Recording, effector: str, axes: slice) -> float | None:
    """Lag of the slave's ``effector`` behind the master's (s), None if not measurable."""
    if rec.motion is None or not rec.has(MASTER_STATE, 4):
        return None
    t_m, x_m = rec.col(MASTER_STATE, "t_s"), rec.col(MASTER_STATE, effector)[:, axes]
    c = compare(t_m, x_m, rec.motion.t_s, rec.motion.frames_m[effector][:, axes])
    return None if c is None else float(c.lag_s)


def _master_sample_ages_s(bag: Path) -> np.ndarray:
    """``master_sample_age_s`` of every /operator/status message (finite values)."""
    ages = []
    for _host, _topic, _t, msg in read_topics(bag, (OPERATOR_STATUS,)):
        kv = {v.key: v.value for v in msg.status[0].values}
        if "master_sample_age_s" in kv:
            ages.append(float(kv["master_sample_age_s"]))
    ages_s = np.asarray(ages, dtype=float)
    return ages_s[np.isfinite(ages_s)]


def bilateral_metrics(bag: Path) -> dict[str, Any]:
    """The analysis' metrics.json document plus the bilateral numbers of the table."""
    rec = load_recording(bag)
    attach_motion(rec, load_robot(rec.robot))
    metrics = json.loads(to_json(compute_metrics(rec)))
    out_dir = bag / "analysis"
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2, ensure_ascii=False))
    lags = {
        "left_foot_height": _lag_s(rec, "left_foot", slice(2, 3)),
        "right_foot_height": _lag_s(rec, "right_foot", slice(2, 3)),
        "left_hand": _lag_s(rec, "left_hand", slice(0, 3)),
        "right_hand": _lag_s(rec, "right_hand", slice(0, 3)),
    }
    advance = {}
    if rec.motion is not None:
        for foot in ("left_foot", "right_foot"):
            x = rec.motion.frames_m[foot][:, 0]
            advance[foot] = float(x[-1] - x[0])
    ages_s = _master_sample_ages_s(bag)
    settled = ages_s[len(ages_s) // 2 :]
    feedback_s = np.zeros(0)
    if rec.has(MASTER_HAPTIC_STATE):
        feedback_s = rec.col(MASTER_HAPTIC_STATE, "feedback_age_s")
        feedback_s = feedback_s[np.isfinite(feedback_s)]
    feedback_settled = feedback_s[len(feedback_s) // 2 :]
    return {
        "analysis": metrics,
        "fallen": metrics["falls"].get("fallen") if metrics["falls"].get("available") else None,
        "delay": metrics["delay"].get("segments", {}),
        "delay_time": metrics["delay"].get("time"),
        "delay_wall": metrics["delay"].get("wall_segments", {}),
        "lags_s": lags,
        "foot_advance_m": advance,
        "master_sample_age_s": {
            "count": len(ages_s),
            "median": float(np.median(settled)) if len(settled) else None,
            "max": float(np.max(settled)) if len(settled) else None,
        },
        "feedback_age_s": {
            "count": len(feedback_s),
            "median": float(np.median(feedback_settled)) if len(feedback_settled) else None,
            "max": float(np.max(feedback_settled)) if len(feedback_settled) else None,
        },
    }


def _fmt(value: float | None, scale: float = 1.0, digits: int = 2) -> str:
    return "-" if value is None else f"{value * scale:.{digits}f}"


def _delay(segment: dict[str, float] | None) -> str:
    if not segment or not segment.get("count"):
        return "-"
    return f"{segment['mean_ms']:.2f}/{segment['p99_ms']:.2f}/{segment['max_ms']:.1f}"


def _worst(values: list[float | None]) -> float | None:
    known = [v for v in values if v is not None]
    return max(known) if known else None


def format_table(results: dict[str, dict[str, Any]]) -> str:
    """One row per link profile (see the module doc for the columns)."""
    header = (f"{'link':13s} {'fall':5s} {'master ms mean/p99/max':>23s} "
              f"{'slave ms mean/p99/max':>23s} {'foot lag':>9s} {'hand lag':>9s} "
              f"{'advance':>8s} {'age ms med/max':>15s} {'feedback ms':>13s} "
              f"{'wall s':>7s}")  # fmt: skip
    lines = ["", "Bilateral walk per link profile (lags: slave behind master, sim s)", header,
             "-" * len(header)]  # fmt: skip
    for link, r in results.items():
        if "error" in r:
            lines.append(f"{link:13s} {r['error']}")
            continue
        lags = r["lags_s"]
        foot_lag = _worst([lags["left_foot_height"], lags["right_foot_height"]])
        hand_lag = _worst([lags["left_hand"], lags["right_hand"]])
        advance = min(r["foot_advance_m"].values()) if r["foot_advance_m"] else None
        age = r["master_sample_age_s"]
        feedback = r.get("feedback_age_s", {"median": None, "max": None})
        fall = {True: "FALL", False: "no", None: "?"}[r["fallen"]]
        lines.append(
            f"{link:13s} {fall:5s} {_delay(r['delay'].get('master')):>23s} "
            f"{_delay(r['delay'].get('slave')):>23s} {_fmt(foot_lag):>9s} {_fmt(hand_lag):>9s} "
            f"{_fmt(advance, digits=3):>8s} "
            f"{_fmt(age['median'], 1e3, 1) + '/' + _fmt(age['max'], 1e3, 1):>15s} "
            f"{_fmt(feedback['median'], 1e3, 1) + '/' + _fmt(feedback['max'], 1e3, 1):>13s} "
            f"{r['wall_s']:7.0f}"
        )
    lines.append("(thesis: foot-height lag ≈ 2 s, hand lag 0.2–0.3 s, ping ≈ 2 ms nominal, "
                 "interference spikes up to 120 ms; advance = the slower slave foot's "
                 "forward travel; delays: delay-prober round trips in sim time; age = slave "
                 "sim time − stamp of the master sample used, feedback = the same at the "
                 "master's controller, second half of the run)")  # fmt: skip
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Benchmark entry point (see module docstring); 1 if a run failed or the slave fell."""
    p = argparse.ArgumentParser(prog="teleop bench bilateral", description=__doc__.split("\n\n")[0])
    p.add_argument("--link", action="append",
                   help=f"link profile(s) (default: {', '.join(LINKS)})")  # fmt: skip
    p.add_argument("--duration", type=float, default=20.0, help="sim seconds per run (20)")
    p.add_argument("--out", type=Path, default=None, help="output directory")
    p.add_argument("--readiness-timeout", type=float, default=300.0,
                   help="seconds the nodes may take to come up (loaded machine: long)")  # fmt: skip
    args = p.parse_args(argv)
    if args.duration <= 0.0:
        p.error(f"--duration must be > 0, got {args.duration}")
    out = args.out or REPO_ROOT / "runs" / f"bilateral-{time.strftime('%Y%m%d-%H%M%S')}"
    results: dict[str, dict[str, Any]] = {}
    code = 0
    for link in args.link or LINKS:
        seed = seed_with_stall(link, WALK_START_S, max(WALK_START_S, args.duration - 1.0))
        print(f"=== {link}: {args.duration:g} s of sim time, link seed {seed} ===", flush=True)
        stalls = scheduled_stalls(link, seed, args.duration)
        if stalls:
            print("link stalls at " + ", ".join(f"{t:.2f} s ({ms:.0f} ms)" for t, ms in stalls)
                  + " of sim time", flush=True)  # fmt: skip
        bag = out / link
        options = RunOptions(graph=GRAPH, link=link, duration_s=args.duration, record=bag,
                             sets=SETS, run_dir=out / f"run-{link}", seed=seed,
                             readiness_timeout_s=args.readiness_timeout)  # fmt: skip
        wall0 = time.monotonic()
        run_code = execute(make_plan(options))
        wall_s = time.monotonic() - wall0
        if run_code != 0:
            print(f"{link}: the run failed (exit {run_code}); logs in {out / f'run-{link}'}")
            results[link] = {"error": f"run failed (exit {run_code})"}
            code = 1
            continue
        result = bilateral_metrics(bag)
        result["wall_s"] = wall_s
        result["seed"] = seed
        results[link] = result
        code |= int(bool(result["fallen"]))
    print(format_table(results))
    summary = {k: {kk: vv for kk, vv in v.items() if kk != "analysis"} for k, v in results.items()}
    out.mkdir(parents=True, exist_ok=True)
    (out / "bilateral_bench.json").write_text(json.dumps(summary, indent=2, default=float))
    print(f"bags, metrics and logs: {out}")
    return code


if __name__ == "__main__":
    raise SystemExit(main())
