"""graph_monitor: a topic watched for readiness is recorded once its recorded publisher appears."""

from __future__ import annotations

from builtin_interfaces.msg import Time
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from tablis_teleop.analysis.bags import read_topics
from tablis_teleop.nodes.graph_monitor import GraphMonitor

TOPIC = "/master/state_like"


def test_subscriber_first_then_recorded_publisher(ros, tmp_path):
    bag = tmp_path / "bag"
    # A subscriber makes the topic appear before anyone publishes it (a
    # cross-host reader does this in the bilateral graph).
    ros.probe.create_subscription(String, TOPIC, lambda _m: None, 10)
    monitor = ros.add(GraphMonitor, parameter_overrides=[
        Parameter("bag_path", value=str(bag)),
        Parameter("record_nodes", value=["/talker"]),
        Parameter("expected_outputs", value=[TOPIC]),
        Parameter("report_period_s", value=0.1),
    ])  # fmt: skip
    ros.spin_for(0.5)  # the monitor sees the topic with no publisher: watch only
    talker = ros.add(lambda **kw: Node("talker", **kw))
    pub = talker.create_publisher(String, TOPIC, 10)
    sent = 0

    def recorded_some() -> bool:
        nonlocal sent
        pub.publish(String(data=f"m{sent}"))
        sent += 1
        return TOPIC in monitor._recorded and sent > 30

    assert ros.spin_until(recorded_some, timeout_s=10.0)
    for k in range(20):  # after the switch, every message goes into the bag
        pub.publish(String(data=f"after{k}"))
        ros.spin_for(0.02)
    monitor.destroy_node()  # closes the bag
    messages = [m for _h, topic, _t, m in read_topics(bag, (TOPIC,)) if topic == TOPIC]
    assert [m.data for m in messages if m.data.startswith("after")] == [
        f"after{k}" for k in range(20)
    ]


def test_a_watched_output_is_let_go_after_its_first_message_and_clock_is_read_at_reports(ros):
    monitor = ros.add(GraphMonitor, parameter_overrides=[
        Parameter("expected_outputs", value=[TOPIC]),
        Parameter("report_period_s", value=0.1),
    ])  # fmt: skip
    talker = ros.add(lambda **kw: Node("talker", **kw))
    pub = talker.create_publisher(String, TOPIC, 10)
    clock = talker.create_publisher(Clock, "/clock", 10)
    assert ros.spin_until(lambda: pub.get_subscription_count() == 1, timeout_s=10.0)

    def seen() -> bool:
        pub.publish(String(data="x"))
        return TOPIC in monitor._outputs_seen

    assert ros.spin_until(seen, timeout_s=10.0)
    # Readiness needs the first message only: the subscription goes and the
    # next polls do not bring it back.
    # (Checked on the monitor itself: the DDS graph count can still hold a
    # participant of an earlier test in this process for a moment.)
    assert ros.spin_until(lambda: TOPIC not in monitor._subs, timeout_s=5.0)
    ros.spin_for(0.5)
    assert TOPIC not in monitor._subs
    assert [sub.topic_name for sub in monitor.subscriptions].count("/clock") == 0
    assert monitor._clock_reader.topic == "/clock"  # read on demand (no executor serves it)

    def sim_time_reported() -> bool:
        clock.publish(Clock(clock=Time(sec=3, nanosec=500_000_000)))
        return monitor._sim_time_s == 3.5

    assert ros.spin_until(sim_time_reported, timeout_s=5.0)


def test_sim_log_times_are_the_host_clock_at_reception(ros, tmp_path):
    """log_time sim: every message is logged at the newest /clock sample, 0 before one."""
    bag = tmp_path / "bag"
    monitor = ros.add(GraphMonitor, parameter_overrides=[
        Parameter("bag_path", value=str(bag)),
        Parameter("record_nodes", value=["/talker"]),
        Parameter("log_time", value="sim"),
        Parameter("report_period_s", value=0.1),
    ])  # fmt: skip
    talker = ros.add(lambda **kw: Node("talker", **kw))
    pub = talker.create_publisher(String, TOPIC, 10)
    clock = talker.create_publisher(Clock, "/clock", 10)
    assert ros.spin_until(
        lambda: {TOPIC, "/clock"} <= monitor._recorded and pub.get_subscription_count() == 1,
        timeout_s=10.0,
    )
    pub.publish(String(data="before"))
    ros.spin_for(0.2)
    for k in range(1, 6):  # clock at k + 0.5 s, then one message
        clock.publish(Clock(clock=Time(sec=k, nanosec=500_000_000)))
        ros.spin_for(0.1)
        pub.publish(String(data=f"at{k}"))
        ros.spin_for(0.1)
    monitor.destroy_node()
    logged = {m.data: t for _h, topic, t, m in read_topics(bag, (TOPIC,)) if topic == TOPIC}
    assert logged == {"before": 0, **{f"at{k}": k * 10**9 + 500_000_000 for k in range(1, 6)}}
