"""live_view node: a Foxglove WebSocket client sees the channels and the robot move."""

from __future__ import annotations

import json

import numpy as np
import pytest
from foxglove.messages import FrameTransform, FrameTransforms, Quaternion, Vector3
from foxglove_ws import FoxgloveClient, frame_transforms, scene_lines
from geometry_msgs.msg import Point32
from rclpy.parameter import Parameter
from tablis_interfaces.msg import (
    BalanceState,
    DelayStatistics,
    SlaveGroundTruth,
    SlaveSensors,
    TeleopMode,
)

from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.kinematics.robot_model import load_robot
from tablis_teleop.core.view.link_poses import LinkPoseSolver
from tablis_teleop.nodes.base import STREAM_QOS
from tablis_teleop.nodes.live_view import LATCHED_QOS, LiveViewNode

CHANNELS = {
    "/live/transforms": "foxglove.FrameTransforms",
    "/live/slave/skeleton": "foxglove.SceneUpdate",
    "/live/balance": "foxglove.SceneUpdate",
    "/live/forces": "foxglove.SceneUpdate",
    "/live/slave/meshes": "foxglove.SceneUpdate",
    "/live/delay": "tablis.DelayStatistics",
    "/live/mode": "tablis.TeleopMode",
    "/live/status": "tablis.LiveViewStatus",
}
KNEE = "leg_left_4_joint"
SOLE = "slave/left_sole_link"


@pytest.fixture(scope="module")
def robot():
    return load_robot("talos")


def _sensors(robot, q):
    msg = SlaveSensors()
    msg.joint_names = list(robot.joint_names)
    msg.positions_rad = [float(v) for v in q[7:]]
    msg.imu_orientation.w = 1.0
    msg.left_foot.world.force.z = 440.0
    msg.right_foot.world.force.z = 445.0
    return msg


def _truth(q):
    msg = SlaveGroundTruth()
    p, o = msg.base_pose.position, msg.base_pose.orientation
    p.x, p.y, p.z = (float(v) for v in q[:3])
    o.x, o.y, o.z, o.w = (float(v) for v in q[3:7])
    return msg


def _sole_m(robot, q):
    solver = LinkPoseSolver(robot.model, robot.q_initial)
    return solver.poses(robot.joint_names, q[7:], q[:3], q[3:7]).position_of("left_sole_link")


def test_protobuf_reader_reads_what_the_sdk_encodes():
    msg = FrameTransforms(
        transforms=[
            FrameTransform(
                parent_frame_id="world",
                child_frame_id="a",
                translation=Vector3(x=1.5, y=-2.0, z=0.0),
                rotation=Quaternion(w=1.0),
            )
        ]
    )
    assert frame_transforms(msg.encode()) == {"a": (1.5, -2.0, 0.0)}


