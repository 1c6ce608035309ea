"""Thesis Fig 3.11-3.13 on the slave humanoid: stepping in place, rising frequency, three assists.

    ./bringup_scripts/teleop bench ablation [--variant none --variant lpf_only ...]
        [--duration-s S] [--plot PATH]

The ``step_in_place_rising`` operator input (square-wave COM sway ±0.09 m and
foot lifts, 0.1 -> 1.0 Hz over 60 s) runs through the full chain — tracker,
balance assist, IK/smoother, stabilizer, PyBullet — in one process
(:class:`sim.unilateral.UnilateralLoop`, the nodes' core code) once per COM
limit variant: ``none`` (no limit, no LPF), ``lpf_only``, ``dcm_ccm_lpf``
(the thesis' assist). Reported per variant: the time and input frequency of
a fall, the highest input frequency at which the robot still really steps (a
foot > 2 cm up), and the foot Fz at touch-down (spikes).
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
    moving = t > loop.scenario.params.start_s
    step_times = t[(lifted.any(axis=1)) & moving]
    last_step_hz = _input_frequency(loop.scenario, step_times.max()) if len(step_times) else 0.0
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
        "steps": int(sum(np.sum(lifted[:-1, s] & ~lifted[1:, s]) for s in range(2))),
        "touchdown_fz_max_n": max(landings) if landings else 0.0,
        "touchdown_fz_p50_n": float(np.median(landings)) if landings else 0.0,
        "sim_s": float(t[-1]) if len(t) else 0.0,
    }


def main(argv: list[str] | None = None) -> int:
    """Benchmark entry point (see module docstring)."""
    from sim.unilateral import UnilateralLoop

    p = argparse.ArgumentParser(prog="teleop bench ablation", description=__doc__.split("\n\n")[0])
    p.add_argument("--variant", action="append", choices=VARIANTS)
    p.add_argument("--duration-s", type=float, default=None, help="sim time (default: scenario)")
    p.add_argument("--plot", help="PNG of foot heights and COM per variant")
    args = p.parse_args(argv)
    rows, traces = [], {}
    for variant in args.variant or VARIANTS:
        loop = UnilateralLoop("step_in_place_rising", limit_mode=variant)
        duration = args.duration_s or loop.scenario.duration_s
        wall = time.perf_counter()
        trace = loop.run(duration)
        r = analyse(variant, loop, trace)
        r["wall_s"] = time.perf_counter() - wall
        rows.append(r)
        traces[variant] = trace
        print(f"{variant}: done ({r['sim_s']:.1f} s sim in {r['wall_s']:.0f} s)", flush=True)
    print(f"\n{'variant':12s} {'fall':>14s} {'steps':>6s} {'last step':>10s} "
          f"{'Fz max/p50 N':>14s}  thesis")  # fmt: skip
    for r in rows:
        fall = f"{r['fall_time_s']:.1f}s@{r['fall_input_hz']:.2f}Hz" if r["fell"] else "no"
        print(f"{r['variant']:12s} {fall:>14s} {r['steps']:6d} {r['last_step_input_hz']:8.2f}Hz "
              f"{r['touchdown_fz_max_n']:7.0f}/{r['touchdown_fz_p50_n']:<6.0f}  "
              f"{THESIS[r['variant']]}")  # fmt: skip
    if args.plot:
        _plot(traces, args.plot)
        print(f"wrote {args.plot}")
    return 0


def _plot(traces: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(traces), 1, figsize=(9, 2.6 * len(traces)), squeeze=False)
    for ax, (variant, tr) in zip(axes[:, 0], traces.items(), strict=True):
        t = np.asarray(tr.t_s)
        feet = np.asarray(tr.foot_height_m)
        ax.plot(t, tr.input_com_y_m, lw=0.8, label="input COM y (m)")
        ax.plot(t, tr.com_y_m, lw=0.8, label="assisted COM y (m)")
        ax.plot(t, feet[:, 0] - feet[0, 0], lw=0.8, label="left foot z (m)")
        ax.plot(t, feet[:, 1] - feet[0, 1], lw=0.8, label="right foot z (m)")
        if tr.fall_time_s is not None:
            ax.axvline(tr.fall_time_s, color="k", ls="--", label="fall")
        ax.set_title(f"COM limit: {variant}")
        ax.legend(fontsize=7, loc="upper left")
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("sim time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
