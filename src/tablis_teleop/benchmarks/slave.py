"""Benchmark: the slave robot — speed of sim + IK + stabilizer, and what the stabilizer buys.

Everything runs in one process without DDS (:mod:`sim.scenarios`, the same
core code the nodes call) unless ``--graph-s`` asks for the node graph too:

1. **speed**: real-time factor of the PyBullet world alone (1 kHz physics,
   sensors every 2 ms), and of the whole lockstep chain (scripted targets →
   IK + smoother + ZMP reference → command guard + stabilizer → sim) while
   standing; the stabilizer's per-cycle time (guard + stabilizer core)
   p50 / p99 / max, garbage collector frozen as in a real-time loop;
2. **stand** ``--stand-s`` seconds: fall, minimum ZMP margin inside the soles' hull;
3. **sway** ±0.08 m at 0.3 Hz through the IK, with and without the stabilizer:
   ZMP tracking error (rms, max) and margin;
4. **step**: one forward step with a slow COM shift;
5. **push**: largest lateral pelvis impulse (N·s, 0.1 s push) survived, with
   and without the stabilizer, side by side (bisection to ``--push-resolution``);
6. with ``--graph-s S``: ``teleop run --graph slave_sim --duration S`` (lockstep,
   one process per node) and its real-time factor from the sim's summary.

Run: ``teleop bench slave [--quick] [--robot NAME] [--graph-s 5]``; ``--robot``
picks ``config/robots/NAME.yaml`` (default talos) for every part. The motions'
amplitudes (sway ±0.08 m, step 0.10 m) are sized for Talos.
"""

from __future__ import annotations

import argparse
import gc
import re
import subprocess
import sys
import time
from collections.abc import Sequence

import numpy as np

from sim.motions import MotionConfig, step_phases
from sim.scenarios import SlaveLoop, push_threshold, run_scenario
from sim.world import HumanoidWorld, WorldConfig
from tablis_teleop.core.kinematics.robot_model import DEFAULT_ROBOT
from tablis_teleop.core.stabilizer.stabilizer import StabilizerConfig
from tablis_teleop.paths import TELEOP

ON = StabilizerConfig()
OFF = StabilizerConfig(enabled=False)


def _sim_alone(seconds: float, world_config: WorldConfig) -> float:
    world = HumanoidWorld(world_config)
    start = time.perf_counter()
    cycles = round(seconds / 0.002)
    for _ in range(cycles):
        world.step(2)
        world.sensors()
    wall = time.perf_counter() - start
    world.close()
    return seconds / wall


