"""Thesis Fig 3.11-3.13 on the slave humanoid: stepping in place, rising frequency, three assists.

    ./bringup_scripts/teleop bench ablation [--variant none --variant lpf_only ...]
        [--duration-s S] [--plot PATH] [--out DIR] [--jobs N]

The ``step_in_place_rising`` operator input (square-wave COM sway ±0.09 m and
foot lifts, 0.1 -> 1.0 Hz over 60 s) runs through the full chain — tracker,
balance assist, IK/smoother, stabilizer, PyBullet — in one process
(:class:`sim.unilateral.UnilateralLoop`, the nodes' core code) once per COM
limit variant: ``none`` (no limit, no LPF), ``lpf_only``, ``dcm_ccm_lpf``
(the thesis' assist). Reported per variant: the time and input frequency of
a fall, the highest input frequency at which the robot still really steps (a
foot the assist lifts > 2 cm that the sim also sees > 2 cm up), tip lifts (a
foot the sim sees > 2 cm up although the assist keeps it on the floor: the
robot rocking on a sole edge), the foot Fz at touch-down (spikes) and the
assisted COM sway (peak to peak over the last 5 s: the weight shift).

``--out DIR`` writes the table, the traces, the figure and a report
(:mod:`tablis_teleop.analysis.ablation`): the run is not a bag, so
``teleop analyze`` cannot show it; its report lists the figure as skipped
and points here.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

VARIANTS = ("none", "lpf_only", "dcm_ccm_lpf")
STEP_HEIGHT_M = 0.02  # a foot this high above its stance height is a real step
THESIS = {"none": "falls at once", "lpf_only": "falls near 0.4 Hz",
          "dcm_ccm_lpf": "never falls; steps to ~0.3 Hz, then weight shift"}  # fmt: skip


def _input_frequency(scenario, t_s: float) -> float:
    return scenario.frequency_hz(max(t_s - scenario.params.start_s, 0.0))


def analyse(name: str, loop, trace) -> dict:
    """Fall, stepping limit and touch-down force of one run."""
    t = np.asarray(trace.t_s)
    feet = np.asarray(trace.foot_height_m)
    fz = np.asarray(trace.foot_fz_n)
    lifted = feet - feet[:50].mean(axis=0) > STEP_HEIGHT_M
    commanded = np.asarray(trace.assisted_foot_height_m).reshape(-1, 2)
    if len(commanded) == len(t):
        commanded = commanded - commanded[:50].mean(axis=0)
    else:  # an old trace without the assisted feet: every lift counts
        commanded = np.full_like(feet, np.inf)
    moving = t > loop.scenario.params.start_s
    stepped = lifted & (commanded > STEP_HEIGHT_M)
    tipped = lifted & (commanded < 0.005)
    step_times = t[(stepped.any(axis=1)) & moving]
    last_step_hz = _input_frequency(loop.scenario, step_times.max()) if len(step_times) else 0.0
    com = np.asarray(trace.com_y_m, dtype=float)
    tail = t >= t[-1] - 5.0 if len(t) else np.zeros(0, bool)
    sway = float(np.nanmax(com[tail]) - np.nanmin(com[tail])) if tail.any() else 0.0
    # Touch-down spikes: the largest Fz in the 0.2 s after each foot comes down.
    landings = []
    for side in range(2):
        downs = np.flatnonzero(lifted[:-1, side] & ~lifted[1:, side])
        for k in downs:
            landings.append(float(fz[k : k + 100, side].max()))
    fall = trace.fall_time_s
    return {
        "variant": name,
        "fell": fall is not None,
        "fall_time_s": fall,
        "fall_input_hz": _input_frequency(loop.scenario, fall) if fall is not None else None,
        "last_step_input_hz": last_step_hz,
        "steps": int(sum(np.sum(stepped[:-1, s] & ~stepped[1:, s]) for s in range(2))),
        "tip_lifts": int(sum(np.sum(tipped[:-1, s] & ~tipped[1:, s]) for s in range(2))),
        "com_sway_last5s_m": sway,
        "touchdown_fz_max_n": max(landings) if landings else 0.0,
        "touchdown_fz_p50_n": float(np.median(landings)) if landings else 0.0,
        "fz_max_n": float(fz[moving].max()) if moving.any() else 0.0,  # any foot, whole run
        "fz_p99_n": float(np.percentile(fz[moving], 99)) if moving.any() else 0.0,
        "sim_s": float(t[-1]) if len(t) else 0.0,
    }


def run_variant(variant: str, duration_s: float | None = None) -> tuple[dict, object]:
    """One sweep of ``variant`` through the full chain: (analysis row, trace)."""
    from sim.unilateral import UnilateralLoop

    loop = UnilateralLoop("step_in_place_rising", limit_mode=variant)
    wall = time.perf_counter()
    trace = loop.run(duration_s or loop.scenario.duration_s)
    r = analyse(variant, loop, trace)
    r["wall_s"] = time.perf_counter() - wall
    return r, trace


def main(argv: list[str] | None = None) -> int:
    """Benchmark entry point (see module docstring)."""
    p = argparse.ArgumentParser(prog="teleop bench ablation", description=__doc__.split("\n\n")[0])
    p.add_argument("--variant", action="append", choices=VARIANTS)
    p.add_argument("--duration-s", type=float, default=None, help="sim time (default: scenario)")
    p.add_argument("--plot", help="PNG of foot heights and COM per variant")
    p.add_argument("--out", help="directory for ablation.json, the traces, the figure and "
                   "report.html (analysis/ablation.py)")  # fmt: skip
    p.add_argument("--jobs", type=int, default=1, help="variants run in parallel processes")
    args = p.parse_args(argv)
    variants = args.variant or list(VARIANTS)
    if args.jobs > 1:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(min(args.jobs, len(variants)), mp_context=context) as pool:
            done = list(pool.map(run_variant, variants, [args.duration_s] * len(variants)))
    else:
        done = [run_variant(v, args.duration_s) for v in variants]
    rows, traces = [], {}
    for variant, (r, trace) in zip(variants, done, strict=True):
        rows.append(r)
        traces[variant] = trace
        print(f"{variant}: done ({r['sim_s']:.1f} s sim in {r['wall_s']:.0f} s)", flush=True)
    print(f"\n{'variant':12s} {'fall':>14s} {'steps':>6s} {'last step':>10s} {'tips':>5s} "
          f"{'touch Fz max/p50':>16s} {'Fz max/p99 N':>13s} {'sway':>6s}  thesis")  # fmt: skip
    for r in rows:
        fall = f"{r['fall_time_s']:.1f}s@{r['fall_input_hz']:.2f}Hz" if r["fell"] else "no"
        print(f"{r['variant']:12s} {fall:>14s} {r['steps']:6d} {r['last_step_input_hz']:8.2f}Hz "
              f"{r['tip_lifts']:5d} {r['touchdown_fz_max_n']:9.0f}/{r['touchdown_fz_p50_n']:<6.0f} "
              f"{r['fz_max_n']:6.0f}/{r['fz_p99_n']:<6.0f} "
              f"{r['com_sway_last5s_m']:6.3f}  {THESIS[r['variant']]}")  # fmt: skip
    if args.plot:
        _plot(traces, args.plot)
        print(f"wrote {args.plot}")
    if args.out:
        from pathlib import Path

        from tablis_teleop.analysis.ablation import write_ablation

        print(f"report: {write_ablation(Path(args.out), rows, traces, THESIS)}")
    return 0


def _plot(traces: dict, path: str) -> None:
    """Per variant: COM (input, assisted) and feet (sim, assisted) over time; foot Fz below."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(traces)
    fig, axes = plt.subplots(2 * n, 1, figsize=(10, 4.4 * n), squeeze=False, sharex=True,
                             gridspec_kw={"height_ratios": [2, 1] * n})  # fmt: skip
    for i, (variant, tr) in enumerate(traces.items()):
        ax, ax_f = axes[2 * i, 0], axes[2 * i + 1, 0]
        t = np.asarray(tr.t_s)
        feet = np.asarray(tr.foot_height_m)
        cmd = np.asarray(tr.assisted_foot_height_m).reshape(-1, 2)
        ax.plot(t, tr.input_com_y_m, lw=0.7, color="0.6", label="input COM y (m)")
        ax.plot(t, tr.com_y_m, lw=0.9, color="k", label="assisted COM y (m)")
        ax.plot(t, feet[:, 0] - feet[0, 0], lw=0.8, color="tab:blue", label="left foot z, sim")
        ax.plot(t, feet[:, 1] - feet[0, 1], lw=0.8, color="tab:red", label="right foot z, sim")
        if len(cmd) == len(t):
            ax.plot(t, cmd[:, 0] - cmd[0, 0], lw=0.6, ls=":", color="tab:blue",
                    label="left foot z, assisted")  # fmt: skip
            ax.plot(t, cmd[:, 1] - cmd[0, 1], lw=0.6, ls=":", color="tab:red",
                    label="right foot z, assisted")  # fmt: skip
        fz = np.asarray(tr.foot_fz_n)
        ax_f.plot(t, fz[:, 0], lw=0.6, color="tab:blue", label="left Fz (N)")
        ax_f.plot(t, fz[:, 1], lw=0.6, color="tab:red", label="right Fz (N)")
        for a in (ax, ax_f):
            if tr.fall_time_s is not None:
                a.axvline(tr.fall_time_s, color="k", ls="--", label="fall")
            a.grid(alpha=0.3)
            a.legend(fontsize=6, loc="upper left", ncol=3)
        ax.set_title(f"COM limit: {variant} (input 0.1 -> 1.0 Hz from 6 s to 66 s)")
        ax.set_ylim(-0.15, 0.2)
    axes[-1, 0].set_xlabel("sim time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
