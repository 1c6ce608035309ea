"""The slave chain in one process, without DDS: scripted targets → IK/smoother → stabilizer → sim.

:class:`SlaveLoop` runs, every control period ``dt`` (2 ms = 2 physics steps),
exactly what the lockstep node graph runs, in the same order and with the
same core classes:

1. the sim's sensors at ``t`` (:meth:`sim.world.HumanoidWorld.sensors`);
2. the whole-body command stamped ``t``: scripted IK targets (:mod:`sim.motions`)
   through :class:`~tablis_teleop.core.stages.ik.IkStage` (what ``ik_smoother``
   runs);
3. :class:`~tablis_teleop.core.stages.stabilizer.StabilizerStage`, the command
   guard and the stabilizer (what ``slave_stabilizer`` runs);
4. the joint command applied and physics stepped to ``t + dt``.

So a scenario is fast and deterministic and its result is what the nodes
would do with zero transport delay. :func:`run_scenario` returns per-cycle
traces and summary metrics; :func:`push_threshold` bisects the largest
lateral pelvis impulse the robot survives.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from sim.motions import Motion, MotionConfig, make_motion
from sim.world import NS_PER_S, HumanoidWorld, WorldConfig
from tablis_teleop.core.kinematics.robot_model import RobotModel, load_robot
from tablis_teleop.core.kinematics.whole_body_ik import targets_from_posture
from tablis_teleop.core.stabilizer.command_guard import CommandGuardConfig
from tablis_teleop.core.stabilizer.stabilizer import StabilizerConfig
from tablis_teleop.core.stages.ik import IkStage
from tablis_teleop.core.stages.stabilizer import StabilizerStage
from tablis_teleop.core.types import WholeBodyCommand

CONTROL_PERIOD_S = 0.002


@dataclass
class Trace:
    """Per-cycle records of one run (arrays after :meth:`finish`)."""

    t_s: list[float] = field(default_factory=list)
    zmp_ref_m: list[np.ndarray] = field(default_factory=list)
    zmp_measured_m: list[np.ndarray] = field(default_factory=list)
    zmp_valid: list[bool] = field(default_factory=list)
    zmp_margin_m: list[float] = field(default_factory=list)
    com_ref_m: list[np.ndarray] = field(default_factory=list)
    com_true_m: list[np.ndarray] = field(default_factory=list)
    dcm_error_m: list[np.ndarray] = field(default_factory=list)
    left_foot_height_m: list[float] = field(default_factory=list)
    stabilizer_s: list[float] = field(default_factory=list)

    def finish(self) -> dict[str, np.ndarray]:
        """The records as numpy arrays."""
        return {k: np.asarray(v) for k, v in dataclasses.asdict(self).items()}


@dataclass(frozen=True)
class ScenarioResult:
    """Outcome of :func:`run_scenario`."""

    duration_s: float
    fallen: bool
    fall_time_s: float
    min_zmp_margin_m: float
    zmp_rms_error_m: float
    zmp_max_error_m: float
    wall_s: float
    stabilizer_p50_ms: float
    stabilizer_p99_ms: float
    rejected_commands: int
    trace: dict[str, np.ndarray]

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall second of the whole loop."""
        return self.duration_s / self.wall_s if self.wall_s > 0 else math.inf


