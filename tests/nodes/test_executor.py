"""LeanExecutor: the callbacks a node process needs, in order, and its refusals."""

from __future__ import annotations

import os
import time

import pytest
import rclpy
from rcl_interfaces.srv import SetParameters
from rclpy.context import Context
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from std_msgs.msg import Int32

from tablis_teleop.core.lockstep import LockstepStall
from tablis_teleop.nodes.base import make_executor
from tablis_teleop.nodes.executor import LeanExecutor, UnsupportedNode


class _Echo(Node):
    """Echoes /in to /out (+1000), records raw /in bytes and wall-timer ticks."""

    def __init__(self, **kwargs) -> None:
        super().__init__("lean_echo", **kwargs)
        self.declare_parameter("gain", 1.0)
        self.raw: list[bytes] = []
        self.ticks = 0
        self._out = self.create_publisher(Int32, "/out", 20)
        self.create_subscription(Int32, "/in", self._on_in, 20)
        self.create_subscription(Int32, "/in", self.raw.append, 20, raw=True)
        self.create_timer(0.01, self._tick)

    def _on_in(self, msg: Int32) -> None:
        if msg.data < 0:
            raise LockstepStall("test", "/in", msg.data, 0.0)
        self._out.publish(Int32(data=msg.data + 1000))

    def _tick(self) -> None:
        self.ticks += 1


