"""Benchmark: TABLIS leg back-drivability as in thesis Fig 4.16-4.17.

Gravity compensation on (ratio 0.9; every other Eq 5.1 term off but the
joint-limit guard), a stiff hand (20 kN/m) shakes the left pedal in the
in-process sim (PyBullet TABLIS with Tab 4.7 armature and joint friction):
x, y and yaw around the riding posture (knee ≈ 90°), z around a nearly
stretched leg (knee ≈ 40°, as the thesis' hanging leg), each 3 cycles at
1 Hz (±6 cm, ±4 cm in z, ±0.3 rad). The table is the hand's push on the
pedal per axis — peak, half range (dynamic part) and mean (the 10 % of leg
weight left uncompensated) — beside the thesis' figures, for both armature
rules (``tab_4_7`` as printed, ``n_squared`` the physically reflected
rotor inertia).

Run: ``teleop bench tablis_backdrive [--rule tab_4_7|n_squared|both] [--plot PATH]``.
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Sequence

THESIS = {"x": "±30 N", "y": "±30 N", "z": "~100 N (near stretched)", "yaw": "~15 N m"}


def gravity_only_config():
    """Controller config with gravity compensation (and the joint-limit guard) only."""
    from tablis_teleop.core.haptics.controller import HapticControllerConfig

    c = HapticControllerConfig()
    off = {
        n: dataclasses.replace(getattr(c, n), enabled=False)
        for n in ("refpos", "slave", "floor", "avoid", "horizon", "lock", "workspace")
    }
    return dataclasses.replace(c, **off)


def measure(rule: str, cycles: int = 3) -> tuple[dict, dict]:
    """Run both shakes with armature ``rule``; return (results per axis, logs for plots)."""
    from sim.tablis import metrics
    from sim.tablis.intents import ShakeLegIntent
    from sim.tablis.model import load_tablis
    from sim.tablis.operator import SHAKING_HAND, OperatorConfig
    from sim.tablis.scenario import home_pose, run_scenario

    tablis = load_tablis(armature_rule=rule)
    home = home_pose(tablis)
    hand = OperatorConfig(foot=SHAKING_HAND)
    riding = ShakeLegIntent(home, amplitude_m=0.06, cycles=cycles, axes=("x", "y", "yaw"))
    stretched = ShakeLegIntent(
        home, base_offset_m=(0.0, 0.0, -0.24), amplitude_m=0.04, cycles=cycles, axes=("z",)
    )
    out, logs = {}, {}
    for intent in (riding, stretched):
        log = run_scenario(intent, gravity_only_config(), hand, tablis=tablis)
        out.update(metrics.backdrivability(log, intent))
        logs[intent.axes] = (intent, log, tablis)
    return out, logs


def plot(logs: dict, path: str) -> None:
    """Pedal displacement and hand push per axis, like Fig 4.17."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, axes = plt.subplots(2, 4, figsize=(14, 6), sharex="col")
    column = 0
    for intent, log, _ in logs.values():
        t = log.array("t_s")
        ee = log.array("ee_position_m")[:, intent.limb]
        push = -log.array("felt_wrench")[:, intent.limb]
        rot = log.array("ee_rotation")[:, intent.limb]
        yaw = np.arctan2(rot[:, 1, 0], rot[:, 0, 0])
        for axis in intent.axes:
            start, end = intent.window(axis)
            sel = (t >= start - 0.3) & (t < end + 0.3)
            k = {"x": 0, "y": 1, "z": 2, "yaw": 5}[axis]
            moved = yaw if axis == "yaw" else ee[:, k] - ee[sel][0, k]
            axes[0, column].plot(t[sel], moved[sel])
            axes[0, column].set_title(f"{axis} ({'rad' if axis == 'yaw' else 'm'})")
            axes[1, column].plot(t[sel], push[sel, k])
            axes[1, column].set_ylabel("N m" if axis == "yaw" else "N")
            axes[1, column].set_xlabel("t (s)")
            column += 1
    fig.suptitle("TABLIS leg back-drivability (gravity comp. on): pedal motion and hand push")
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark and print the per-axis table."""
    parser = argparse.ArgumentParser(
        prog="teleop bench tablis_backdrive", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--rule", choices=("tab_4_7", "n_squared", "both"), default="both")
    parser.add_argument("--plot", metavar="PATH", help="write a Fig 4.17-like PNG (first rule)")
    args = parser.parse_args(argv)
    rules = ("tab_4_7", "n_squared") if args.rule == "both" else (args.rule,)
    print("hand push on the left pedal while shaking it, gravity compensation 0.9 on")
    print(
        f"{'armature':<10} {'axis':<5} {'peak':>7} {'half range':>11} {'mean':>7} "
        f"{'max dev mm':>11}   thesis"
    )
    first_logs = None
    for rule in rules:
        results, logs = measure(rule)
        first_logs = first_logs or logs
        for axis in ("x", "y", "z", "yaw"):
            r = results[axis]
            unit = "N m" if axis == "yaw" else "N"
            print(
                f"{rule:<10} {axis:<5} {r.peak:7.1f} {r.half_range:11.1f} {r.mean:7.1f} "
                f"{r.max_deviation_m * 1e3:11.2f}   {THESIS[axis]} [{unit}]"
            )
    if args.plot and first_logs:
        plot(first_logs, args.plot)
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
