"""live_view: the running graph over the Foxglove WebSocket protocol (a viewer, wall time).

Run: ``python -m tablis_teleop.nodes.live_view``; the orchestrator adds it
to a plan when ``teleop run/demo --foxglove [PORT]`` is given
(:mod:`tablis_teleop.orchestrator.live_view`, which picks the free port for
``0`` and prints the URL before the run starts). The node prints the same
line (``live view: ws://127.0.0.1:PORT``, in its log). Open Foxglove (desktop
or web app) on it: Open connection -> Foxglove WebSocket, then a 3D panel
with display frame ``world``. The SDK server speaks the ``foxglove.sdk.v1``
subprotocol only (clients that offer only ``foxglove.websocket.v1`` are
refused with HTTP 400).

Foxglove channels (served by ``foxglove-sdk``'s server, 127.0.0.1 only):
    /live/transforms      foxglove.FrameTransforms: world -> slave/<link> for every Talos link
                          (forward kinematics of /slave/sensors joints + /slave/ground_truth
                          base pose); with the master, world -> master/<link> of TABLIS
    /live/slave/skeleton  foxglove.SceneUpdate: the slave's stick figure (links, joints)
    /live/master/skeleton foxglove.SceneUpdate: TABLIS' stick figure (``show_master`` only),
                          placed at ``master_offset_m`` + the virtual-floor odometry
    /live/balance         foxglove.SceneUpdate: COM, its floor shadow, DCM, extended DCM, CCM,
                          ZMP reference and measured, support polygon (/slave/balance_state;
                          /slave/stabilizer_state's measured COM / ZMP when there is no assist)
    /live/forces          foxglove.SceneUpdate: foot and hand forces as arrows (/slave/sensors)
    /live/slave/meshes    foxglove.SceneUpdate: Talos' visual meshes (STL, ~8 MB) as
                          ModelPrimitives locked to the slave/<link> frames; sent once to each
                          new subscription (``meshes``), never per tick
    /live/delay           JSON: newest /delay/statistics window per segment and clock
    /live/mode            JSON: /teleop/mode
    /live/status          JSON: sim time and ticks of the view

ROS inputs: the 500 Hz / 1 kHz streams (/slave/sensors, /slave/ground_truth,
/slave/balance_state, /slave/stabilizer_state, /master/joint_states,
/master/state) are depth-1 :class:`~tablis_teleop.nodes.on_demand.OnDemandReader` s,
decoded only when a tick takes them; /delay/statistics (~4 a second) and
/teleop/mode (latched) are plain subscriptions. The node publishes nothing on
DDS and is no stage of the lockstep chain: it can fall behind or stop
without holding any stage.

Rate: one tick per ``1 / rate_hz`` of wall time (a steady clock, also in
lockstep graphs); a tick with no client subscribed to any channel does
nothing (``Channel.has_sinks``), and each channel is built only when a
client subscribed to it.

Parameters (:class:`LiveViewConfig`): port (0 = a free one), rate_hz, robot,
show_master, master_description, master_offset_m, force_scale_m_per_n, meshes.

Bad or missing input: a channel whose inputs have not arrived is not sent; a
sample with non-finite values is skipped with a throttled warning. A port
that cannot be bound ends the process at start (exit 2, configuration error).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import foxglove
from foxglove.channels import FrameTransformsChannel, SceneUpdateChannel
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from tablis_interfaces.msg import (
    BalanceState,
    DelayStatistics,
    MasterState,
    SlaveGroundTruth,
    SlaveSensors,
    StabilizerState,
    TeleopMode,
)

from tablis_teleop.conversions import ns_from_time
from tablis_teleop.core.config import param
from tablis_teleop.core.errors import ConfigError, InputRejected
from tablis_teleop.core.kinematics.robot_names import DEFAULT_ROBOT
from tablis_teleop.core.view import DEFAULT_PORT, SERVE_HOST
from tablis_teleop.core.view.link_poses import LinkPoses, LinkPoseSolver
from tablis_teleop.core.view.meshes import load_visuals, mesh_parts
from tablis_teleop.nodes import live_view_scene as scene
from tablis_teleop.nodes.base import RELIABLE_QOS, RejectionCounter, run_node
from tablis_teleop.nodes.live_view_server import SubscriptionWatch, start_server
from tablis_teleop.nodes.lockstep import release_sim_clock
from tablis_teleop.nodes.messaging import subscribe
from tablis_teleop.nodes.on_demand import OnDemandReader, helper_node
from tablis_teleop.nodes.params import declare_params
from tablis_teleop.topics import (
    DELAY_STATISTICS,
    MASTER_JOINT_STATES,
    MASTER_STATE,
    SLAVE_BALANCE_STATE,
    SLAVE_GROUND_TRUTH,
    SLAVE_SENSORS,
    SLAVE_STABILIZER_STATE,
    TELEOP_MODE,
)

URL_LINE = "live view: ws://{host}:{port}"  # the line the orchestrator's log shows
# Topics of other nodes (from topics.py, not their modules: those import heavy simulators).
SENSORS_TOPIC = SLAVE_SENSORS
GROUND_TRUTH_TOPIC = SLAVE_GROUND_TRUTH
BALANCE_TOPIC = SLAVE_BALANCE_STATE
STABILIZER_TOPIC = SLAVE_STABILIZER_STATE
MASTER_JOINTS_TOPIC = MASTER_JOINT_STATES
MASTER_STATE_TOPIC = MASTER_STATE
DELAY_TOPIC = DELAY_STATISTICS
MODE_TOPIC = TELEOP_MODE
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
MESHES_TOPIC = "/live/slave/meshes"
LIMBS = ("left_foot", "right_foot", "left_hand", "right_hand")


@dataclass(frozen=True)
class LiveViewConfig:
    """Parameters of the live_view node."""

    port: int = param(
        DEFAULT_PORT, "WebSocket port on 127.0.0.1 (0 = any free port)", lo=0, hi=65535
    )
    rate_hz: float = param(20.0, "ticks per second of wall time", lo=0.5, hi=100.0)
    robot: str = param(DEFAULT_ROBOT, "slave robot (config/robots/NAME.yaml)")
    show_master: bool = param(False, "draw TABLIS from /master/joint_states and /master/state")
    master_description: str = param("", "TABLIS description YAML ('' = sim/tablis/tablis.yaml)")
    master_offset_m: tuple[float, ...] = param(
        (0.0, 1.5, 0.0), "where the master's frame is drawn (m, world)"
    )
    force_scale_m_per_n: float = param(0.0005, "arrow length per newton (m/N)", lo=1e-6, hi=1.0)
    meshes: bool = param(True, "send the slave's visual meshes (~8 MB, once per subscription)")

    def __post_init__(self) -> None:
        if len(self.master_offset_m) != 3:
            raise ConfigError(
                "LiveViewConfig", "master_offset_m", self.master_offset_m, "expected [x, y, z]"
            )


CONFIG = LiveViewConfig


class LiveViewNode(Node):
    """See module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("live_view", **kwargs)
        self.config = declare_params(self, LiveViewConfig).config
        c = self.config
        release_sim_clock(self)  # a viewer: wall time, no /clock wake-ups
        from tablis_teleop.core.kinematics.robot_model import load_robot

        robot = load_robot(c.robot)
        self.slave = LinkPoseSolver(robot.model, robot.q_initial)
        self.mesh_parts = (
            mesh_parts(robot.model, load_visuals(robot.model, robot.urdf_path, robot.package_dir))
            if c.meshes
            else ()
        )
        self._mesh_update: Any = None  # built at the first subscription
        self.ee_links = {k: getattr(robot.config.frames, k) for k in LIMBS}
        self.master = self._master_solver() if c.show_master else None
        self.fox = foxglove.Context()
        self.channels: dict[str, Any] = {
            "transforms": FrameTransformsChannel("/live/transforms", context=self.fox),
            "slave": SceneUpdateChannel("/live/slave/skeleton", context=self.fox),
            "balance": SceneUpdateChannel("/live/balance", context=self.fox),
            "forces": SceneUpdateChannel("/live/forces", context=self.fox),
            "meshes": SceneUpdateChannel(MESHES_TOPIC, context=self.fox),
            "delay": foxglove.Channel("/live/delay", schema=scene.DELAY_SCHEMA, context=self.fox),
            "mode": foxglove.Channel("/live/mode", schema=scene.MODE_SCHEMA, context=self.fox),
            "status": foxglove.Channel(
                "/live/status", schema=scene.STATUS_SCHEMA, context=self.fox
            ),
        }
        if self.master is not None:
            self.channels["master"] = SceneUpdateChannel("/live/master/skeleton", context=self.fox)
        helper = helper_node(self)
        self._helper = helper
        self.readers = {
            "sensors": OnDemandReader(helper, SlaveSensors, SENSORS_TOPIC),
            "truth": OnDemandReader(helper, SlaveGroundTruth, GROUND_TRUTH_TOPIC),
            "balance": OnDemandReader(helper, BalanceState, BALANCE_TOPIC),
            "stabilizer": OnDemandReader(helper, StabilizerState, STABILIZER_TOPIC),
        }
        if self.master is not None:
            self.readers["master_joints"] = OnDemandReader(helper, JointState, MASTER_JOINTS_TOPIC)
            self.readers["master_state"] = OnDemandReader(helper, MasterState, MASTER_STATE_TOPIC)
        self.delay_windows: dict[tuple[str, str], Any] = {}
        self.mode: Any = None
        subscribe(self, DelayStatistics, DELAY_TOPIC, self._on_delay, RELIABLE_QOS)
        subscribe(self, TeleopMode, MODE_TOPIC, self._on_mode, LATCHED_QOS)
        self.rejections = RejectionCounter(self, "live view input")
        self.ticks = 0
        self.fox_subscriptions = SubscriptionWatch()
        self.server = start_server(c.port, self.fox, self.fox_subscriptions)
        self.url = URL_LINE.format(host=SERVE_HOST, port=self.server.port)
        print(self.url, flush=True)
        self.create_timer(
            1.0 / c.rate_hz, self._tick, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )

    def _master_solver(self) -> LinkPoseSolver:
        from sim.tablis.model import DEFAULT_DESCRIPTION, load_tablis

        path = Path(self.config.master_description) if self.config.master_description else None
        master = load_tablis(path or DEFAULT_DESCRIPTION).master
        return LinkPoseSolver(master.model, master.q_home_rad)

    # ------------------------------------------------------------------ input
    def _on_delay(self, msg: Any) -> None:
        self.delay_windows[(str(msg.segment), str(msg.clock))] = msg

    def _on_mode(self, msg: Any) -> None:
        self.mode = msg

    def _wanted(self, key: str) -> bool:
        channel = self.channels.get(key)
        return channel is not None and channel.has_sinks()

    # ------------------------------------------------------------------ tick
    def _tick(self) -> None:
        if not any(ch.has_sinks() for ch in self.channels.values()):
            return
        self.ticks += 1
        now_ns = time.time_ns()
        transforms: list = []
        sensors = self.readers["sensors"].take()
        slave = self._guarded(self._slave_poses, sensors) if sensors is not None else None
        if slave is not None:
            transforms += scene.link_transforms(slave, "slave", now_ns)
            if self._wanted("slave"):
                entity = scene.skeleton_entity(slave, "slave", "slave", now_ns)
                self.channels["slave"].log(scene.scene_update([entity]))
            if self._wanted("forces"):
                self._guarded(self._log_forces, sensors, slave, now_ns)
        if self.master is not None:
            master = self._guarded(self._master_poses)
            if master is not None:
                transforms += scene.link_transforms(master, "master", now_ns)
                if self._wanted("master"):
                    entity = scene.skeleton_entity(master, "master", "master", now_ns)
                    self.channels["master"].log(scene.scene_update([entity]))
        if transforms and self._wanted("transforms"):
            self.channels["transforms"].log(scene.frame_transforms(transforms))
        if self._wanted("balance"):
            self._guarded(self._log_balance, now_ns)
        if self.fox_subscriptions.take(MESHES_TOPIC) and self.mesh_parts:
            self.channels["meshes"].log(self._meshes(now_ns))
        if self.delay_windows and self._wanted("delay"):
            self.channels["delay"].log(scene.delay_json(self.delay_windows))
        if self.mode is not None and self._wanted("mode"):
            self.channels["mode"].log(scene.mode_json(self.mode))
        if self._wanted("status"):
            stamp = ns_from_time(sensors.header.stamp) if sensors is not None else 0
            self.channels["status"].log(
                {
                    "sim_time_s": stamp * 1e-9,
                    "ticks": self.ticks,
                    "slave_samples": self.readers["sensors"].taken,
                }
            )

    def _guarded(self, fn: Any, *args: Any) -> Any:
        try:
            return fn(*args)
        except InputRejected as exc:
            self.rejections.reject(exc)
            return None

    def _slave_poses(self, sensors: Any) -> LinkPoses:
        truth = self.readers["truth"].take()
        if truth is not None:
            p, q = truth.base_pose.position, truth.base_pose.orientation
            base_p, base_q = (p.x, p.y, p.z), (q.x, q.y, q.z, q.w)
        else:  # no ground truth (yet): the IMU's attitude at the initial base height
            q = sensors.imu_orientation
            base_p, base_q = tuple(self.slave.reference_q[:3]), (q.x, q.y, q.z, q.w)
        return self.slave.poses(list(sensors.joint_names), sensors.positions_rad, base_p, base_q)

    def _master_poses(self) -> LinkPoses | None:
        joints = self.readers["master_joints"].take()
        if joints is None:
            return None
        state = self.readers["master_state"].take()
        offset = self.config.master_offset_m
        base_p, base_q = offset, (0.0, 0.0, 0.0, 1.0)
        if state is not None:  # the odometry moves the cockpit over the virtual floor
            p, q = state.odometry.position, state.odometry.orientation
            base_p = (offset[0] + p.x, offset[1] + p.y, offset[2] + p.z)
            base_q = (q.x, q.y, q.z, q.w)
        return self.master.poses(list(joints.name), joints.position, base_p, base_q)

    def _meshes(self, now_ns: int) -> Any:
        """The slave's meshes (files read once; entities stay, locked to the link frames)."""
        if self._mesh_update is None:
            data = {str(p.mesh_path): p.mesh_path.read_bytes() for p in self.mesh_parts}
            entities = scene.mesh_entities(self.mesh_parts, "slave", data, now_ns)
            self._mesh_update = scene.scene_update(entities)
        return self._mesh_update

    def _log_forces(self, sensors: Any, slave: LinkPoses, now_ns: int) -> None:
        scale = self.config.force_scale_m_per_n
        arrows = scene.limb_force_arrows(sensors, slave, self.ee_links, scale)
        self.channels["forces"].log(scene.scene_update([scene.forces_entity(arrows, now_ns)]))

    def _log_balance(self, now_ns: int) -> None:
        state = self.readers["balance"].take()
        if state is not None:
            markers = scene.assist_markers(state)
        else:  # no balance assist in the graph: the stabilizer's estimate
            stabilizer = self.readers["stabilizer"].take()
            if stabilizer is None:
                return
            markers = scene.stabilizer_markers(stabilizer, self.readers["truth"].latest)
        self.channels["balance"].log(scene.scene_update([scene.balance_entity(markers, now_ns)]))

    def destroy_node(self) -> None:
        """Stop the WebSocket server with the node."""
        self.server.stop()
        self._helper.destroy_node()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Process entry point."""
    return run_node(LiveViewNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
