"""Benchmark: knee motor winding temperature as in thesis Fig 4.21 (and Fig 4.23).

The EC 90 flat 260 W thermal model of
:mod:`tablis_teleop.core.haptics.thermal` driven with a constant current:
5 A without the fan (thesis: 80 °C cut-off after about 3 min), 5 A with the
fan (thesis: under 60 °C after 10 min), 6 A with the fan (Fig 4.23: plateau
near 60 °C), 4.06 A (rated) in still air; plus where the derated torque
limit of the knee stands at each end temperature.

Run: ``teleop bench tablis_thermal [--plot PATH]``.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np

from tablis_teleop.core.haptics.thermal import (
    EC90_FLAT_260W,
    MotorThermalModel,
    ThermalConfig,
    derating,
)

CASES = (
    ("5 A, no fan", 5.0, False, 600.0, "80 °C after ~3 min (cut-off)"),
    ("5 A, fan", 5.0, True, 600.0, "< 60 °C after 10 min"),
    ("6 A, fan", 6.0, True, 1800.0, "plateau ~60 °C (Fig 4.23)"),
    ("4.06 A, no fan", 4.06, False, 7200.0, "rated: stays under 120 °C"),
)
KNEE_PEAK_NM, KNEE_CONTINUOUS_NM = 130.14, 65.07


def simulate(current_a: float, forced_air: bool, seconds: float, dt_s: float = 0.1) -> np.ndarray:
    """Winding temperature every ``dt_s`` (°C)."""
    model = MotorThermalModel((EC90_FLAT_260W,), (forced_air,))
    return np.array(
        [model.step(np.array([current_a]), dt_s)[0] for _ in range(round(seconds / dt_s))]
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Print the table (and the figure); 0 when the three Fig 4.21/4.23 points hold."""
    parser = argparse.ArgumentParser(
        prog="teleop bench tablis_thermal", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--plot", metavar="PATH", help="write a Fig 4.21-like PNG")
    args = parser.parse_args(argv)
    dt = 0.1
    config = ThermalConfig()
    print("EC 90 flat 260 W (knee pitch), constant current, 25 °C ambient")
    print(
        f"{'case':<16} {'t to 80 °C':>11} {'at 3 min':>9} {'at 10 min':>10} {'end':>8} "
        f"{'knee limit':>11}   thesis"
    )
    curves = {}
    ok = True
    for label, amps, fan, seconds, thesis in CASES:
        temps = simulate(amps, fan, seconds, dt)
        curves[label] = temps
        reached = np.flatnonzero(temps >= 80.0)
        t80 = f"{reached[0] * dt:.0f} s" if reached.size else "never"
        limit = derating(
            np.array([temps[-1]]), np.array([KNEE_PEAK_NM]), np.array([KNEE_CONTINUOUS_NM]), config
        )[0]
        at = {s: temps[min(round(s / dt), len(temps)) - 1] for s in (180.0, 600.0)}
        print(
            f"{label:<16} {t80:>11} {at[180.0]:8.1f}° {at[600.0]:9.1f}° {temps[-1]:7.1f}° "
            f"{limit:8.1f} N m   {thesis}"
        )
        if label == "5 A, no fan":
            ok &= reached.size > 0 and 150.0 <= reached[0] * dt <= 210.0
        if label == "5 A, fan":
            ok &= bool(temps[round(600.0 / dt) - 1] < 60.0)
        if label == "6 A, fan":
            ok &= bool(abs(temps[-1] - 60.0) < 5.0)
    print(f"Fig 4.21 / 4.23 points: {'met' if ok else 'MISSED'}")
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(8, 4.5))
        for label, temps in curves.items():
            t = np.arange(1, len(temps) + 1) * dt
            keep = t <= 900.0
            ax.plot(t[keep] / 60.0, temps[keep], label=label)
        ax.axhline(80.0, color="r", ls=":", label="80 °C test cut-off")
        ax.set_xlabel("min")
        ax.set_ylabel("winding °C")
        ax.legend()
        ax.grid(alpha=0.3)
        ax.set_title("Knee motor winding temperature (cf. thesis Fig 4.21)")
        fig.tight_layout()
        fig.savefig(args.plot, dpi=90)
        print(f"wrote {args.plot}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
