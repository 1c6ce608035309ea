"""The unilateral chain in one process: operator scenario -> tracker -> assist -> slave loop.

Exactly the per-cycle order of the lockstep node graph
(``config/graphs/unilateral.yaml``), with the same core classes the nodes
call, for long or swept experiments (thesis Fig 3.11-3.13 ablation):

1. sensors(t) of the sim;
2. the operator scenario sampled at t, through :class:`OperatorTracker`;
3. :class:`BalanceAssist` with the previous cycle's smoothed ZMP reference,
   the measured ZMP and foot contacts;
4. the IK/smoother pipeline, the command guard and the stabilizer of
   :class:`sim.scenarios.SlaveLoop`; physics stepped to t + 2 ms.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sim.scenarios import SlaveLoop, command_from_pipeline
from sim.world import NS_PER_S, WorldConfig
from tablis_teleop.core.balance.assist import BalanceAssist, BalanceConfig, MeasuredContacts
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.kinematics.whole_body_ik import ik_targets_from_whole_body_targets
from tablis_teleop.core.operator.scenarios import Scenario, scenario_from_file
from tablis_teleop.core.operator.tracker import OperatorTracker, TrackerConfig

# Talos soles (config/robots/talos.yaml; the robot layer of the balance_assist node).
TALOS_SOLE = {"sole_x_min_m": -0.105, "sole_x_max_m": 0.105, "sole_y_min_m": -0.065,
              "sole_y_max_m": 0.065}  # fmt: skip


@dataclass
class UnilateralTrace:
    """Per-cycle record of a run (sim time, feet, forces, fall)."""

    t_s: list[float] = field(default_factory=list)
    foot_height_m: list[tuple[float, float]] = field(default_factory=list)  # left, right (true)
    foot_fz_n: list[tuple[float, float]] = field(default_factory=list)
    com_y_m: list[float] = field(default_factory=list)
    input_com_y_m: list[float] = field(default_factory=list)
    fall_time_s: float | None = None


class UnilateralLoop:
    """Scenario + tracker + assist on top of a :class:`SlaveLoop` (see module docstring)."""

    def __init__(self, scenario: str | Scenario, limit_mode: str = "dcm_ccm_lpf",
                 world_config: WorldConfig | None = None) -> None:  # fmt: skip
        self.slave = SlaveLoop(world_config)
        self.scenario = scenario_from_file(scenario) if isinstance(scenario, str) else scenario
        self.tracker = OperatorTracker(self.slave.initial_targets, TrackerConfig())
        self.assist = BalanceAssist(BalanceConfig(**TALOS_SOLE))
        self.assist.set_limit_mode(limit_mode)
        self._zmp_ref: np.ndarray | None = None
        self._last_t: float | None = None

    def cycle(self, trace: UnilateralTrace | None = None) -> None:
        """One 2 ms control period."""
        slave, world = self.slave, self.slave.world
        t_ns = world.t_ns
        t = t_ns / NS_PER_S
        sensors = world.sensors()
        out = self.tracker.step(t, self.scenario.sample(t))
        contacts = MeasuredContacts(right_in_contact=sensors.right_foot.in_contact,
                                    left_in_contact=sensors.left_foot.in_contact)  # fmt: skip
        measured = sensors.zmp_measured_m if sensors.zmp_measured_valid else None
        dt = slave.dt if self._last_t is None else t - self._last_t
        self._last_t = t
        try:
            assisted, _state = self.assist.step(
                t, dt, out.targets, self._zmp_ref, measured, contacts
            )
        except InputRejected:
            assisted = None
        slave.seq += 1
        command = None
        if assisted is not None:
            command = command_from_pipeline(slave.robot, slave.pipeline,
                                            ik_targets_from_whole_body_targets(assisted), t_ns,
                                            slave.seq, slave.dt)  # fmt: skip
            self._zmp_ref = command.zmp_ref_m
            try:
                slave.guard.accept(command)
            except InputRejected:
                slave.rejected_commands += 1
        feet = (sensors.left_foot.in_contact, sensors.right_foot.in_contact)
        effective = slave.guard.effective(t_ns, slave.dt, feet)
        result = slave.stabilizer.step(sensors, effective, slave.dt)
        world.set_joint_targets(
            result.positions_rad, result.velocities_radps, slave.robot.joint_names
        )
        world.step(slave.substeps)
        if trace is not None:
            poses = world.frame_poses()
            trace.t_s.append(t)
            trace.foot_height_m.append((float(poses["left_foot"].position_m[2]),
                                        float(poses["right_foot"].position_m[2])))  # fmt: skip
            trace.foot_fz_n.append((float(sensors.left_foot.force_world_n[2]),
                                    float(sensors.right_foot.force_world_n[2])))  # fmt: skip
            trace.input_com_y_m.append(float(out.targets.com.position_m[1]))
            trace.com_y_m.append(float(assisted.com.position_m[1]) if assisted else np.nan)
            if trace.fall_time_s is None and world.fallen:
                trace.fall_time_s = t

    def run(self, duration_s: float, stop_on_fall: bool = True) -> UnilateralTrace:
        """Run for ``duration_s`` of sim time; stops early after a fall."""
        trace = UnilateralTrace()
        end_ns = self.slave.world.t_ns + round(duration_s * NS_PER_S)
        while self.slave.world.t_ns < end_ns:
            self.cycle(trace)
            if stop_on_fall and trace.fall_time_s is not None:
                break
        return trace
