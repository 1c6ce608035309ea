"""The unilateral chain in one process, timed: what the node graph is measured against.

    ./bringup_scripts/teleop bench one_process [--scenario walk_forward] [--duration 5]

Runs :class:`sim.unilateral.UnilateralLoop` (tracker, assist, IK + smoother,
stabilizer and PyBullet: the same stages the nodes call, in the graph's
per-cycle order) for ``--duration`` sim seconds and prints one line: sim
seconds, wall seconds, real-time factor and CPU milliseconds per sim second
(this process only: one thread of BLAS, as the orchestrator gives each node).
Start-up (imports, models) is not timed, as ``teleop bench timing`` counts a
graph's run from its first step. ``teleop bench timing --one-process`` runs
this right after the graph, in the same sitting, and prints the ratio of the
two RTFs (issue 17's "node-graph overhead").

A fall ends the run early; the line then says when.
"""

from __future__ import annotations

import argparse
import os
import time

# One BLAS thread, as in the graph's processes (orchestrator.run): set before numpy loads.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

RESULT_PREFIX = "one-process unilateral"


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``teleop bench one_process``."""
    ap = argparse.ArgumentParser(
        prog="teleop bench one_process", description=__doc__.split("\n")[0]
    )
    ap.add_argument("--scenario", default="walk_forward")
    ap.add_argument("--duration", type=float, default=5.0, help="sim seconds (default 5)")
    args = ap.parse_args(argv)
    if not args.duration > 0.0:
        ap.error(f"--duration must be > 0, got {args.duration}")
    from sim.unilateral import UnilateralLoop
    from sim.world import NS_PER_S

    loop = UnilateralLoop(args.scenario)
    world = loop.slave.world
    end_ns = world.t_ns + round(args.duration * NS_PER_S)
    start_ns = world.t_ns
    cpu0, wall0 = time.process_time(), time.perf_counter()
    fell_at = None
    while world.t_ns < end_ns:
        loop.cycle()
        if world.fallen:
            fell_at = world.t_ns / NS_PER_S
            break
    cpu_s, wall_s = time.process_time() - cpu0, time.perf_counter() - wall0
    sim_s = (world.t_ns - start_ns) / NS_PER_S
    fall = f"; fell at {fell_at:.2f} s" if fell_at is not None else ""
    print(
        f"{RESULT_PREFIX} ({args.scenario}), {sim_s:.2f} s sim in {wall_s:.1f} s wall "
        f"(RTF {sim_s / wall_s:.3f}), CPU {1000.0 * cpu_s / sim_s:.0f} ms / sim s{fall}",
        flush=True,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