class SlaveLoop:
    """World + IK pipeline + guard + stabilizer (see module docstring)."""

    def __init__(
        self,
        world_config: WorldConfig | None = None,
        stabilizer_config: StabilizerConfig | None = None,
        guard_config: CommandGuardConfig | None = None,
        robot: RobotModel | None = None,
        world: HumanoidWorld | None = None,
        control_period_s: float = CONTROL_PERIOD_S,
    ) -> None:
        world_config = world_config or WorldConfig()
        self.robot = robot if robot is not None else load_robot(world_config.robot)
        self.world = world if world is not None else HumanoidWorld(world_config, self.robot)
        self.dt = control_period_s
        self.period_ns = round(control_period_s * NS_PER_S)
        self.substeps = max(1, round(control_period_s / self.world.dt_s))
        self._stabilizer_config = stabilizer_config
        self._guard_config = guard_config
        self.ik = IkStage(self.robot, self.period_ns)
        self.stab = StabilizerStage(self.robot, self.period_ns, stabilizer_config, guard_config)
        self.initial_targets = targets_from_posture(self.robot, self.robot.q_initial)

    @property
    def pipeline(self):
        """The IK/smoother pipeline of the IK stage."""
        return self.ik.pipeline

    @property
    def guard(self):
        """The stabilizer stage's command guard."""
        return self.stab.guard

    @property
    def stabilizer(self):
        """The stabilizer of the stabilizer stage."""
        return self.stab.stabilizer

    @property
    def rejected_commands(self) -> int:
        """Whole-body commands the guard rejected."""
        return self.stab.command_rejections

    def reset(self, stabilizer_config: StabilizerConfig | None = None) -> None:
        """Everything back to the initial standing state (optionally new stabilizer gains)."""
        self.world.reset()
        if stabilizer_config is not None:
            self._stabilizer_config = stabilizer_config
        self.ik = IkStage(self.robot, self.period_ns)
        self.stab = StabilizerStage(self.robot, self.period_ns, self._stabilizer_config,
                                    self._guard_config)  # fmt: skip

    def cycle(
        self,
        motion: Motion,
        trace: Trace | None = None,
        command_filter: Callable[[WholeBodyCommand], WholeBodyCommand | None] | None = None,
    ) -> None:
        """One control period (see module docstring)."""
        world = self.world
        t_ns = world.t_ns
        sensors = world.sensors()
        targets = motion(t_ns / NS_PER_S, self.initial_targets)
        command = self.ik.cycle_ik(t_ns, targets).command
        if command_filter is not None and command is not None:
            command = command_filter(command)
        start = time.perf_counter()
        out = self.stab.cycle(sensors, command)
        elapsed = time.perf_counter() - start
        assert out.command is not None and out.result is not None  # sensors of our own sim
        world.set_joint_targets(
            out.command.positions_rad, out.command.velocities_radps, self.robot.joint_names
        )
        world.step(self.substeps)
        if trace is not None:
            truth = world.ground_truth()
            state = out.result.state
            trace.t_s.append(t_ns / NS_PER_S)
            trace.zmp_ref_m.append(state.zmp_ref_m)
            trace.zmp_measured_m.append(sensors.zmp_measured_m)
            trace.zmp_valid.append(sensors.zmp_measured_valid)
            trace.zmp_margin_m.append(truth.zmp_margin_m)
            trace.com_ref_m.append(state.com_ref_m)
            trace.com_true_m.append(truth.com_m)
            trace.dcm_error_m.append(state.dcm_error_m)
            trace.left_foot_height_m.append(float(world.frame_poses()["left_foot"].position_m[2]))
            trace.stabilizer_s.append(elapsed)


