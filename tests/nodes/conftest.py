"""Node test harness: an isolated rclpy Context and executor per test.

Usage::

    def test_x(ros):
        node = ros.add(MyNode, parameter_overrides=[Parameter("rate_hz", value=50.0)])
        pub = ros.publisher(Msg, "/in")
        out = ros.collect(Msg, "/out")
        pub.publish(Msg(...))
        assert ros.spin_until(lambda: len(out) >= 1, timeout_s=5.0)

Lockstep nodes (``use_sim_time``; humanoid_sim in ``mode: lockstep``) use
reliable, transient-local streams: talk to them with ``LOCKSTEP_QOS`` from
:mod:`tablis_teleop.nodes.lockstep` (a best-effort publisher does not match
their subscriptions). A deadlock-guard stall escapes the executor as
:class:`~tablis_teleop.core.lockstep.LockstepStall`: :meth:`RosHarness.spin_until_stall`.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import Any

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile

from tablis_teleop.core.lockstep import LockstepStall
from tablis_teleop.nodes.base import RELIABLE_QOS


class RosHarness:
    """Nodes under test plus a probe node, all on one private executor."""

    def __init__(self) -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=int(os.environ["ROS_DOMAIN_ID"]))
        self.executor = SingleThreadedExecutor(context=self.context)
        self.probe = Node("test_probe", context=self.context)
        self.executor.add_node(self.probe)
        self._nodes: list[Node] = [self.probe]

    def add(self, factory: Callable[..., Node], **kwargs: Any) -> Node:
        """Construct a node in this context and spin it with the others."""
        node = factory(context=self.context, **kwargs)
        self.executor.add_node(node)
        self._nodes.append(node)
        return node

    def remove(self, node: Node) -> None:
        """Stop spinning ``node`` and destroy it (as a crash would end the process' node)."""
        self.executor.remove_node(node)
        self._nodes.remove(node)
        node.destroy_node()

    def publisher(self, msg_type: type, topic: str, qos: QoSProfile = RELIABLE_QOS) -> Any:
        """A publisher on the probe node."""
        return self.probe.create_publisher(msg_type, topic, qos)

    def collect(self, msg_type: type, topic: str, qos: QoSProfile = RELIABLE_QOS) -> list[Any]:
        """A list that fills with every message received on ``topic``."""
        received: list[Any] = []
        self.probe.create_subscription(msg_type, topic, received.append, qos)
        return received

    def spin_for(self, duration_s: float) -> None:
        """Spin the executor for ``duration_s`` of wall time."""
        self.spin_until(lambda: False, duration_s)

    def spin_until(self, predicate: Callable[[], bool], timeout_s: float) -> bool:
        """Spin until ``predicate()`` holds (True) or ``timeout_s`` passes (False)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return predicate()

    def spin_until_stall(self, timeout_s: float) -> LockstepStall:
        """Spin until a node's deadlock guard raises; the error (fails after ``timeout_s``)."""
        try:
            self.spin_for(timeout_s)
        except LockstepStall as stall:
            return stall
        pytest.fail(f"no lockstep stall within {timeout_s} s")

    def close(self) -> None:
        """Destroy every node and the context."""
        for node in self._nodes:
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def ros() -> RosHarness:
    """An isolated ROS context for one test (see module docstring)."""
    harness = RosHarness()
    yield harness
    harness.close()
