"""Benchmark: whole-body IK (1 LM iteration) + spline smoother per control cycle, vs pink.

Runs ``--cycles`` control cycles on a robot (default Talos) following a
moving target stream (both hands circling, COM swaying and bobbing, head
turning, feet fixed), times every cycle, and prints p50 / p99 / max in ms
with the tracking accuracy. In the same run, pink (``pin-pink``: FrameTasks
for the four end effectors, head and base, a ComTask and a PostureTask,
quadprog QP, joint-limit constraint) solves the same targets from the same
start, one ``solve_ik`` per cycle, costs set to ``sqrt(W_p)`` so both
minimise the same weighted error; the time and accuracy ratios are printed.

``--plot PATH`` writes a PNG of the two smoother regimes of thesis Fig 3.8:
a sudden hand-target jump followed at the joints' maximum average speed
along an inexact path, and a slow target tracked point to point.

Run: ``teleop bench ik`` or ``python -m tablis_teleop.benchmarks.ik``.
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from tablis_teleop.core.kinematics.robot_model import DEFAULT_ROBOT, RobotModel, load_robot
from tablis_teleop.core.kinematics.smoother import whole_body_smoother
from tablis_teleop.core.kinematics.whole_body_ik import (
    FrameTarget,
    IkConfig,
    IkTargets,
    WholeBodyIK,
    targets_from_posture,
)

DEFAULT_DT_S = 0.002


#: Initial COM height of Talos (m): the target stream is scaled by a robot's own over this.
REFERENCE_COM_HEIGHT_M = 0.88


def target_stream(robot: RobotModel, t_s: float, initial: IkTargets) -> IkTargets:
    """Moving whole-body targets at time ``t_s``: the benchmark's operator.

    For Talos: hands on 0.05 m circles at 0.5 Hz (0.16 m/s; left in the x-z
    plane, right horizontal), COM swaying ±0.05 m sideways at 0.3 Hz and
    dipping up to 0.06 m at 0.4 Hz, head yawing ±0.3 rad at 0.2 Hz, feet
    fixed. Distances scale with the robot's initial COM height.
    """
    assert initial.left_hand and initial.right_hand and initial.head
    assert initial.com_position_m is not None
    size = float(initial.com_position_m[2]) / REFERENCE_COM_HEIGHT_M
    phase = math.pi * t_s
    left = 0.05 * size * np.array([math.sin(phase), 0.0, 1.0 - math.cos(phase)])
    right = 0.05 * size * np.array([1.0 - math.cos(phase), math.sin(phase), 0.0])
    sway = size * np.array(
        [0.0, 0.05 * math.sin(0.6 * math.pi * t_s), -0.03 * (1 - math.cos(0.8 * math.pi * t_s))]
    )
    yaw = pin.exp3(np.array([0.0, 0.0, 0.3 * math.sin(0.4 * math.pi * t_s)]))
    return dataclasses.replace(
        initial,
        com_position_m=initial.com_position_m + sway,
        left_hand=FrameTarget(initial.left_hand.position_m + left, initial.left_hand.rotation),
        right_hand=FrameTarget(initial.right_hand.position_m + right, initial.right_hand.rotation),
        head=FrameTarget(None, yaw @ initial.head.rotation),
    )


@dataclass
class RunStats:
    """Per-cycle times (s) and tracking errors of one solver."""

    times_s: np.ndarray
    position_error_m: np.ndarray  # worst translation error over hands, feet, COM per cycle
    rotation_error_rad: np.ndarray  # worst rotation error over feet, hands per cycle
    final_position_m: float = math.nan
    final_rotation_rad: float = math.nan


def measure_errors(
    robot: RobotModel, q: np.ndarray, targets: IkTargets, data: pin.Data
) -> tuple[float, float]:
    """Worst translation (m) and rotation (rad) error of the 6-DOF end effectors and the COM."""
    com = pin.centerOfMass(robot.model, data, q, False)
    pin.updateFramePlacements(robot.model, data)
    assert targets.com_position_m is not None
    position = [float(np.linalg.norm(com - targets.com_position_m))]
    rotation = []
    for key in ("left_foot", "right_foot", "left_hand", "right_hand"):
        target = targets.frame(key)
        assert target is not None and target.position_m is not None
        placement = data.oMf[robot.frame_ids[key]]
        position.append(float(np.linalg.norm(placement.translation - target.position_m)))
        rotation.append(float(np.linalg.norm(pin.log3(placement.rotation.T @ target.rotation))))
    return max(position), max(rotation)


class PinkSolver:
    """Pink (QP-based differential IK) set up like our IK: same frames, weights matched to ``W_p``.

    Pink's task costs are gains on the error (squared in the QP), so each is
    ``sqrt`` of our ``W_p`` row weight; a PostureTask stands in for the joint
    references; joint limits through pink's ConfigurationLimit.
    """

    def __init__(self, robot: RobotModel, dt: float) -> None:
        import pink
        from pink.limits import ConfigurationLimit
        from pink.tasks import ComTask, FrameTask, PostureTask

        self._pink = pink
        self.dt = dt
        constraints = robot.config.constraints
        model = robot.model
        self.frame_tasks = {}
        for key in ("left_foot", "right_foot", "left_hand", "right_hand", "head", "base"):
            rows = getattr(constraints, key)
            cost = np.zeros(6)
            cost[list(rows.row_indices())] = np.sqrt(rows.weight_vector())
            frame = getattr(robot.config.frames, key)
            self.frame_tasks[key] = FrameTask(
                frame, position_cost=cost[:3], orientation_cost=cost[3:]
            )
        self.com_task = ComTask(cost=math.sqrt(constraints.com.weight_vector()[0]))
        posture = PostureTask(cost=math.sqrt(max(constraints.joint_reference.weight, 1e-12)))
        posture.set_target(robot.q_initial.copy())
        self.tasks = [*self.frame_tasks.values(), self.com_task, posture]
        self.limits = [ConfigurationLimit(model)]
        self.configuration = pink.Configuration(model, model.createData(), robot.q_initial.copy())

    def solve(self, targets: IkTargets) -> np.ndarray:
        """One ``solve_ik`` + integration toward ``targets``; returns the new configuration."""
        for key, task in self.frame_tasks.items():
            target = targets.frame(key)
            assert target is not None
            position = target.position_m if target.position_m is not None else np.zeros(3)
            task.set_target(pin.SE3(target.rotation, position))
        self.com_task.set_target(targets.com_position_m)
        velocity = self._pink.solve_ik(
            self.configuration, self.tasks, self.dt, solver="quadprog", limits=self.limits
        )
        self.configuration.integrate_inplace(velocity, self.dt)
        return np.asarray(self.configuration.q)


def run(
    robot: RobotModel, cycles: int, dt: float, iterations: int, with_pink: bool
) -> dict[str, RunStats]:
    """All solvers on the same target stream, interleaved cycle by cycle.

    Interleaving gives every solver the same machine load (2 shared cores).
    Returns stats for ``"ik"`` (our IK output), ``"ik+smoother"`` (the smoothed
    command; time = IK + smoother) and ``"pink"``.
    """
    ik = WholeBodyIK(robot, IkConfig(iterations_per_cycle=iterations))
    smoother = whole_body_smoother(robot)
    smoother.reset(robot.q_initial)
    pink_solver = PinkSolver(robot, dt) if with_pink else None
    initial = targets_from_posture(robot, robot.q_initial)
    data = robot.model.createData()
    q = robot.q_initial.copy()
    names = ["ik", "ik+smoother"] + (["pink"] if with_pink else [])
    times = {n: np.empty(cycles) for n in names}
    pos = {n: np.empty(cycles) for n in names}
    rot = {n: np.empty(cycles) for n in names}
    targets = initial
    q_pink = q
    for k in range(cycles):
        targets = target_stream(robot, k * dt, initial)
        start = time.perf_counter()
        q = ik.solve(q, targets).q
        middle = time.perf_counter()
        q_cmd = smoother.step(q, dt).q
        end = time.perf_counter()
        times["ik"][k] = middle - start
        times["ik+smoother"][k] = end - start
        pos["ik"][k], rot["ik"][k] = measure_errors(robot, q, targets, data)
        pos["ik+smoother"][k], rot["ik+smoother"][k] = measure_errors(robot, q_cmd, targets, data)
        if pink_solver is not None:
            start = time.perf_counter()
            q_pink = pink_solver.solve(targets)
            times["pink"][k] = time.perf_counter() - start
            pos["pink"][k], rot["pink"][k] = measure_errors(robot, q_pink, targets, data)
    stats = {n: RunStats(times[n], pos[n], rot[n]) for n in names}
    for _ in range(50):  # hold the last target: final accuracy
        q = ik.solve(q, targets).q
        q_cmd = smoother.step(q, dt).q
        if pink_solver is not None:
            q_pink = pink_solver.solve(targets)
    for name, q_final in (("ik", q), ("ik+smoother", q_cmd), ("pink", q_pink)):
        if name in stats:
            p, r = measure_errors(robot, q_final, targets, data)
            stats[name].final_position_m, stats[name].final_rotation_rad = p, r
    return stats


def _percentiles_ms(times_s: np.ndarray) -> tuple[float, float, float]:
    return (
        float(np.percentile(times_s, 50) * 1e3),
        float(np.percentile(times_s, 99) * 1e3),
        float(np.max(times_s) * 1e3),
    )


def _row(name: str, stats: RunStats) -> str:
    p50, p99, worst = _percentiles_ms(stats.times_s)
    return (
        f"{name:<28} {p50:8.3f} {p99:8.3f} {worst:8.3f}   "
        f"{np.mean(stats.position_error_m) * 1e3:8.3f} {np.max(stats.position_error_m) * 1e3:8.3f} "
        f"{np.degrees(np.max(stats.rotation_error_rad)):8.3f}   "
        f"{stats.final_position_m * 1e3:9.4f} {np.degrees(stats.final_rotation_rad):9.4f}"
    )


# --------------------------------------------------------------------------- Fig 3.8 plot


def _regime(
    robot: RobotModel,
    dt: float,
    duration_s: float,
    hand_offset: Callable[[float], np.ndarray],
    iterations: int,
) -> dict[str, np.ndarray]:
    """Hand target, IK hand and smoothed hand paths, and the normalised peak joint speed."""
    ik = WholeBodyIK(robot)
    smoother = whole_body_smoother(robot)
    smoother.reset(robot.q_initial)
    initial = targets_from_posture(robot, robot.q_initial)
    data = robot.model.createData()
    fid = robot.frame_ids["right_hand"]
    q = robot.q_initial.copy()
    assert initial.right_hand is not None and initial.right_hand.position_m is not None
    out: dict[str, list[object]] = {"t": [], "target": [], "ik": [], "smoothed": [], "speed": []}
    for k in range(int(duration_s / dt)):
        t = k * dt
        hand = FrameTarget(
            initial.right_hand.position_m + hand_offset(t), initial.right_hand.rotation
        )
        q = ik.solve(q, dataclasses.replace(initial, right_hand=hand), iterations).q
        state = smoother.step(q, dt)
        pin.framesForwardKinematics(robot.model, data, q)
        ik_hand = data.oMf[fid].translation.copy()
        pin.framesForwardKinematics(robot.model, data, state.q)
        out["t"].append(t)
        out["target"].append(hand.position_m)
        out["ik"].append(ik_hand)
        out["smoothed"].append(data.oMf[fid].translation.copy())
        out["speed"].append(float(np.max(np.abs(state.qd_average[6:]) / robot.v_avg_tangent[6:])))
    return {key: np.array(value) for key, value in out.items()}


def plot_fig_3_8(robot: RobotModel, path: str, dt: float, iterations: int = 1) -> None:
    """Write the two smoother regimes of thesis Fig 3.8 to ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def jump(t: float) -> np.ndarray:
        return np.array([0.25, 0.0, 0.25]) if t >= 0.1 else np.zeros(3)

    def slow(t: float) -> np.ndarray:
        s = min(t / 2.0, 1.0)  # 0.18 m in 2 s along a quarter circle
        return 0.25 * np.array(
            [math.sin(0.5 * math.pi * s), 0.0, 1.0 - math.cos(0.5 * math.pi * s)]
        )

    regimes = [
        ("sudden jump: max speed, inexact path", _regime(robot, dt, 1.2, jump, iterations)),
        ("slow target: point-to-point", _regime(robot, dt, 2.4, slow, iterations)),
    ]
    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    for column, (title, r) in enumerate(regimes):
        ax = axes[0, column]
        ax.plot(r["target"][:, 0], r["target"][:, 2], "k--", label="hand target")
        ax.plot(r["ik"][:, 0], r["ik"][:, 2], "C0", label="IK output")
        ax.plot(r["smoothed"][:, 0], r["smoothed"][:, 2], "C1", label="smoothed (commanded)")
        ax.plot(r["smoothed"][::25, 0], r["smoothed"][::25, 2], "C1.", ms=4)
        ax.set(title=title, xlabel="hand x [m]", ylabel="hand z [m]", aspect="equal")
        ax.legend(fontsize=8)
        ax = axes[1, column]
        error = np.linalg.norm(r["smoothed"] - r["ik"], axis=1) * 1e3
        ax.plot(r["t"], r["speed"], "C2", label="max_i |Δq_i / Δt| / V_avg,i")
        ax.set(xlabel="time [s]", ylabel="joint speed / V_avg")
        twin = ax.twinx()
        twin.plot(r["t"], error, "C3", label="|hand smoothed − IK output| [mm]")
        twin.set_ylabel("hand lag behind IK [mm]")
        ax.legend(loc="lower left", fontsize=8)
        twin.legend(loc="lower right", fontsize=8)
    fig.suptitle(
        f"Spline smoother regimes (thesis Fig 3.8): {robot.config.name}, dt = {dt * 1e3:g} ms, "
        f"{iterations} LM iteration(s) per cycle"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# --------------------------------------------------------------------------- main


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark; returns 0 (1 if our p99 misses the 1 ms target)."""
    parser = argparse.ArgumentParser(prog="teleop bench ik", description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--robot", default=DEFAULT_ROBOT, help=f"robot name or YAML path (default {DEFAULT_ROBOT})"
    )
    parser.add_argument("--cycles", type=int, default=3000, help="control cycles (default 3000)")
    parser.add_argument(
        "--dt", type=float, default=DEFAULT_DT_S, help="control period in s (default 0.002)"
    )
    parser.add_argument(
        "--iterations", type=int, default=1, help="LM iterations per cycle (default 1)"
    )
    parser.add_argument("--no-pink", action="store_true", help="skip the pink comparison")
    parser.add_argument(
        "--plot", metavar="PATH", help="write the Fig 3.8 smoother regimes PNG here"
    )
    parser.add_argument(
        "--no-gc", action="store_true", help="disable the garbage collector while timing"
    )
    args = parser.parse_args(argv)

    robot = load_robot(args.robot)
    if args.no_gc:
        gc.disable()
    run(robot, 100, args.dt, args.iterations, with_pink=not args.no_pink)  # warm-up
    stats = run(robot, args.cycles, args.dt, args.iterations, with_pink=not args.no_pink)
    gc.enable()

    print(
        f"robot {robot.config.name}: {robot.n_joints} joints + 6 base DOF, "
        f"{WholeBodyIK(robot).n_rows} constraint rows; {args.cycles} cycles at "
        f"dt = {args.dt * 1e3:g} ms, {args.iterations} LM iteration(s) per cycle; "
        "errors against each cycle's target"
    )
    print(
        f"{'':<28} {'p50':>8} {'p99':>8} {'max':>8}   "
        f"{'mean e_p':>8} {'max e_p':>8} {'max e_R':>8}   {'final e_p':>9} {'final e_R':>9}"
    )
    print(
        f"{'':<28} {'[ms]':>8} {'[ms]':>8} {'[ms]':>8}   {'[mm]':>8} {'[mm]':>8} {'[deg]':>8}   "
        f"{'[mm]':>9} {'[deg]':>9}"
    )
    print(_row("ours: IK (1 LM iteration)", stats["ik"]))
    print(_row("ours: IK + smoother", stats["ik+smoother"]))
    if "pink" in stats:
        pink_stats, ik_only = stats["pink"], stats["ik"]
        print(_row("pink (quadprog)", pink_stats))
        time_ratio = np.percentile(pink_stats.times_s, 50) / np.percentile(ik_only.times_s, 50)
        time_ratio_99 = np.percentile(pink_stats.times_s, 99) / np.percentile(ik_only.times_s, 99)
        accuracy_ratio = np.mean(pink_stats.position_error_m) / max(
            np.mean(ik_only.position_error_m), 1e-12
        )
        print(
            f"pink / ours (IK only): time x{time_ratio:.2f} (p50), x{time_ratio_99:.2f} (p99); "
            f"mean tracking error x{accuracy_ratio:.2f}"
        )
    _, p99, _ = _percentiles_ms(stats["ik+smoother"].times_s)
    verdict = "met" if p99 < 1.0 else "MISSED"
    print(f"target p99 < 1 ms per cycle (IK + smoother): {verdict} ({p99:.3f} ms)")
    if args.plot:
        plot_fig_3_8(robot, args.plot, args.dt, args.iterations)
        print(f"wrote {args.plot}")
    return 0 if p99 < 1.0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