def run_scenario(
    loop: SlaveLoop,
    duration_s: float,
    motion: Motion | MotionConfig | None = None,
    events: list[tuple[float, Callable[[SlaveLoop], None]]] | None = None,
    stop_on_fall: bool = True,
    record: bool = True,
    metrics_from_s: float = 0.0,
    record_every: int = 1,
) -> ScenarioResult:
    """Run ``loop`` for ``duration_s`` of sim time from its current state.

    Args:
        loop: the chain (call :meth:`SlaveLoop.reset` first for a fresh start).
        duration_s: simulated time to run.
        motion: scripted targets (default: stand).
        events: ``(t_s, action(loop))`` pairs, each run once when sim time reaches ``t_s``.
        stop_on_fall: end early at a fall.
        record: keep the per-cycle trace (needed for the ZMP metrics).
        metrics_from_s: ZMP metrics ignore the cycles before this time (settling).
        record_every: keep one cycle in this many (the ground truth costs ~0.3 ms).

    """
    if motion is None:
        motion_fn = make_motion(MotionConfig())
    elif isinstance(motion, MotionConfig):
        motion_fn = make_motion(motion)
    else:
        motion_fn = motion
    pending = sorted(events or [], key=lambda e: e[0])
    trace = Trace() if record else None
    t_end_ns = loop.world.t_ns + round(duration_s * NS_PER_S)
    wall = time.perf_counter()
    cycle = 0
    while loop.world.t_ns < t_end_ns:
        while pending and loop.world.t_s >= pending[0][0]:
            pending.pop(0)[1](loop)
        loop.cycle(motion_fn, trace if cycle % record_every == 0 else None)
        cycle += 1
        if stop_on_fall and loop.world.fallen:
            break
    wall = time.perf_counter() - wall
    data = trace.finish() if trace is not None else {}
    truth = loop.world.ground_truth()
    margin = zmp_rms = zmp_max = math.nan
    p50 = p99 = math.nan
    if data:
        window = (data["t_s"] >= metrics_from_s) & data["zmp_valid"]
        if np.any(window):
            error = np.linalg.norm((data["zmp_measured_m"] - data["zmp_ref_m"])[window, :2], axis=1)
            zmp_rms = float(np.sqrt(np.mean(error**2)))
            zmp_max = float(error.max())
            margin = float(data["zmp_margin_m"][data["t_s"] >= metrics_from_s].min())
        times_ms = 1e3 * data["stabilizer_s"]
        p50, p99 = (float(np.percentile(times_ms, q)) for q in (50, 99))
    return ScenarioResult(
        duration_s=loop.world.t_s,
        fallen=truth.fallen,
        fall_time_s=truth.fall_time_s,
        min_zmp_margin_m=margin,
        zmp_rms_error_m=zmp_rms,
        zmp_max_error_m=zmp_max,
        wall_s=wall,
        stabilizer_p50_ms=p50,
        stabilizer_p99_ms=p99,
        rejected_commands=loop.rejected_commands,
        trace=data,
    )


def survives_push(
    loop: SlaveLoop,
    impulse_ns: float,
    stabilizer: StabilizerConfig,
    direction: tuple[float, float] = (0.0, 1.0),
    push_at_s: float = 1.0,
    push_duration_s: float = 0.1,
    observe_s: float = 3.0,
) -> bool:
    """Stand, push the pelvis with ``impulse_ns`` N·s horizontally, report whether it stays up."""
    loop.reset(stabilizer)
    d = np.array([*direction, 0.0])
    force = d / np.linalg.norm(d) * impulse_ns / push_duration_s

    def push(lp: SlaveLoop) -> None:
        lp.world.push(force, push_duration_s)

    result = run_scenario(loop, push_at_s + observe_s, events=[(push_at_s, push)], record=False)
    return not result.fallen


def push_threshold(
    loop: SlaveLoop,
    stabilizer: StabilizerConfig,
    low_ns: float = 0.0,
    high_ns: float = 120.0,
    resolution_ns: float = 2.0,
    **kwargs: float | tuple[float, float],
) -> float:
    """Largest impulse (N·s, within ``resolution_ns``) survived, by bisection on [low, high]."""
    if not survives_push(loop, low_ns, stabilizer, **kwargs):  # type: ignore[arg-type]
        return 0.0
    if survives_push(loop, high_ns, stabilizer, **kwargs):  # type: ignore[arg-type]
        return high_ns
    while high_ns - low_ns > resolution_ns:
        middle = 0.5 * (low_ns + high_ns)
        if survives_push(loop, middle, stabilizer, **kwargs):  # type: ignore[arg-type]
            low_ns = middle
        else:
            high_ns = middle
    return low_ns