def _spin_both(ros, lean: LeanExecutor, predicate, timeout_s: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        lean.spin_once(timeout_sec=0.005)
        ros.executor.spin_once(timeout_sec=0.005)
    return predicate()


@pytest.fixture
def echo(ros):
    node = _Echo(context=ros.context)
    lean = LeanExecutor()
    lean.add_node(node)
    yield node, lean
    lean.shutdown()
    node.destroy_node()


def test_subscriptions_plain_and_raw_timers_and_publishing(ros, echo):
    node, lean = echo
    pub = ros.publisher(Int32, "/in")
    out = ros.collect(Int32, "/out")
    assert _spin_both(ros, lean, lambda: pub.get_subscription_count() == 2)
    for k in range(5):
        pub.publish(Int32(data=k))
    assert _spin_both(ros, lean, lambda: len(out) == 5 and len(node.raw) == 5)
    assert [m.data for m in out] == [1000, 1001, 1002, 1003, 1004]
    assert [deserialize_message(b, Int32).data for b in node.raw] == [0, 1, 2, 3, 4]
    assert _spin_both(ros, lean, lambda: node.ticks >= 3)


def test_entities_made_or_destroyed_while_spinning_are_served_from_the_next_wait(ros, echo):
    """The executor keeps its entity lists between waits; rclpy's wake() renews them."""
    node, lean = echo
    assert node.executor is lean
    late: list[int] = []
    pub = ros.publisher(Int32, "/late_in")
    lean.spin_once(timeout_sec=0.01)  # lists built without /late_in
    sub = node.create_subscription(Int32, "/late_in", lambda m: late.append(m.data), 20)
    assert _spin_both(ros, lean, lambda: pub.get_subscription_count() == 1)
    pub.publish(Int32(data=7))
    assert _spin_both(ros, lean, lambda: late == [7])
    node.destroy_subscription(sub)
    pub.publish(Int32(data=8))
    in_pub = ros.publisher(Int32, "/in")
    assert _spin_both(ros, lean, lambda: in_pub.get_subscription_count() == 2)
    in_pub.publish(Int32(data=1))
    assert _spin_both(ros, lean, lambda: len(node.raw) == 1)  # the others are still served
    assert late == [7]


def test_a_batching_executor_drains_every_queued_message_in_one_wake_up(ros):
    node = _Echo(context=ros.context)
    lean = LeanExecutor(batch_period_s=0.01)
    lean.add_node(node)
    try:
        pub = ros.publisher(Int32, "/in")
        assert _spin_both(ros, lean, lambda: pub.get_subscription_count() == 2)
        for k in range(8):
            pub.publish(Int32(data=k))
        time.sleep(0.3)  # all eight queued in the node's readers (depth 20)
        lean.spin_once(timeout_sec=0.1)
        assert [deserialize_message(b, Int32).data for b in node.raw] == list(range(8))
    finally:
        lean.shutdown()
        node.destroy_node()
    unbatched = LeanExecutor()
    assert unbatched.batch_period_s == 0.0
    with pytest.raises(ValueError, match="batch_period_s"):
        LeanExecutor(batch_period_s=-1.0)


def test_qos_events_the_node_asked_for_are_served(ros):
    """A subscription's matched event (like the recorder's message-lost count) reaches it."""
    matched = []
    node = Node("lean_events", context=ros.context)
    node.create_subscription(
        Int32,
        "/events_in",
        lambda _m: None,
        10,
        event_callbacks=SubscriptionEventCallbacks(matched=matched.append),
    )
    lean = LeanExecutor()
    lean.add_node(node)
    try:
        ros.publisher(Int32, "/events_in")
        assert _spin_both(ros, lean, lambda: matched)
        assert matched[0].current_count == 1 and matched[0].total_count == 1
    finally:
        lean.shutdown()
        node.destroy_node()


def test_parameter_services_answer(ros, echo):
    node, lean = echo
    client = ros.probe.create_client(SetParameters, "/lean_echo/set_parameters")
    assert _spin_both(ros, lean, client.service_is_ready)
    future = client.call_async(
        SetParameters.Request(parameters=[Parameter("gain", value=2.5).to_parameter_msg()])
    )
    assert _spin_both(ros, lean, future.done)
    assert future.result().results[0].successful
    assert node.get_parameter("gain").value == 2.5


def test_a_callback_exception_propagates_unchanged(ros, echo):
    _, lean = echo
    pub = ros.publisher(Int32, "/in")
    assert _spin_both(ros, lean, lambda: pub.get_subscription_count() == 2)
    pub.publish(Int32(data=-7))
    with pytest.raises(LockstepStall, match="/in"):
        _spin_both(ros, lean, lambda: False, timeout_s=5.0)


def test_spin_ends_with_external_shutdown_when_the_context_stops():
    context = Context()
    rclpy.init(context=context, domain_id=int(os.environ["ROS_DOMAIN_ID"]))
    node = _Echo(context=context)
    node.create_timer(0.05, context.shutdown)  # as SIGINT/SIGTERM do in a node process
    lean = LeanExecutor()
    lean.add_node(node)
    started = time.monotonic()
    with pytest.raises(ExternalShutdownException):
        lean.spin()
    assert time.monotonic() - started < 5.0
    assert node.ticks >= 1
    lean.shutdown()
    node.destroy_node()


def test_a_node_with_clients_is_refused_and_gets_the_stock_executor(ros, monkeypatch):
    node = Node("with_client", context=ros.context)
    node.create_client(SetParameters, "/elsewhere/set_parameters")
    with pytest.raises(UnsupportedNode, match="with_client"):
        LeanExecutor().add_node(node)
    assert isinstance(make_executor(node), SingleThreadedExecutor)
    plain = Node("plain", context=ros.context)
    assert isinstance(make_executor(plain), LeanExecutor)
    awaiting = Node("awaiting", context=ros.context)

    async def answer(request, response):
        return response

    awaiting.create_service(SetParameters, "/awaiting/set", answer)
    with pytest.raises(UnsupportedNode, match="coroutine"):
        LeanExecutor().add_node(awaiting)
    assert isinstance(make_executor(awaiting), SingleThreadedExecutor)
    monkeypatch.setenv("TABLIS_EXECUTOR", "stock")
    other = Node("other", context=ros.context)
    assert isinstance(make_executor(other), SingleThreadedExecutor)
    for n in (node, plain, other, awaiting):
        n.destroy_node()
