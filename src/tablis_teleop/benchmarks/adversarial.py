"""Benchmark: seeded adversarial operator streams through the one-process chain (issue 18 item 6).

    ./bringup_scripts/teleop bench adversarial [--seeds 200] [--first-seed 0]
        [--duration 10] [--faults 8] [--jobs 2]

Each seed draws ``--faults`` faults (:func:`sim.adversarial.random_faults`:
NaN poses, 1-3 m teleports, left/right swaps, stamp jumps of up to ±30 s,
duplicated, reordered and dropped samples; 10 ms to 0.6 s each) between the
end of the tracker's countdown and the end of the run, and runs tracker +
balance assist + IK/smoother + stabilizer + PyBullet sim for ``--duration`` s
of sim time (walk_forward without its sway: stepping in place and walking).
Prints the falls, every seed whose tracker counts differ from the samples it
had to reject, the worst torso tilt and the farthest hand target (with their
seeds, to re-run one: ``--seeds 1 --first-seed N``), and the rejections per
kind over all seeds. Sim time: the result does not depend on the machine.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor

from sim.adversarial import FAULTS_FROM_S, AdversarialResult, random_faults, run_adversarial


def _one(args: tuple[int, float, int]) -> tuple[int, AdversarialResult]:
    seed, duration_s, count = args
    faults = random_faults(seed, FAULTS_FROM_S, duration_s - 0.5, count)
    return seed, run_adversarial(faults, duration_s)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``teleop bench adversarial``."""
    ap = argparse.ArgumentParser(prog="teleop bench adversarial", description=__doc__)
    ap.add_argument("--seeds", type=int, default=200)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--duration", type=float, default=10.0, help="sim seconds per seed")
    ap.add_argument("--faults", type=int, default=8, help="faults per seed")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args(argv)
    if args.duration <= FAULTS_FROM_S + 1.0:
        ap.error(f"--duration must exceed {FAULTS_FROM_S + 1.0:g} s (the countdown comes first)")
    work = [
        (s, args.duration, args.faults)
        for s in range(args.first_seed, args.first_seed + args.seeds)
    ]
    t0 = time.monotonic()
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        results = dict(pool.map(_one, work))
    wall_s = time.monotonic() - t0
    falls = [s for s, r in results.items() if r.fallen]
    non_finite = [s for s, r in results.items() if r.non_finite_targets or r.non_finite_commands]
    uncounted = [
        s
        for s, r in results.items()
        if any(r.rejected.get(k, 0) != n for k, n in r.must_reject.items())
        or r.rejected.get("teleport", 0) > r.teleport_candidates
    ]
    tilt_seed = max(results, key=lambda s: results[s].max_tilt_rad)
    hand_seed = max(results, key=lambda s: results[s].max_hand_distance_m)
    totals: dict[str, int] = {}
    for r in results.values():
        for kind, n in r.rejected.items():
            totals[kind] = totals.get(kind, 0) + n
    print(
        f"{len(results)} seeds x {args.duration:g} s of sim, {args.faults} faults each "
        f"({wall_s:.0f} s wall, {args.jobs} jobs)"
    )
    print(f"falls: {len(falls)} {falls}")
    print(f"non-finite targets or commands: {len(non_finite)} {non_finite}")
    print(f"rejections not counted as they must be: {len(uncounted)} {uncounted}")
    print(f"worst torso tilt: {results[tilt_seed].max_tilt_rad:.3f} rad (seed {tilt_seed})")
    print(
        f"farthest hand target from the COM target: "
        f"{results[hand_seed].max_hand_distance_m:.3f} m (seed {hand_seed})"
    )
    print(
        "tracker rejections over all seeds: "
        + ", ".join(f"{k} {n}" for k, n in sorted(totals.items()))
    )
    return 1 if falls or non_finite or uncounted else 0


if __name__ == "__main__":
    raise SystemExit(main())