def _graph_rtf(seconds: float, robot: str) -> str:
    teleop = TELEOP
    result = subprocess.run(
        [str(teleop), "run", "--graph", "slave_sim", "--robot", robot,
         "--duration", f"{seconds:g}"],
        capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL,
    )  # fmt: skip
    match = re.search(r"summary: (sim .*)", result.stdout + result.stderr)
    return match.group(1) if match else f"no summary (exit {result.returncode})"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark and print its tables."""
    parser = argparse.ArgumentParser(prog="teleop bench slave", description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="shorter runs, coarser push search")
    parser.add_argument("--stand-s", type=float, default=None, help="stand duration (s)")
    parser.add_argument("--push-resolution", type=float, default=None, help="N s")
    parser.add_argument("--graph-s", type=float, default=0.0, help="also run the node graph")
    parser.add_argument(
        "--robot", default=DEFAULT_ROBOT, help=f"config/robots/NAME.yaml (default {DEFAULT_ROBOT})"
    )
    args = parser.parse_args(list(argv) if argv is not None else None)
    stand_s = args.stand_s if args.stand_s is not None else (10.0 if args.quick else 60.0)
    resolution = args.push_resolution or (4.0 if args.quick else 1.0)

    print("== speed (one process, lockstep, no DDS)")
    world_config = WorldConfig(robot=args.robot)
    print(f"  sim alone (1 kHz physics + sensors every 2 ms): RTF "
          f"{_sim_alone(5.0, world_config):.2f}")  # fmt: skip
    loop = SlaveLoop(world_config)
    gc.collect()
    gc.freeze()  # a control loop keeps its heap still; collections would dominate p99
    gc.disable()
    try:
        loop.reset(ON)
        stand = run_scenario(loop, stand_s, metrics_from_s=0.2, record_every=1)
    finally:
        gc.enable()
        gc.unfreeze()
    times_ms = 1e3 * stand.trace["stabilizer_s"]
    print(f"  sim + IK/smoother + guard/stabilizer: RTF {stand.real_time_factor:.2f} "
          f"(incl. per-cycle ground truth for the metrics)")  # fmt: skip
    print(f"  stabilizer per cycle (guard + core, {len(times_ms)} cycles): p50 "
          f"{np.percentile(times_ms, 50):.3f} ms, p99 {np.percentile(times_ms, 99):.3f} ms, "
          f"max {times_ms.max():.3f} ms (target p99 < 0.5 ms)")  # fmt: skip

    print(f"== stand {stand_s:g} s with the stabilizer")
    margin_mm, rms_mm = stand.min_zmp_margin_m * 1e3, stand.zmp_rms_error_m * 1e3
    print(f"  fallen: {stand.fallen}; measured ZMP >= {margin_mm:.1f} mm inside the soles' hull "
          f"at every cycle; ZMP error rms {rms_mm:.1f} mm")  # fmt: skip

    print("== lateral COM sway ±0.08 m at 0.3 Hz through the IK (8 s)")
    print(f"  {'stabilizer':10s} {'fallen':>6s} {'ZMP rms mm':>10s} {'ZMP max mm':>10s} "
          f"{'margin mm':>9s}")  # fmt: skip
    motion = MotionConfig(name="sway")
    for name, config in (("on", ON), ("off", OFF)):
        loop.reset(config)
        r = run_scenario(loop, 8.0, motion, metrics_from_s=0.5)
        print(f"  {name:10s} {r.fallen!s:>6s} {r.zmp_rms_error_m * 1e3:10.1f} "
              f"{r.zmp_max_error_m * 1e3:10.1f} {r.min_zmp_margin_m * 1e3:9.1f}")  # fmt: skip

    print("== single step (COM shift 3 s, left foot 0.05 m up, 0.10 m forward)")
    step = MotionConfig(name="step")
    for name, config in (("on", ON), ("off", OFF)):
        loop.reset(config)
        r = run_scenario(loop, step_phases(step)["end"] + 1.0, step, metrics_from_s=0.5)
        landed = loop.world.frame_poses()["left_foot"].position_m
        print(f"  stabilizer {name}: fallen {r.fallen} (at {r.fall_time_s:.2f} s), swing foot up "
              f"{r.trace['left_foot_height_m'].max() * 1e3:.0f} mm, landed at "
              f"({landed[0]:.3f}, {landed[1]:.3f}) m, min ZMP margin "
              f"{r.min_zmp_margin_m * 1e3:.1f} mm")  # fmt: skip

    print(f"== push recovery: largest lateral impulse at the pelvis survived (0.1 s push, "
          f"±{resolution / 2:g} N s)")  # fmt: skip
    print(f"  {'direction':10s} {'with stabilizer':>16s} {'without':>10s}")
    directions = {"left (+y)": (0.0, 1.0)}
    if not args.quick:
        directions["right (-y)"] = (0.0, -1.0)
    for label, direction in directions.items():
        with_ns = push_threshold(loop, ON, resolution_ns=resolution, direction=direction)
        without_ns = push_threshold(loop, OFF, resolution_ns=resolution, direction=direction)
        print(f"  {label:10s} {with_ns:13.1f} Ns {without_ns:7.1f} Ns")
    loop.world.close()

    if args.graph_s > 0:
        print(f"== node graph slave_sim, lockstep, {args.graph_s:g} s of sim time")
        print(f"  {_graph_rtf(args.graph_s, args.robot)}")
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
