"""Master-side scenarios in one process without DDS: PyBullet TABLIS, operator, controller.

The loop is exactly what the graph does over topics — ``tablis_sim`` steps
the world with the operator's wrenches and the latest torque command,
``tablis_controller`` runs :class:`~tablis_teleop.core.haptics.controller.HapticController`
on the joint state — minus the transport, so a 10 s scenario runs in a few
seconds and gives the same numbers on every machine::

    for each 1 ms step:
        q, v            = world joint state
        command         = HapticStage.cycle(t, q, v, wrenches, floors)  (the node's stage)
        operator wrench = operator.wrenches(t, grips/pedals)  (the sim node's call)
        world.step(command, operator wrench)

:class:`ScenarioLog` keeps the time series the must-show checks and the
figures read (every ``record_every`` steps).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from sim.tablis.intents import Intent
from sim.tablis.model import TablisModel, home_pose, joint_thermal, load_tablis
from sim.tablis.operator import OperatorConfig, VirtualOperator
from sim.tablis.world import TablisWorld, WorldConfig
from tablis_teleop.core.haptics.controller import (
    HapticController,
    HapticControllerConfig,
)
from tablis_teleop.core.stages.haptics import HapticStage
from tablis_teleop.core.types import LIMBS, FloorHeights, LimbWrenches

Vec = NDArray[np.float64]


@dataclass
class ScenarioLog:
    """Recorded time series (rows = recorded steps)."""

    joint_names: tuple[str, ...]
    t_s: list[float] = field(default_factory=list)
    q_rad: list[Vec] = field(default_factory=list)
    tau_total_nm: list[Vec] = field(default_factory=list)
    tau_gcomp_nm: list[Vec] = field(default_factory=list)
    felt_wrench: list[Vec] = field(default_factory=list)  # (4, 6) device on operator
    deviation_m: list[Vec] = field(default_factory=list)  # (4,)
    ee_position_m: list[Vec] = field(default_factory=list)  # (4, 3) PyBullet, master frame
    ee_rotation: list[Vec] = field(default_factory=list)  # (4, 3, 3)
    foot_contact: list[tuple[bool, bool]] = field(default_factory=list)
    intent_stance: list[tuple[bool, bool]] = field(default_factory=list)
    floor_force_n: list[tuple[float, float]] = field(default_factory=list)
    terms: list[Vec] = field(default_factory=list)  # (6, 4, 6) LimbHaptics.TERMS x LIMBS
    odometry: list[tuple[float, float, float]] = field(default_factory=list)
    walked_distance_m: list[float] = field(default_factory=list)
    feet_world_m: list[Vec] = field(default_factory=list)  # (2, 3)
    feedback_stale: list[bool] = field(default_factory=list)
    winding_c: list[Vec] = field(default_factory=list)
    control_time_s: list[float] = field(default_factory=list)

    def array(self, name: str) -> Vec:
        """A recorded series as one numpy array."""
        return np.asarray(getattr(self, name))

    def joint(self, name: str) -> int:
        """Column of joint ``name`` in the joint arrays."""
        return self.joint_names.index(name)


def run_scenario(
    intent: Intent,
    controller_config: HapticControllerConfig | None = None,
    operator_config: OperatorConfig | None = None,
    world_config: WorldConfig | None = None,
    tablis: TablisModel | None = None,
    duration_s: float | None = None,
    record_every: int = 1,
    slave_wrenches: Callable[[float], LimbWrenches | None] | None = None,
    floor_heights: Callable[[float], FloorHeights | None] | None = None,
) -> ScenarioLog:
    """Run ``intent`` for ``duration_s`` (default: the intent's) and return the log.

    ``slave_wrenches(t)`` / ``floor_heights(t)`` may return the sample the
    link delivered by ``t`` (None: nothing yet); as in the node, a sample
    with a stamp not seen before is pushed into the controller as arrived at
    ``t``. A rejected input raises (a scenario has no one to fall back for).
    """
    import time

    tablis = tablis or load_tablis()
    controller_config = controller_config or HapticControllerConfig()
    operator_config = operator_config or OperatorConfig()
    world_config = world_config or WorldConfig()
    world = TablisWorld(tablis, world_config)
    controller = HapticController(tablis.master, controller_config, joint_thermal(tablis))
    stage = HapticStage(controller, round(world_config.dt_s * 1e9))
    operator = VirtualOperator(intent, operator_config)
    log = ScenarioLog(joint_names=tablis.joint_names)
    dt = world_config.dt_s
    steps = round((intent.duration_s if duration_s is None else duration_s) / dt)
    try:
        for k in range(steps):
            t = world.t_s
            sample = slave_wrenches(t) if slave_wrenches is not None else None
            floor = floor_heights(t) if floor_heights is not None else None
            t0 = time.perf_counter()
            cycle = stage.cycle(round(t * 1e9), world.q_rad, world.v_radps, sample, floor)
            control_s = time.perf_counter() - t0
            rejections = (cycle.state_rejection, cycle.feedback_rejection, cycle.floor_rejection)
            for rejection in rejections:
                if rejection is not None:
                    raise rejection
            out = cycle.out
            ee = world.end_effectors()
            human = operator.wrenches(t, ee)
            if k % record_every == 0:
                _record(log, t, world, out, operator, ee, control_s)
            world.step(out.tau_total_nm, human)
    finally:
        world.close()
    return log


def _record(log: ScenarioLog, t, world, out, operator, ee, control_s) -> None:
    log.t_s.append(t)
    log.q_rad.append(world.q_rad.copy())
    log.tau_total_nm.append(out.tau_total_nm)
    log.tau_gcomp_nm.append(out.haptic.tau_gcomp_nm)
    log.felt_wrench.append(operator.felt_wrench.copy())
    log.deviation_m.append(operator.position_deviation_m.copy())
    log.ee_position_m.append(np.array([e.position_m for e in ee]))
    log.ee_rotation.append(np.array([e.rotation for e in ee]))
    log.foot_contact.append(out.master.foot_contact)
    log.intent_stance.append(operator.targets.stance if operator.targets else (False, False))
    log.floor_force_n.append(out.master.floor_force_n)
    log.terms.append(out.wrenches)
    odom = out.master.odometry
    log.odometry.append(
        (
            float(odom.position_m[0]),
            float(odom.position_m[1]),
            float(2 * np.arctan2(odom.quaternion_xyzw[2], odom.quaternion_xyzw[3])),
        )
    )
    log.walked_distance_m.append(out.master.walked_distance_m)
    log.feet_world_m.append(
        np.array(
            [out.master.poses_world[LIMBS.index(f)].position_m for f in ("left_foot", "right_foot")]
        )
    )
    log.feedback_stale.append(out.haptic.feedback_stale)
    log.winding_c.append(out.thermal.winding_c if out.thermal is not None else np.zeros(0))
    log.control_time_s.append(control_s)


__all__ = ["ScenarioLog", "home_pose", "joint_thermal", "run_scenario"]
