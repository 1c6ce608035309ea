"""Balance-assist benchmark: per-cycle time of ``BalanceAssist.step`` and the thesis Fig 3.4 plot.

Usage::

    python -m tablis_teleop.benchmarks.balance [--seconds 60] [--seed 1] [--fig3-4 out.png]

The timing run feeds a long random operator stream (square waves, spirals,
jumps, both feet lifted at once, random foot placements) at 500 Hz through the
pure core with a kinematic plant (the robot follows the assisted COM exactly;
its ZMP is the LIPM ZMP of that COM by a 2-frame backward difference, as the
IK/smoother would report) and prints p50/p99/max of the step time. Target:
p99 < 0.3 ms.

``--fig3-4 PATH`` runs the Fig 3.4 scenario (spiral COM input while the right
foot steps forward) and writes the COM, DCM, CCM and ZMP trajectories with the
PSR outlines as they update.

The stream helpers are also used by the unit tests, so the figure and the
assertions see the same scenario.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from tablis_teleop.core.balance.assist import BalanceAssist, BalanceConfig, BalanceStateData
from tablis_teleop.core.balance.lipm import zmp_from_com
from tablis_teleop.core.balance.workspace import quat_from_yaw
from tablis_teleop.core.types import Pose, WholeBodyTargets

DT_S = 0.002
COM_HEIGHT_M = 0.9
FOOT_Y_M = 0.1
STANDING_FORCE_N = 400.0


def make_targets(
    com_m: Sequence[float],
    right_foot_m: Sequence[float],
    left_foot_m: Sequence[float],
    right_force_n: float = STANDING_FORCE_N,
    left_force_n: float = STANDING_FORCE_N,
    com_yaw_rad: float = 0.0,
    right_foot_yaw_rad: float = 0.0,
    left_foot_yaw_rad: float = 0.0,
) -> WholeBodyTargets:
    """Operator targets with hands and head at a fixed pose relative to the COM."""
    cx, cy, cz = com_m
    return WholeBodyTargets(
        stamp_ns=0,
        seq=0,
        com=Pose.of(com_m, quat_from_yaw(com_yaw_rad)),
        head=Pose.of((cx, cy, cz + 0.6)),
        left_hand=Pose.of((cx + 0.3, cy + 0.3, cz + 0.1)),
        right_hand=Pose.of((cx + 0.3, cy - 0.3, cz + 0.1)),
        left_foot=Pose.of(left_foot_m, quat_from_yaw(left_foot_yaw_rad)),
        right_foot=Pose.of(right_foot_m, quat_from_yaw(right_foot_yaw_rad)),
        left_foot_force_n=left_force_n,
        right_foot_force_n=right_force_n,
    )


@dataclass(frozen=True)
class Segment:
    """A piece of operator motion.

    Attributes:
        kind: ``square`` (COM y square wave, the foot opposite the COM lifted),
            ``spiral`` (COM spiral), ``jump`` (COM, feet and forces jump to
            random values at ``frequency_hz``), ``both_lift`` (both operator
            feet lifted while the COM sways).
        duration_s: length of the segment.
        amplitude_m: COM excursion (m).
        frequency_hz: rate of the motion.
        foot_height_m: operator swing height.
        step_m: forward/backward foot displacement while lifted.
        seed: random seed of ``jump`` segments.

    """

    kind: str
    duration_s: float
    amplitude_m: float = 0.09
    frequency_hz: float = 0.5
    foot_height_m: float = 0.1
    step_m: float = 0.0
    seed: int = 0


def segment_targets(segment: Segment, t_s: float, dt_s: float = DT_S) -> Iterator[WholeBodyTargets]:
    """Operator samples of ``segment`` every ``dt_s``; ``t_s`` is only used for phases."""
    n = max(1, round(segment.duration_s / dt_s))
    rng = np.random.default_rng(segment.seed)
    jump_period = max(1, round(1.0 / max(segment.frequency_hz, 1e-3) / dt_s))
    held = None
    for k in range(n):
        tau = k * dt_s
        phase = 2.0 * math.pi * segment.frequency_hz * tau
        if segment.kind == "square":
            side = 1.0 if math.sin(phase) >= 0.0 else -1.0
            com = (0.0, side * segment.amplitude_m, COM_HEIGHT_M)
            right_up, left_up = side > 0.0, side < 0.0
            lift_r = segment.foot_height_m if right_up else 0.0
            lift_l = segment.foot_height_m if left_up else 0.0
            yield make_targets(
                com,
                (segment.step_m if right_up else 0.0, -FOOT_Y_M, lift_r),
                (segment.step_m if left_up else 0.0, FOOT_Y_M, lift_l),
                0.0 if right_up else STANDING_FORCE_N,
                0.0 if left_up else STANDING_FORCE_N,
            )
        elif segment.kind == "spiral":
            radius = segment.amplitude_m * (0.2 + 0.8 * tau / segment.duration_s)
            com = (radius * math.cos(phase), radius * math.sin(phase), COM_HEIGHT_M)
            yield make_targets(com, (0.0, -FOOT_Y_M, 0.0), (0.0, FOOT_Y_M, 0.0))
        elif segment.kind == "both_lift":
            com = (0.0, segment.amplitude_m * math.sin(phase), COM_HEIGHT_M)
            h = segment.foot_height_m
            yield make_targets(
                com, (segment.step_m, -FOOT_Y_M, h), (-segment.step_m, FOOT_Y_M, h), 0.0, 0.0
            )
        elif segment.kind == "jump":
            if held is None or k % jump_period == 0:
                a = segment.amplitude_m
                held = make_targets(
                    (rng.uniform(-3 * a, 3 * a), rng.uniform(-3 * a, 3 * a), rng.uniform(0.6, 1.0)),
                    (rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.2), rng.uniform(-0.2, 0.7)),
                    (rng.uniform(-0.4, 0.4), rng.uniform(-0.2, 0.4), rng.uniform(-0.2, 0.7)),
                    float(rng.choice([0.0, 35.0, STANDING_FORCE_N])),
                    float(rng.choice([0.0, 35.0, STANDING_FORCE_N])),
                    com_yaw_rad=rng.uniform(-0.5, 0.5),
                    right_foot_yaw_rad=rng.uniform(-1.0, 1.0),
                    left_foot_yaw_rad=rng.uniform(-1.0, 1.0),
                )
            yield held
        else:
            raise ValueError(f"unknown segment kind {segment.kind!r}")


def stream(segments: Sequence[Segment], dt_s: float = DT_S) -> Iterator[WholeBodyTargets]:
    """Concatenate the segments; every stream starts with 0.2 s of standing still."""
    for _ in range(round(0.2 / dt_s)):
        yield make_targets((0.0, 0.0, COM_HEIGHT_M), (0.0, -FOOT_Y_M, 0.0), (0.0, FOOT_Y_M, 0.0))
    t = 0.0
    for segment in segments:
        yield from segment_targets(segment, t, dt_s)
        t += segment.duration_s


def random_segments(rng: np.random.Generator, duration_s: float) -> list[Segment]:
    """Random mixture of every segment kind, about ``duration_s`` long."""
    segments: list[Segment] = []
    total = 0.0
    kinds = ("square", "spiral", "jump", "both_lift")
    while total < duration_s:
        seg = Segment(
            kind=str(rng.choice(kinds)),
            duration_s=float(rng.uniform(0.5, 4.0)),
            amplitude_m=float(rng.uniform(0.02, 0.2)),
            frequency_hz=float(rng.uniform(0.1, 3.0)),
            foot_height_m=float(rng.uniform(0.0, 0.6)),
            step_m=float(rng.uniform(-0.3, 0.3)),
            seed=int(rng.integers(1 << 31)),
        )
        segments.append(seg)
        total += seg.duration_s
    return segments


@dataclass
class KinematicRun:
    """Outputs and states of :func:`run_kinematic`, and the step times (s).

    ``step_times_s`` is wall time; ``step_cpu_times_s`` the thread's CPU time,
    which preemption by other processes on a shared machine does not inflate.
    """

    outputs: list[WholeBodyTargets]
    states: list[BalanceStateData]
    inputs: list[WholeBodyTargets]
    step_times_s: list[float]
    step_cpu_times_s: list[float]


def run_kinematic(
    assist: BalanceAssist,
    samples: Iterator[WholeBodyTargets] | Sequence[WholeBodyTargets],
    dt_s: float = DT_S,
    feed_zmp: bool = True,
    keep: bool = True,
) -> KinematicRun:
    """Run the core with a kinematic plant: the robot's COM is the assisted COM.

    The smoothed-command ZMP fed back is the LIPM ZMP of the assisted COM,
    ``p − p̈/ω²`` with a 2-frame backward difference (what the IK/smoother
    reports for a perfect tracker), one cycle late like the real chain.
    """
    run = KinematicRun([], [], [], [], [])
    history: list[np.ndarray] = []
    zmp_ref = None
    for k, targets in enumerate(samples):
        c0, t0 = time.thread_time_ns(), time.perf_counter_ns()
        output, state = assist.step(k * dt_s, dt_s, targets, zmp_ref if feed_zmp else None)
        t1, c1 = time.perf_counter_ns(), time.thread_time_ns()
        run.step_times_s.append((t1 - t0) * 1e-9)
        run.step_cpu_times_s.append((c1 - c0) * 1e-9)
        history.append(output.com.position_m[:2].copy())
        if len(history) >= 3:
            acc = (history[-1] - 2.0 * history[-2] + history[-3]) / (dt_s * dt_s)
            zmp_ref = zmp_from_com(history[-1], acc, state.omega_radps)
            history.pop(0)
        if keep:
            run.outputs.append(output)
            run.states.append(state)
            run.inputs.append(targets)
    return run


def fig3_4_samples(dt_s: float = DT_S) -> list[WholeBodyTargets]:
    """Thesis Fig 3.4 scenario: coiled COM input while the right foot steps forward.

    0-12 s: the COM input spirals (0.2 Hz) with a radius growing from 0.03 to
    0.22 m, so the outer turns leave the PSR; its centre follows the middle of
    the feet. 5.6-7.4 s: the operator lifts the right foot (0.06 m) and moves
    it 0.15 m forward (5.8-7.0 s), timed while the spiral passes over the left
    foot, then puts it down.
    """
    samples = []
    duration_s, step_m = 12.0, 0.15
    lift_s, land_s, move_s, moved_s = 5.6, 7.4, 5.8, 7.0
    for k in range(round(duration_s / dt_s)):
        t = k * dt_s
        progress = min(max((t - move_s) / (moved_s - move_s), 0.0), 1.0)
        foot_x = step_m * 0.5 * (1.0 - math.cos(math.pi * progress))
        lifted = lift_s <= t < land_s
        height = 0.06 * math.sin(math.pi * (t - lift_s) / (land_s - lift_s)) if lifted else 0.0
        radius = 0.03 + 0.19 * t / duration_s
        phase = 2.0 * math.pi * 0.2 * t
        com = (0.5 * foot_x + radius * math.cos(phase), radius * math.sin(phase), COM_HEIGHT_M)
        samples.append(
            make_targets(
                com,
                (foot_x, -FOOT_Y_M, height),
                (0.0, FOOT_Y_M, 0.0),
                right_force_n=0.0 if lifted else STANDING_FORCE_N,
            )
        )
    return samples


def plot_fig3_4(run: KinematicRun, path: str, dt_s: float = DT_S) -> None:
    """Write the Fig 3.4-like figure: trajectories in XY with the PSR outlines over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    com_in = np.array([s.com_input_xy for s in run.states])
    com = np.array([s.com_m[:2] for s in run.states])
    dcm = np.array([s.dcm_xy for s in run.states])
    ext = np.array([s.extended_dcm_xy for s in run.states])
    ccm = np.array([s.ccm_xy for s in run.states])
    history = com
    acc = np.zeros_like(history)
    acc[2:] = (history[2:] - 2.0 * history[1:-1] + history[:-2]) / (dt_s * dt_s)
    omega = np.array([s.omega_radps for s in run.states])[:, None]
    zmp = history - acc / omega**2
    fig, (ax, ax_t) = plt.subplots(1, 2, figsize=(13, 6), gridspec_kw={"width_ratios": [1.1, 1]})
    # PSR outlines: the first, the last and a few while it changes.
    keys = [s.psr_polygon_xy.round(5).tobytes() for s in run.states]
    changes = [k for k in range(1, len(keys)) if keys[k] != keys[k - 1]]
    picked = changes[:: max(1, len(changes) // 8)]
    for k in picked:
        poly = np.vstack([run.states[k].psr_polygon_xy, run.states[k].psr_polygon_xy[:1]])
        ax.plot(poly[:, 0], poly[:, 1], color="0.65", lw=0.7)
    first = np.vstack([run.states[0].psr_polygon_xy, run.states[0].psr_polygon_xy[:1]])
    ax.plot(first[:, 0], first[:, 1], color="k", lw=1.0, ls=":", label="PSR (start)")
    last = np.vstack([run.states[-1].psr_polygon_xy, run.states[-1].psr_polygon_xy[:1]])
    ax.plot(last[:, 0], last[:, 1], color="k", lw=1.5, label="PSR (end)")
    ax.plot(com_in[:, 0], com_in[:, 1], color="0.7", lw=0.8, ls="--", label="input COM")
    ax.plot(zmp[2:, 0], zmp[2:, 1], color="tab:purple", lw=0.4, alpha=0.5, label="ZMP (from COM)")
    ax.plot(ccm[:, 0], ccm[:, 1], color="tab:green", lw=0.8, label="CCM")
    ax.plot(ext[:, 0], ext[:, 1], color="tab:red", lw=0.8, label="extended DCM")
    ax.plot(dcm[:, 0], dcm[:, 1], color="tab:orange", lw=0.6, ls=":", label="DCM")
    ax.plot(com[:, 0], com[:, 1], color="tab:blue", lw=1.5, label="modified COM")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("Fig 3.4: spiral COM input, right foot steps forward")
    ax.legend(loc="upper left", fontsize=7)
    t = np.arange(len(run.states)) * dt_s
    ax_t.plot(t, [s.dcm_margin_m for s in run.states], color="tab:red", label="ext. DCM margin")
    ax_t.plot(t, [s.ccm_margin_m for s in run.states], color="tab:green", label="CCM margin")
    ax_t.plot(t, [s.foot_height_m[0] for s in run.states], color="tab:blue", label="right foot z")
    ax_t.plot(
        t, [o.right_foot.position_m[0] for o in run.outputs], color="tab:cyan", label="right foot x"
    )
    ax_t.axhline(0.0, color="k", lw=0.5)
    ax_t.set_xlabel("t [s]")
    ax_t.set_ylabel("[m]")
    ax_t.set_title("margins inside the PSR (> 0: inside) and the stepping foot")
    ax_t.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the timing benchmark (and optionally write the Fig 3.4 figure); returns 0."""
    parser = argparse.ArgumentParser(
        prog="teleop bench balance", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--seconds", type=float, default=60.0, help="simulated seconds at 500 Hz")
    parser.add_argument("--seed", type=int, default=1, help="seed of the random operator stream")
    parser.add_argument("--fig3-4", dest="fig34", metavar="PATH", help="write the Fig 3.4 PNG here")
    args = parser.parse_args(argv)

    rng = np.random.default_rng(args.seed)
    assist = BalanceAssist(BalanceConfig())
    segments = random_segments(rng, args.seconds)
    run = run_kinematic(assist, stream(segments), keep=False)
    n = len(run.step_times_s) - 1  # the first cycle initialises
    print(f"BalanceAssist.step, {n} cycles ({args.seconds:.0f} s at 500 Hz, seed {args.seed})")
    for name, values in (("wall", run.step_times_s), ("cpu ", run.step_cpu_times_s)):
        ms = np.array(values[1:]) * 1e3
        p50, p99, worst = np.percentile(ms, 50), np.percentile(ms, 99), ms.max()
        print(f"  {name} p50 {p50:.3f} ms  p99 {p99:.3f} ms  max {worst:.3f} ms  (p99 target 0.3)")
    counters = assist.counters
    print(
        f"  cycles with COM limited {counters.com_limited}, output guard "
        f"{counters.output_guard_active}, swing step held {counters.swing_step_held}; "
        f"forced landings {counters.forced_landings}"
    )
    if args.fig34:
        fig_run = run_kinematic(BalanceAssist(BalanceConfig()), fig3_4_samples())
        plot_fig3_4(fig_run, args.fig34)
        worst_dcm = max(-s.dcm_margin_m for s in fig_run.states)
        worst_ccm = max(-s.ccm_margin_m for s in fig_run.states)
        print(
            f"Fig 3.4 written to {args.fig34}: min ext-DCM margin {-worst_dcm:.4f} m, "
            f"min CCM margin {-worst_ccm:.4f} m"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
