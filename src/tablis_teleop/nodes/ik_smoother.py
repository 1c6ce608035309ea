"""ik_smoother: assisted whole-body targets -> executable joint command (thesis 3.4).

Topics:
    in   /slave/assisted_targets      WholeBodyTargets (best effort), from balance_assist
    in   /teleop/mode                 TeleopMode (reliable, transient local), from teleop_mode:
                                      while ``dual_arm`` is on, the hand targets are made
                                      a rigid pair (core/kinematics/dual_arm.py, thesis 6.4)
    out  /slave/whole_body_command    WholeBodyCommand: smoothed joints and velocities,
                                      base pose, COM ref and ZMP ref (flow steps 5-8)
    out  /slave/ik_state              IkState: residual per constraint, iterations,
                                      spline duration, compute time

Rate: one cycle per received targets sample (the tracker runs at 500 Hz), the
cycle of :class:`~tablis_teleop.core.stages.ik.IkStage`; ``dt`` is the
difference of consecutive target stamps, clamped to [0.5, max_dt_periods] x
1/rate_hz, and the output carries the input's stamp, so the node runs
identically on sim time (lockstep: reliable streams, every sample handled
in stamp order; :mod:`tablis_teleop.nodes.lockstep`) and on wall time.

Parameters: robot (config/robots/<robot>.yaml or a path), rate_hz,
iterations_per_cycle, smoother_rule (thesis | peak_limited), max_dt_periods,
floor_height_m, dual_arm_release_blend_s.

Dual-arm mode: on the first cycle with ``dual_arm`` on, the relative pose of
the two hand targets is frozen; from then on the object (midpoint) frame
follows the operator's mean hand motion and the hands keep that pose; when
it goes off the targets blend back to the operator's over
``dual_arm_release_blend_s``. No mode message yet means off.

Bad input: non-finite values, non-unit quaternions or a stamp not newer than
the previous one are rejected (counted in IkState.rejected_inputs, throttled
warning); the last valid command is published again with the new stamp, so
downstream lockstep stages never wait and never see a NaN. Targets outside
the workspace are solved to the weighted-nearest posture with bounded steps;
joints never leave their limits. A robot YAML that does not load ends the
process with a configuration error (exit 2) naming the file and key.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
from rclpy.node import Node
from tablis_interfaces.msg import IkState, TeleopMode, WholeBodyCommand, WholeBodyTargets

from tablis_teleop.conversions import append_stage
from tablis_teleop.core.config import param
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.kinematics.dual_arm import DualArmConfig
from tablis_teleop.core.kinematics.pipeline import PipelineConfig
from tablis_teleop.core.kinematics.robot_model import DEFAULT_ROBOT, load_robot
from tablis_teleop.core.kinematics.smoother import SmootherConfig
from tablis_teleop.core.kinematics.whole_body_ik import IkConfig
from tablis_teleop.core.lockstep import Cycle, Exact, Inbox, Latest
from tablis_teleop.core.stages.ik import IkStage
from tablis_teleop.nodes.base import RejectionCounter, run_node, wall_ns
from tablis_teleop.nodes.lockstep import (
    LockstepConfig,
    LockstepPump,
    is_lockstep,
    release_sim_clock,
    stream_qos,
)
from tablis_teleop.nodes.messaging import publisher, subscribe
from tablis_teleop.nodes.params import declare_params
from tablis_teleop.nodes.teleop_mode import MODE_QOS, MODE_TOPIC
from tablis_teleop.topics import SLAVE_ASSISTED_TARGETS, SLAVE_IK_STATE, SLAVE_WHOLE_BODY_COMMAND
from tablis_teleop.wire import from_msg, light_class, light_conversions, to_msg

_LIGHT_IK_STATE = light_class(IkState)

TARGETS_TOPIC = SLAVE_ASSISTED_TARGETS
COMMAND_TOPIC = SLAVE_WHOLE_BODY_COMMAND
STATE_TOPIC = SLAVE_IK_STATE


@dataclass(frozen=True)
class IkSmootherNodeConfig:
    """Parameters of the ik_smoother node."""

    robot: str = param(DEFAULT_ROBOT, "robot YAML: config/robots/<name>.yaml or a path")
    rate_hz: float = param(500.0, "nominal control rate (Hz)", lo=10.0, hi=2000.0)
    iterations_per_cycle: int = param(1, "LM iterations per cycle", lo=1, hi=50)
    smoother_rule: str = param("thesis", "spline duration rule", choices=("thesis", "peak_limited"))
    max_dt_periods: float = param(5.0, "largest dt used, in nominal periods", lo=1.0, hi=100.0)
    floor_height_m: float = param(0.0, "floor height for the ZMP reference (m)", lo=-1.0, hi=1.0)
    dual_arm_release_blend_s: float = param(0.5, "dual-arm release blend time (s)", lo=0.0, hi=10.0)
    lockstep: LockstepConfig = field(default_factory=LockstepConfig)


CONFIG = IkSmootherNodeConfig


class IkSmootherNode(Node):
    """See module docstring."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("ik_smoother", **kwargs)
        self.config = declare_params(self, IkSmootherNodeConfig).config
        c = self.config
        self.robot = load_robot(c.robot)
        pipeline_config = PipelineConfig(
            ik=IkConfig(iterations_per_cycle=c.iterations_per_cycle),
            smoother=SmootherConfig(duration_rule=c.smoother_rule),
        )
        period_ns = round(1e9 / c.rate_hz)
        self.stage = IkStage(
            self.robot, period_ns, pipeline_config, c.max_dt_periods, c.floor_height_m,
            DualArmConfig(release_blend_s=c.dual_arm_release_blend_s),
        )  # fmt: skip
        self.pipeline = self.stage.pipeline
        self.rejections = RejectionCounter(self, "assisted targets")
        self.dual_arm_on = False
        self.lockstep = is_lockstep(self)
        release_sim_clock(self)  # stamps come from the inputs
        rule = Exact(period_ns) if self.lockstep else Latest()
        self.inbox = Inbox("targets", {"targets": rule})
        guard_s = c.lockstep.deadlock_guard_s if self.lockstep else None
        self.pump = LockstepPump(self, self.inbox, self._run, guard_s, {"targets": TARGETS_TOPIC})
        self._received_ns = 0
        self._last_msg: WholeBodyCommand | None = None
        qos = stream_qos(self)
        self._cmd_pub = publisher(self, WholeBodyCommand, COMMAND_TOPIC, qos)
        self._state_pub = publisher(self, IkState, STATE_TOPIC, qos)
        self._sub = subscribe(self, WholeBodyTargets, TARGETS_TOPIC, self._on_targets, qos)
        self._mode_sub = subscribe(self, TeleopMode, MODE_TOPIC, self._on_mode, MODE_QOS)
        self.get_logger().info(
            f"robot {self.robot.config.name}: {self.robot.n_joints} joints, "
            f"{c.iterations_per_cycle} LM iteration(s) per cycle"
        )

    def _on_targets(self, msg: WholeBodyTargets) -> None:
        self._received_ns = wall_ns()
        data = from_msg(msg)
        if self.inbox.last_ns is not None and data.stamp_ns < self.inbox.last_ns:
            self.rejections.reject(InputRejected("header.stamp", data.stamp_ns,
                                                 "older than the previous sample"))  # fmt: skip
        self.pump.put("targets", data.stamp_ns, data)

    def _run(self, cycle: Cycle) -> None:
        if cycle.repeat:
            if self._last_msg is not None:
                self._cmd_pub.publish(self._last_msg)
            return
        targets = cycle.inputs["targets"]
        t0 = time.perf_counter()
        out = self.stage.cycle(cycle.t_ns, targets, self.dual_arm_on)
        compute_s = time.perf_counter() - t0
        if out.rejection is not None:
            self.rejections.reject(out.rejection)
        if out.command is None:
            return
        trace = append_stage(out.command.trace, self.get_name(), self._received_ns, wall_ns(),
                             cycle.t_ns)  # fmt: skip
        self._last_msg = to_msg(replace(out.command, trace=trace))
        self._cmd_pub.publish(self._last_msg)
        if out.pipeline is not None:
            self._publish_state(cycle.t_ns, out.pipeline, compute_s, trace)

    def _on_mode(self, msg: TeleopMode) -> None:
        mode = from_msg(msg)
        if mode.dual_arm != self.dual_arm_on:
            self.get_logger().info(f"dual-arm mode {'on' if mode.dual_arm else 'off'}")
        self.dual_arm_on = bool(mode.dual_arm)

    def _publish_state(self, stamp_ns, out, compute_s, trace) -> None:
        # A light message (wire): cheaper than building the rclpy one every cycle.
        names = sorted(out.ik.residuals)
        light = light_conversions()
        msg = _LIGHT_IK_STATE(
            header=light.header(stamp_ns), trace=light.trace_to_msg(trace),
            constraint_names=names,
            position_residual_m=np.array([out.ik.residuals[n].position_m for n in names], float),
            rotation_residual_rad=np.array([out.ik.residuals[n].rotation_rad for n in names],
                                           float),
            iterations=int(out.ik.iterations), converged=bool(out.ik.converged),
            joints_at_limit=int(out.ik.joints_at_limit),
            spline_duration_s=float(out.spline_duration_s), compute_time_s=float(compute_s),
            rejected_inputs=self.rejections.count,
        )  # fmt: skip
        self._state_pub.publish(msg)


def main(args: list[str] | None = None) -> int:
    """Process entry point."""
    return run_node(IkSmootherNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
