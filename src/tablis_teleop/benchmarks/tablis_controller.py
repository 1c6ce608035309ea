"""Benchmark: TABLIS controller cycle time at 1 kHz (target p99 < 0.5 ms).

Replays the joint states of 10 steps of virtual-floor walking (recorded once
from the in-process scenario: PyBullet TABLIS + virtual operator) through a
fresh :class:`~tablis_teleop.core.haptics.controller.HapticController`, paced
at 1 kHz of wall time, with the slave feedback live (a 500 Hz wrench
stream) so every term of Eq 5.1 is computed. Times per cycle:

* ``core``: ``HapticController.step`` — what the node calls;
* ``node work``: core + the node's message conversions (JointState in, the
  torque JointState out every cycle, MasterState every 2 and HapticState every
  10 cycles, as the node's defaults) without DDS.

Both wall time (the latency, which on a shared machine includes preemption
by other processes) and the thread's CPU time (the cost) are reported, with
the load average at the start; the verdict is on the core's wall-time p99.

Run: ``teleop bench tablis_controller [--cycles N] [--no-pace] [--no-gc]``.
"""

from __future__ import annotations

import argparse
import gc
import os
import time
from collections.abc import Sequence

import numpy as np


def _percentiles_ms(times_s: np.ndarray) -> tuple[float, float, float]:
    ms = np.asarray(times_s) * 1e3
    return float(np.percentile(ms, 50)), float(np.percentile(ms, 99)), float(ms.max())


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark; returns 0 (1 if the core's p99 misses 0.5 ms)."""
    parser = argparse.ArgumentParser(
        prog="teleop bench tablis_controller", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--cycles", type=int, default=10000, help="cycles to time (default 10000)")
    parser.add_argument("--no-pace", action="store_true", help="run back to back, not at 1 kHz")
    parser.add_argument("--no-gc", action="store_true", help="disable the garbage collector")
    args = parser.parse_args(argv)

    from sensor_msgs.msg import JointState

    from sim.tablis.intents import WalkIntent
    from sim.tablis.model import load_tablis
    from sim.tablis.scenario import home_pose, joint_thermal, run_scenario
    from tablis_teleop.conversions import header, to_msg
    from tablis_teleop.core.haptics.controller import HapticController
    from tablis_teleop.core.types import LimbWrench, LimbWrenches

    tablis = load_tablis()
    intent = WalkIntent(home_pose(tablis), steps=10, step_length_m=0.2)
    log = run_scenario(intent, tablis=tablis)
    q_all, dt = log.array("q_rad"), 1e-3
    v_all = np.gradient(q_all, dt, axis=0)
    names = list(tablis.joint_names)
    hand = LimbWrench(force_world_n=np.array([0.0, 5.0, -20.0]), in_contact=True)

    def run_once(controller: HapticController, with_node_work: bool) -> tuple[np.ndarray, ...]:
        times = np.empty(args.cycles)
        cpu = np.empty(args.cycles)
        next_tick = time.perf_counter()
        for k in range(args.cycles):
            i = k % len(q_all)
            t = k * dt
            if k % 2 == 0:
                controller.set_slave_wrenches(
                    LimbWrenches(round(t * 1e9), hand, hand, LimbWrench(), LimbWrench())
                )
            if not args.no_pace:
                next_tick += dt
                while time.perf_counter() < next_tick:
                    pass
            t0, c0 = time.perf_counter(), time.thread_time()
            if with_node_work:
                msg = JointState(header=header(round(t * 1e9)), name=names)
                msg.position, msg.velocity = q_all[i].tolist(), v_all[i].tolist()
                q, v = np.asarray(msg.position), np.asarray(msg.velocity)
            else:
                q, v = q_all[i], v_all[i]
            out = controller.step(t, dt, q, v)
            if with_node_work:
                cmd = JointState(header=header(round(t * 1e9)), name=names)
                cmd.effort = out.tau_total_nm.tolist()
                if k % 2 == 0:
                    to_msg(out.master)
                if k % 10 == 0:
                    to_msg(out.haptic)
            times[k] = time.perf_counter() - t0
            cpu[k] = time.thread_time() - c0
        return times, cpu

    load = os.getloadavg()
    if args.no_gc:
        gc.disable()
    results = {}
    for label, node_work in (
        ("core (HapticController.step)", False),
        ("node work (core + msg conversions)", True),
    ):
        controller = HapticController(tablis.master, thermal=joint_thermal(tablis))
        results[label] = run_once(controller, node_work)
    gc.enable()
    pace = "back to back" if args.no_pace else "paced at 1 kHz"
    print(
        f"TABLIS controller, 27 joints, {args.cycles} cycles {pace} over a 10-step walk "
        "with live slave feedback"
    )
    print(f"load average at start: {load[0]:.2f} (2 cores)")
    print(
        f"{'':<36} {'wall p50':>9} {'p99':>7} {'max':>7} {'> 1 ms':>7}   "
        f"{'cpu p50':>8} {'p99':>7}  [ms]"
    )
    for label, (times, cpu) in results.items():
        p50, p99, worst = _percentiles_ms(times)
        c50, c99, _ = _percentiles_ms(cpu)
        late = int((times > 1e-3).sum())
        print(f"{label:<36} {p50:9.3f} {p99:7.3f} {worst:7.3f} {late:7d}   {c50:8.3f} {c99:7.3f}")
    _, p99, _ = _percentiles_ms(results["core (HapticController.step)"][0])
    verdict = "met" if p99 < 0.5 else "MISSED"
    print(f"target p99 < 0.5 ms per cycle (core): {verdict} ({p99:.3f} ms)")
    return 0 if p99 < 0.5 else 1


if __name__ == "__main__":
    raise SystemExit(main())
