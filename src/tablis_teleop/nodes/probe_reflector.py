"""Echo delay probes from inside a control process (thesis Fig 5.3).

Any node that runs a control loop embeds one ``ProbeReflector``: it answers
``/delay/probe/<segment>/out`` on ``/delay/probe/<segment>/back`` with its own
wall time and name, so the boundary prober measures the delay down to that
control process. Probes are answered in the subscription callback, i.e. as
soon as the node's executor gets to them, like the thesis' reflecting RTC.

A probe that carries sim times (the link in sim time,
:mod:`~tablis_teleop.core.network.sim_probe`) is stamped with the node's
control cycle at or after its due time: the cycle in which the node's inbox
would have released it. That stamp is computed, not read off the node's
clock, because a probe is not part of the lockstep and may reach the process
(in wall time) after the node's clock has passed its due time.
"""

from __future__ import annotations

from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from tablis_interfaces.msg import DelayProbe

from tablis_teleop.core.network.sim_probe import reflect_time_ns
from tablis_teleop.nodes.base import wall_ns
from tablis_teleop.topics import delay_probe_topics

# Best effort like the thesis' UDP link, but a deep history: after a link
# stall the delayed probes arrive in one burst, and every one of them must be
# timed (a shallow KEEP_LAST would silently drop the oldest, most delayed).
PROBE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=200, reliability=ReliabilityPolicy.BEST_EFFORT
)


#: (outgoing, returning) topic names of one delay segment.
probe_topics = delay_probe_topics


class ProbeReflector:
    """Subscribes to a segment's outgoing probes and echoes them back."""

    def __init__(self, node: Node, segment: str, cycle_period_ns: int) -> None:
        out_topic, back_topic = probe_topics(segment)
        self._name = node.get_fully_qualified_name()
        self._pub = node.create_publisher(DelayProbe, back_topic, PROBE_QOS)
        self._sub = node.create_subscription(DelayProbe, out_topic, self._on_probe, PROBE_QOS)
        self.cycle_period_ns = int(cycle_period_ns)
        self.reflected = 0

    def _on_probe(self, probe: DelayProbe) -> None:
        probe.reflected_wall_ns = wall_ns()
        probe.reflected_by = self._name
        if probe.sim_time:
            probe.reflected_sim_ns = reflect_time_ns(probe.due_sim_ns, self.cycle_period_ns)
        self._pub.publish(probe)
        self.reflected += 1
