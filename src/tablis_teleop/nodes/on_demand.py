"""The newest sample of a topic, read when a node needs it instead of per message.

A node that looks at a 500 Hz stream only on an occasional event (the mode
manager reads the hand loads when a mode request comes) would otherwise wake
its executor for every sample; with rclpy's stock executor, which such a node
needs for its service clients, that is ~1-2 ms of CPU per sample. An
:class:`OnDemandReader` keeps a depth-1 DDS reader that no executor serves:
DDS keeps only the newest sample, and :meth:`OnDemandReader.take` decodes it
(:mod:`tablis_teleop.wire`) when asked.

The readers live on a helper node ``<owner>_on_demand`` in the owner's
context and namespace (it shows in ``ros2 node list``); it has no parameter
services and no /rosout, and is never added to an executor.
"""

from __future__ import annotations

from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from tablis_teleop import wire

# Best effort and volatile match every publisher's QoS; depth 1: the newest only.
ON_DEMAND_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)


def helper_node(owner: Node) -> Node:
    """The node that holds ``owner``'s on-demand readers (never spun)."""
    return Node(
        f"{owner.get_name()}_on_demand",
        namespace=owner.get_namespace(),
        context=owner.context,
        start_parameter_services=False,
        enable_rosout=False,
    )


class OnDemandReader:
    """Newest sample of ``topic`` (a light message, or None before the first)."""

    def __init__(self, helper: Node, msg_type: type, topic: str) -> None:
        self.topic = topic
        self._decode = wire.codec(wire.type_name(msg_type)).decode_from
        self._sub = helper.create_subscription(
            msg_type, topic, lambda _data: None, ON_DEMAND_QOS, raw=True
        )
        self.latest: Any = None
        self.taken = 0  # samples read (not counting the ones DDS replaced before a read)

    def take(self) -> Any:
        """The newest sample received so far (the previous one if nothing came since)."""
        raw = None
        while (taken := self._sub.handle.take_message(self._sub.msg_type, True)) is not None:
            raw = taken[0]
        if raw is not None:
            self.latest, _ = self._decode(memoryview(raw)[4:], 0)
            self.taken += 1
        return self.latest