def test_client_sees_the_channels_and_the_robot_move(ros, robot):
    node = ros.add(
        LiveViewNode,
        parameter_overrides=[
            Parameter("port", value=0),
            Parameter("rate_hz", value=25.0),
        ],
    )
    assert node.server.port > 0 and node.url == f"live view: ws://127.0.0.1:{node.server.port}"
    sensors = ros.publisher(SlaveSensors, "/slave/sensors", STREAM_QOS)
    truth = ros.publisher(SlaveGroundTruth, "/slave/ground_truth", STREAM_QOS)
    balance = ros.publisher(BalanceState, "/slave/balance_state", STREAM_QOS)
    mode = ros.publisher(TeleopMode, "/teleop/mode", LATCHED_QOS)
    delay = ros.publisher(DelayStatistics, "/delay/statistics")
    mode.publish(TeleopMode(state=TeleopMode.HOLD, reason="test hold"))
    client = FoxgloveClient(f"ws://127.0.0.1:{node.server.port}", CHANNELS)
    try:
        assert client.wait(lambda: set(CHANNELS) <= set(client.channels), 10.0), client.channels
        assert client.server_info is not None
        for topic, schema in CHANNELS.items():
            assert client.channels[topic]["schemaName"] == schema, topic
        assert "/live/master/skeleton" not in client.channels  # show_master off

        q = np.array(robot.q_initial)
        square = BalanceState()
        square.com.z = 0.9
        square.support_region.points = [
            Point32(x=x, y=y, z=0.0) for x, y in ((-0.1, -0.2), (0.1, -0.2), (0.1, 0.2))
        ]

        def published_until(predicate, timeout_s=10.0):
            def step():
                sensors.publish(_sensors(robot, q))
                truth.publish(_truth(q))
                balance.publish(square)
                delay.publish(DelayStatistics(segment="slave", clock="sim", mean_s=0.004))
                return predicate()

            return ros.spin_until(step, timeout_s)

        def latest_sole():
            payloads = client.messages.get("/live/transforms", [])
            return frame_transforms(payloads[-1]).get(SOLE) if payloads else None

        assert published_until(lambda: latest_sole() is not None), client.messages.keys()
        transforms = frame_transforms(client.messages["/live/transforms"][-1])
        assert len([f for f in transforms if f.startswith("slave/")]) == len(node.slave.names)
        np.testing.assert_allclose(latest_sole(), _sole_m(robot, q), atol=1e-9)

        # Bend the left knee: the sole frame follows the forward kinematics.
        before = _sole_m(robot, q)
        q[7 + robot.joint_index(KNEE)] += 0.6
        after = _sole_m(robot, q)
        assert np.linalg.norm(after - before) > 0.05
        assert published_until(
            lambda: latest_sole() is not None and np.allclose(latest_sole(), after, atol=1e-9)
        ), (latest_sole(), after)

        assert published_until(
            lambda: (
                client.messages.get("/live/mode")
                and client.messages.get("/live/delay")
                and client.messages.get("/live/forces")
                and client.messages.get("/live/balance")
            )
        )
        last_mode = json.loads(client.messages["/live/mode"][-1])
        assert last_mode["state"] == "HOLD" and last_mode["reason"] == "test hold"
        # The support polygon is drawn as the input hull, closed, on the floor.
        (loop,) = scene_lines(client.messages["/live/balance"][-1])["balance"]
        hull = [(p.x, p.y, 0.0) for p in square.support_region.points]
        np.testing.assert_allclose(loop, [*hull, hull[0]], atol=1e-12)
        windows = json.loads(client.messages["/live/delay"][-1])["segments"]
        assert windows["slave/sim"]["mean_s"] == pytest.approx(0.004)
        # The meshes (STL bytes embedded) went once, at the subscription, not with every tick.
        # Several ticks must have passed first: how many the waits above saw depends on
        # the wall clock (the 25 Hz timer), and a fast run had seen only two.
        assert published_until(lambda: len(client.messages["/live/transforms"]) > 2)
        meshes = client.messages["/live/slave/meshes"]
        assert len(meshes) == 1 and len(meshes[0]) > 1_000_000
        assert b"slave/left_sole_link" in meshes[0] or b"slave/leg_left_6_link" in meshes[0]
    finally:
        client.close()


def test_nothing_is_built_without_a_client(ros, robot):
    node = ros.add(
        LiveViewNode,
        parameter_overrides=[
            Parameter("port", value=0),
            Parameter("rate_hz", value=50.0),
        ],
    )
    sensors = ros.publisher(SlaveSensors, "/slave/sensors", STREAM_QOS)
    for _ in range(20):
        sensors.publish(_sensors(robot, robot.q_initial))
        ros.spin_for(0.02)
    assert node.ticks == 0 and node.readers["sensors"].taken == 0


def test_a_port_in_use_is_a_configuration_error(ros):
    first = ros.add(LiveViewNode, parameter_overrides=[Parameter("port", value=0)])
    with pytest.raises(ConfigError, match="port"):
        ros.add(LiveViewNode, parameter_overrides=[Parameter("port", value=first.server.port)])


def test_the_master_is_drawn_beside_the_slave_when_asked(ros):
    from sensor_msgs.msg import JointState

    from sim.tablis.model import load_tablis

    master = load_tablis().master
    node = ros.add(
        LiveViewNode,
        parameter_overrides=[
            Parameter("port", value=0),
            Parameter("show_master", value=True),
            Parameter("master_offset_m", value=[0.0, 2.0, 0.0]),
        ],
    )
    topics = ["/live/transforms", "/live/master/skeleton"]
    client = FoxgloveClient(f"ws://127.0.0.1:{node.server.port}", topics)
    joints = ros.publisher(JointState, "/master/joint_states", STREAM_QOS)
    q = np.array(master.q_home_rad)
    names = list(master.joint_names)
    hand = master.ee_frames[0]
    solver = LinkPoseSolver(master.model, master.q_home_rad)
    expected = solver.poses(names, q, (0.0, 2.0, 0.0)).position_of(hand)
    try:
        assert client.wait(lambda: set(topics) <= set(client.channels), 10.0)

        def step():
            joints.publish(JointState(name=names, position=[float(v) for v in q]))
            payloads = client.messages.get("/live/transforms")
            return payloads and f"master/{hand}" in frame_transforms(payloads[-1])

        assert ros.spin_until(step, 10.0)
        frames = frame_transforms(client.messages["/live/transforms"][-1])
        np.testing.assert_allclose(frames[f"master/{hand}"], expected, atol=1e-9)
        assert not any(f.startswith("slave/") for f in frames)  # no slave sample yet
        assert ros.spin_until(lambda: client.messages.get("/live/master/skeleton"), 5.0)
    finally:
        client.close()
