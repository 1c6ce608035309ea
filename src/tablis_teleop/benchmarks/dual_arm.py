"""Benchmark: dual-arm carry of the 7 kg pallet, plain vs task-oriented hand targets (thesis 6.4).

One process, lockstep (:mod:`sim.carry`): the robot grasps the pallet (fixed
constraints) and the operator lifts and sways it while each hand's target
arrives through its own drifting 0.05-0.3 s delay plus 1 mm noise. Prints, per
mode: fall, drop, mean hand load, internal force along the hand-to-hand axis
(mean; 0.1 s-averaged std and peak), its growth (std of the last third /
first third) and the share of the carry during which the object also rests
on something else (the table), i.e. is not fully carried.

Run: ``teleop bench dual_arm [--carry-s 20] [--seed 0] [--object pallet]``.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence

import numpy as np

from sim.carry import MODES, CarryConfig, run_carry


def main(argv: Sequence[str] | None = None) -> int:
    """Run both modes and print the table."""
    parser = argparse.ArgumentParser(prog="teleop bench dual_arm",
                                     description=__doc__.split("\n")[0])  # fmt: skip
    parser.add_argument("--carry-s", type=float, default=20.0, help="carry duration (sim s)")
    parser.add_argument("--seed", type=int, default=0, help="delay/noise seed")
    parser.add_argument("--object", default="pallet", help="scene object: pallet | truss | basket")
    args = parser.parse_args(list(argv) if argv is not None else None)
    columns = ("load N", "mean N", "std N", "peak N", "growth", "touch %", "wall s")
    print(f"{'mode':6s} {'fall':5s} {'drop':5s} " + " ".join(f"{c:>7s}" for c in columns))
    for mode in MODES:
        wall = time.perf_counter()
        r = run_carry(CarryConfig(mode=mode, carry_s=args.carry_s, seed=args.seed,
                                  object_name=args.object))  # fmt: skip
        wall = time.perf_counter() - wall
        fell, dropped = ("FALL" if r.fallen else "no"), ("DROP" if r.dropped else "no")
        values = (float(np.mean(r.hand_load_n)), r.internal_mean_n, r.internal_std_n,
                  r.internal_peak_n, r.growth, 100.0 * float(r.touching.mean()), wall)  # fmt: skip
        print(f"{mode:6s} {fell:5s} {dropped:5s} " + " ".join(f"{v:7.2f}" for v in values))
    print(
        "(internal force: ½ (F_R − F_L)·u along the hand-to-hand axis, > 0 pulls apart;"
        " std/peak of its 0.1 s average)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
