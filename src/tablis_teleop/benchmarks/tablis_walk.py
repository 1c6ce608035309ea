"""Benchmark: 10 steps forward on the TABLIS virtual floor, as in thesis Fig 5.13-5.15.

The in-process sim (PyBullet TABLIS + virtual operator + the Eq 5.1
controller with the [impl] defaults: floor PD 5000 N/m / 100 N s/m, feet
0.3 m apart, level feet, relative-position lock, walls) walks 10 steps of
0.2 m (gait cycle 1.6 s, 60 % stance, 8 cm clearance). Printed per run:
stance-foot height, floor Fz in stance and swing, the lock's Fx/Fy and
their left + right imbalance in double stance, odometry against the walked
distance the operator meant, and the peak hip-pitch torque against its
66 N m rating.

Two operators: ``light`` presses each standing foot down with 10 N (the
stance height stays within 5 mm of the floor: a 5000 N/m floor sinks 1 mm
per 5 N), ``heavy`` with 150 N (≈ the 20 kgf per foot of thesis 5.6; the
same floor then lets the foot sink ~2 cm).

Run: ``teleop bench tablis_walk [--load light|heavy|both] [--plot PATH]``.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

LOADS_N = {"light": 10.0, "heavy": 150.0}


def run(load_n: float):
    """One 10-step walk; (intent, log, metrics)."""
    from sim.tablis import metrics
    from sim.tablis.intents import WalkIntent
    from sim.tablis.model import load_tablis
    from sim.tablis.scenario import home_pose, run_scenario

    tablis = load_tablis()
    intent = WalkIntent(home_pose(tablis), steps=10, step_length_m=0.2, foot_load_n=load_n)
    log = run_scenario(intent, tablis=tablis)
    return intent, log, metrics.walking(log, intent)


def plot(intent, log, path: str) -> None:
    """Feet positions, floor and lock forces, hip-pitch torque, odometry: like Fig 5.14-5.15."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from tablis_teleop.core.types import LIMBS, LimbHaptics

    t = log.array("t_s")
    world = log.array("feet_world_m")
    ee = log.array("ee_position_m")
    terms = log.array("terms")
    lock = terms[:, LimbHaptics.TERMS.index("f_friction")]
    react = terms[:, LimbHaptics.TERMS.index("f_react")]
    lf, rf = LIMBS.index("left_foot"), LIMBS.index("right_foot")
    tau = log.array("tau_total_nm")
    fig, ax = plt.subplots(5, 1, figsize=(11, 12), sharex=True)
    ax[0].plot(t, world[:, 0, 0], label="L foot x (world)")
    ax[0].plot(t, world[:, 1, 0], label="R foot x (world)")
    ax[0].plot(t, log.array("odometry")[:, 0], "k--", label="odometry x")
    ax[0].plot(t, [intent.walked_distance_m(ti) for ti in t], "k:", label="walked (intent)")
    ax[0].set_ylabel("m")
    ax[1].plot(t, ee[:, lf, 2] * 1e3, label="L foot z")
    ax[1].plot(t, ee[:, rf, 2] * 1e3, label="R foot z")
    ax[1].set_ylabel("mm")
    ax[2].plot(t, react[:, lf, 2], label="L floor Fz")
    ax[2].plot(t, react[:, rf, 2], label="R floor Fz")
    ax[2].set_ylabel("N")
    ax[3].plot(t, lock[:, lf, 0], label="L lock Fx")
    ax[3].plot(t, lock[:, rf, 0], label="R lock Fx")
    ax[3].plot(t, lock[:, lf, 1], label="L lock Fy")
    ax[3].plot(t, lock[:, rf, 1], label="R lock Fy")
    ax[3].set_ylabel("N")
    for side in ("left", "right"):
        ax[4].plot(t, tau[:, log.joint(f"{side}_hip_pitch")], label=f"{side} hip pitch")
    ax[4].axhline(66.0, color="r", ls=":", label="66 N m rated")
    ax[4].axhline(-66.0, color="r", ls=":")
    ax[4].set_ylabel("N m")
    ax[4].set_xlabel("t (s)")
    for a in ax:
        a.legend(loc="upper left", fontsize=7, ncol=4)
        a.grid(alpha=0.3)
    fig.suptitle("TABLIS virtual-floor walking, 10 steps forward (cf. thesis Fig 5.14-5.15)")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    del np


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark; returns 0 (1 if a must-show check fails for the light operator)."""
    parser = argparse.ArgumentParser(
        prog="teleop bench tablis_walk", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--load", choices=("light", "heavy", "both"), default="both")
    parser.add_argument("--plot", metavar="PATH", help="write a Fig 5.15-like PNG (first load)")
    args = parser.parse_args(argv)
    loads = ("light", "heavy") if args.load == "both" else (args.load,)
    ok = True
    rows = []
    first = None
    for name in loads:
        intent, log, m = run(LOADS_N[name])
        first = first or (intent, log)
        rows.append((name, m))
        if name == "light":
            ok = (
                m.stance_height_max_m <= 0.005
                and m.swing_force_max_n == 0.0
                and m.lock_force_imbalance_n < 1e-9
                and abs(m.odometry_error_ratio) < 0.05
            )
    print("10 steps x 0.2 m on the virtual floor (floor PD 5000 N/m, 100 N s/m)")
    print(
        f"{'operator':<20}" + "".join(f"{name + f' ({LOADS_N[name]:g} N)':>22}" for name, _ in rows)
    )

    def line(label: str, fmt: str, get) -> None:
        print(f"{label:<20}" + "".join(f"{fmt.format(get(m)):>22}" for _, m in rows))

    line("stance |z| max", "{:.1f} mm", lambda m: m.stance_height_max_m * 1e3)
    line(
        "stance Fz mean/max",
        "{}",
        lambda m: f"{m.stance_force_mean_n:.0f} / {m.stance_force_max_n:.0f} N",
    )
    line("swing Fz max", "{:.2f} N", lambda m: m.swing_force_max_n)
    line("swing height max", "{:.0f} mm", lambda m: m.swing_height_max_m * 1e3)
    line("lock |Fxy| peak", "{:.0f} N", lambda m: m.lock_force_peak_n)
    line("lock |L + R| max", "{:.1e} N", lambda m: m.lock_force_imbalance_n)
    line("walked (intent)", "{:.3f} m", lambda m: m.walked_truth_m)
    line("odometry x", "{}", lambda m: f"{m.odometry_x_m:.3f} m ({m.odometry_error_ratio:+.1%})")
    line("odometry path", "{:.3f} m", lambda m: m.walked_distance_m)
    line("feet advance (world)", "{:.3f} m", lambda m: m.feet_world_advance_m)
    line("hip pitch peak", "{}", lambda m: f"{m.hip_pitch_peak_nm:.0f} N m (rated 66)")
    line("hip pitch p99", "{:.0f} N m", lambda m: m.hip_pitch_p99_nm)
    print(
        "thesis: z ≈ 0 except in swing, Fz only in stance, Fx/Fy equal and opposite, "
        "odometry follows the walk, hip pitch ~100 N m (> 66 rated) at Fz peaks"
    )
    print(f"must-show checks (light operator): {'met' if ok else 'MISSED'}")
    if args.plot and first:
        plot(*first, args.plot)
        print(f"wrote {args.plot}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
