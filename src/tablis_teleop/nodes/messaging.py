"""Publish and subscribe through :mod:`tablis_teleop.wire` (bytes, not rclpy objects).

The nodes' streams carry the usual ``tablis_interfaces`` types on the usual
topics and QoS; only the Python side changes: a subscription is raw and its
callback gets the *light* message (same attributes as the rclpy one), and a
publisher encodes a light message itself and hands rclpy the bytes. rclpy
messages may still be published (they go through rclpy's own conversion),
so a node converts its hot topics without touching the others.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.subscription import Subscription

from tablis_teleop import wire


class Publisher:
    """An rclpy publisher that encodes light messages itself (other attributes pass)."""

    def __init__(self, publisher: Any) -> None:
        self._publisher = publisher
        self._type = wire.type_name(publisher.msg_type)

    def publish(self, msg: Any) -> None:
        """Publish a light message (encoded here), an rclpy message or bytes."""
        if isinstance(msg, wire.LightMessage):
            msg = wire.encode(msg, self._type)
        self._publisher.publish(msg)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._publisher, name)


def publisher(node: Node, msg_type: type, topic: str, qos: QoSProfile | int) -> Publisher:
    """``node.create_publisher`` whose ``publish`` takes light messages."""
    return Publisher(node.create_publisher(msg_type, topic, qos))


def subscribe(
    node: Node, msg_type: type, topic: str, callback: Callable[[Any], None], qos: QoSProfile | int
) -> Subscription:
    """A raw subscription whose ``callback`` gets the decoded light message."""
    decode = wire.codec(wire.type_name(msg_type)).decode_from

    def on_bytes(data: bytes) -> None:
        msg, _ = decode(memoryview(data)[4:], 0)
        callback(msg)

    return node.create_subscription(msg_type, topic, on_bytes, qos, raw=True)
