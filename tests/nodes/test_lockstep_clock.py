"""nodes/lockstep.release_sim_clock: a lockstep stage drops rclpy's /clock subscription."""

import time

from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from tablis_teleop.nodes.lockstep import LOCKSTEP_QOS, is_lockstep, release_sim_clock


def _node(ros, name: str, sim_time: bool) -> Node:
    return ros.add(
        lambda **kw: Node(name, **kw),
        parameter_overrides=[Parameter("use_sim_time", value=sim_time)],
    )


def test_a_released_lockstep_node_stays_lockstep_without_a_clock_subscription(ros):
    clock = ros.publisher(Clock, "/clock", LOCKSTEP_QOS)
    node = _node(ros, "released", sim_time=True)

    def clock_subs() -> int:  # on the node itself (the DDS graph may lag)
        return [sub.topic_name for sub in node.subscriptions].count("/clock")

    assert clock is not None and clock_subs() == 1  # rclpy's time source
    release_sim_clock(node)
    assert ros.spin_until(lambda: clock_subs() == 0, 5.0)
    assert is_lockstep(node)
    assert node.get_parameter("use_sim_time").value is False
    # The node clock is the wall clock now (log stamps), not a sim clock stuck at 0.
    assert abs(node.get_clock().now().nanoseconds - time.time_ns()) < 5e9


def test_a_realtime_node_is_left_alone(ros):
    node = _node(ros, "realtime", sim_time=False)
    release_sim_clock(node)
    assert not is_lockstep(node)
    assert node.get_parameter("use_sim_time").value is False
