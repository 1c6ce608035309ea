"""The unilateral chain in one process: operator scenario -> tracker -> assist -> slave loop.

Exactly the per-cycle order of the lockstep node graph
(``config/graphs/unilateral.yaml``), with the same stages the nodes call
(:mod:`tablis_teleop.core.stages`), for long or swept experiments (thesis
Fig 3.11-3.13 ablation):

1. sensors(t) of the sim;
2. the operator scenario sampled at t, through :class:`OperatorTracker`;
3. :class:`BalanceAssist` with the previous cycle's smoothed ZMP reference,
   the measured ZMP and foot contacts. The measured ZMP is the stabilizer's
   (previous cycle): the sole wrenches at the sole poses the *command* gives
   the loaded feet, i.e. in the assist's world, as the thesis' robot measures
   it relative to its feet. The simulator's world-frame ZMP drifts away from
   the assist's feet when the robot slides (0.1 m over the 66 s sweep), which
   made every lift-off check fail on one side and pass on the other;
4. the IK/smoother pipeline, the command guard and the stabilizer of
   :class:`sim.scenarios.SlaveLoop`; physics stepped to t + 2 ms.

The assist's settings are the node's robot layer (``balance.*``: derived from
``config/robots/talos.yaml`` and tuned in ``config/params/robots/talos.yaml``).
``internals = True`` records the assist's foot modes, extended DCM, CCM, ZMPs,
velocity scale and the true COM per cycle for diagnosis.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sim.scenarios import SlaveLoop
from sim.world import NS_PER_S, WorldConfig
from tablis_teleop.core.balance.assist import BalanceConfig
from tablis_teleop.core.config import config_from_mapping
from tablis_teleop.core.kinematics.robot_model import DEFAULT_ROBOT
from tablis_teleop.core.operator.scenarios import Scenario, scenario_from_file
from tablis_teleop.core.operator.tracker import OperatorTracker, TrackerConfig
from tablis_teleop.core.stages.assist import AssistStage
from tablis_teleop.core.stages.tracker import TrackerStage
from tablis_teleop.orchestrator.graph import NodeSpec
from tablis_teleop.orchestrator.params import robot_layer

ASSIST_NODE = NodeSpec("balance_assist", "tablis_teleop.nodes.balance_assist", "local")


def robot_balance_config(robot: str = DEFAULT_ROBOT, **overrides: object) -> BalanceConfig:
    """The balance_assist node's robot layer (``balance.*``) as a BalanceConfig.

    The sole rectangle derived from ``config/robots/ROBOT.yaml`` and the tuned
    values of ``config/params/robots/ROBOT.yaml``, exactly as the orchestrator
    gives the node.
    """
    layer = robot_layer(robot, ASSIST_NODE)
    balance = {k.removeprefix("balance."): v for k, v in layer.values.items()
               if k.startswith("balance.")}  # fmt: skip
    return config_from_mapping(BalanceConfig, {**balance, **overrides}, source=layer.source)


@dataclass
class UnilateralTrace:
    """Per-cycle record of a run (sim time, feet, forces, fall)."""

    t_s: list[float] = field(default_factory=list)
    foot_height_m: list[tuple[float, float]] = field(default_factory=list)  # left, right (true)
    foot_fz_n: list[tuple[float, float]] = field(default_factory=list)
    assisted_foot_height_m: list[tuple[float, float]] = field(default_factory=list)  # left, right
    com_y_m: list[float] = field(default_factory=list)
    input_com_y_m: list[float] = field(default_factory=list)
    fall_time_s: float | None = None
    # Assist internals (y on the floor, m) and the sim's truth, per cycle (``internals=True``).
    foot_modes: list[tuple[int, int]] = field(default_factory=list)  # FootMode (right, left)
    commanded_foot_height_m: list[tuple[float, float]] = field(default_factory=list)
    extended_dcm_y_m: list[float] = field(default_factory=list)
    ccm_y_m: list[float] = field(default_factory=list)
    zmp_ref_y_m: list[float] = field(default_factory=list)  # smoothed command (IK/smoother)
    zmp_measured_y_m: list[float] = field(default_factory=list)  # stabilizer's, assist world
    com_velocity_scale: list[float] = field(default_factory=list)
    true_com_y_m: list[float] = field(default_factory=list)


class UnilateralLoop:
    """Scenario + tracker + assist on top of a :class:`SlaveLoop` (see module docstring)."""

    def __init__(self, scenario: str | Scenario, limit_mode: str = "dcm_ccm_lpf",
                 world_config: WorldConfig | None = None,
                 balance_config: BalanceConfig | None = None) -> None:  # fmt: skip
        self.slave = SlaveLoop(world_config)
        self.scenario = scenario_from_file(scenario) if isinstance(scenario, str) else scenario
        self.tracker = OperatorTracker(self.slave.initial_targets, TrackerConfig())
        self.tracker_stage = TrackerStage(self.tracker, self.scenario)
        period_ns = self.slave.period_ns
        self.assist_stage = AssistStage(balance_config or robot_balance_config(), period_ns,
                                        limit_mode)  # fmt: skip
        self.assist = self.assist_stage.assist
        self._zmp_ref: np.ndarray | None = None
        self._zmp_measured: np.ndarray | None = None
        self.internals = False  # record the assist internals in the trace (slower)
        self._assisted_feet = (0.0, 0.0)
        # The last cycle's stage outputs, for callers that check every cycle
        # (sim/adversarial.py): tracker output, assisted targets, joint command.
        self.last_tracker = None
        self.last_assisted = None
        self.last_command = None

    def cycle(self, trace: UnilateralTrace | None = None) -> None:
        """One 2 ms control period."""
        slave, world = self.slave, self.slave.world
        t_ns = world.t_ns
        t = t_ns / NS_PER_S
        sensors = world.sensors()
        out = self.tracker_stage.cycle(t_ns).out
        contacts = (sensors.left_foot.in_contact, sensors.right_foot.in_contact)
        result = self.assist_stage.cycle(t_ns, out.targets, self._zmp_ref, self._zmp_measured,
                                         contacts)  # fmt: skip
        assisted, state = result.targets, result.state
        command = None
        if assisted is not None:
            command = slave.ik.cycle(t_ns, assisted).command
            if command is not None:
                self._zmp_ref = command.zmp_ref_m
        stab = slave.stab.cycle(sensors, command)
        assert stab.command is not None and stab.result is not None  # our own sim's sensors
        valid = stab.result.state.zmp_measured_valid
        self._zmp_measured = np.array(stab.result.state.zmp_measured_m) if valid else None
        self.last_tracker, self.last_assisted, self.last_command = out, assisted, stab.command
        world.set_joint_targets(
            stab.command.positions_rad, stab.command.velocities_radps, slave.robot.joint_names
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
            if assisted is not None:
                self._assisted_feet = (float(assisted.left_foot.position_m[2]),
                                       float(assisted.right_foot.position_m[2]))  # fmt: skip
            trace.assisted_foot_height_m.append(self._assisted_feet)
            trace.com_y_m.append(float(assisted.com.position_m[1]) if assisted else np.nan)
            if self.internals and state is not None:
                self._record_internals(trace, state)
            if trace.fall_time_s is None and world.fallen:
                trace.fall_time_s = t

    def _record_internals(self, trace: UnilateralTrace, state) -> None:
        trace.foot_modes.append((int(state.foot_modes[0]), int(state.foot_modes[1])))
        trace.commanded_foot_height_m.append(state.foot_height_m)
        trace.extended_dcm_y_m.append(float(state.extended_dcm_xy[1]))
        trace.ccm_y_m.append(float(state.ccm_xy[1]))
        trace.zmp_ref_y_m.append(float(state.zmp_ref_xy[1]))
        meas = state.zmp_measured_xy
        trace.zmp_measured_y_m.append(np.nan if meas is None else float(meas[1]))
        trace.com_velocity_scale.append(float(state.com_velocity_scale))
        trace.true_com_y_m.append(float(self.slave.world.ground_truth().com_m[1]))

    def run(self, duration_s: float, stop_on_fall: bool = True) -> UnilateralTrace:
        """Run for ``duration_s`` of sim time; stops early after a fall."""
        trace = UnilateralTrace()
        end_ns = self.slave.world.t_ns + round(duration_s * NS_PER_S)
        while self.slave.world.t_ns < end_ns:
            self.cycle(trace)
            if stop_on_fall and trace.fall_time_s is not None:
                break
        return trace
