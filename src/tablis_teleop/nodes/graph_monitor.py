"""graph_monitor: readiness reports for the orchestrator, and the bag recorder.

One runs on every host of a graph. Every ``report_period_s`` it lists the
nodes and topics it can discover and prints one JSON line on stdout when that
changes (``{"monitor": {"nodes": [...], "outputs_seen": [...]}}``), which the
orchestrator reads to decide when the graph is ready (plus ``sim_time_s``
from ``/clock`` in lockstep runs, where the duration counts sim time). An
expected output that is not recorded is watched until its first message only
(then its subscription goes), and ``/clock`` is read at each report
(:class:`~tablis_teleop.nodes.on_demand.OnDemandReader`), not per sample: after
readiness a monitor that does not record costs the graph next to nothing. With ``bag_path`` set
it subscribes (serialized, best effort) to every topic that a node of
``record_nodes`` publishes (all topics when empty), except ``skip_topics``
(in a two-host graph: what the link gateway brings from the other host, which
that host's bag has), and writes a rosbag2 MCAP
bag; ``recording_stats.json`` beside it has per-topic received and
DDS-reported lost counts.

Log times. With ``log_time: sim`` (the orchestrator sets it in lockstep runs)
each message is logged at the host's sim clock when the recorder received it
(the newest ``/clock`` sample seen, as ``ros2 bag record --use-sim-time``
does; 0 before the first), so a bag's timeline is the run's sim duration in
Foxglove, ``rosbags`` and ``ros2 bag``. Within a 10 ms batch a message may be
logged a step after its own stamp; the stamps in the messages are exact, and
the wall times stay in their trace stamps. ``log_time: wall``: reception wall
time.

Parameters: expected_outputs (topics whose first message is reported),
bag_path, record_nodes, skip_topics, log_time, report_period_s. Wall clock only. Messages are
served in 10 ms batches (``EXECUTOR_BATCH_S``): a recorder needs no lower
latency, and one wake-up per batch costs far less CPU than one per message.

Failure behaviour: a topic of an unknown message type is skipped and listed
in the stats; the bag is closed on SIGINT/SIGTERM (a SIGKILL leaves an MCAP
without its summary, which readers can still scan).
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass

from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg

from tablis_teleop import wire
from tablis_teleop.core.config import param
from tablis_teleop.nodes.base import run_node, wall_ns
from tablis_teleop.nodes.on_demand import OnDemandReader, helper_node
from tablis_teleop.nodes.params import declare_params
from tablis_teleop.orchestrator.recorder import BagRecorder, clock_ns_from_cdr
from tablis_teleop.topics import CLOCK

_RECORD_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=200, reliability=ReliabilityPolicy.BEST_EFFORT
)
_NEVER_RECORDED = ("/parameter_events",)


@dataclass(frozen=True)
class GraphMonitorConfig:
    """Parameters of graph_monitor."""

    expected_outputs: tuple[str, ...] = param((), "topics whose first message is reported")
    bag_path: str = param("", "rosbag2 directory to write; empty: do not record")
    record_nodes: tuple[str, ...] = param((), "record only topics published by these nodes")
    skip_topics: tuple[str, ...] = param((), "never record these (another host's bag has them)")
    log_time: str = param(
        "wall",
        "bag log times: reception wall time, or the host's sim clock at reception",
        choices=("wall", "sim"),
    )
    report_period_s: float = param(0.25, "discovery poll period (s)", lo=0.05, hi=10.0)


CONFIG = GraphMonitorConfig


def _msg_class(type_name: str) -> type | None:
    try:
        return wire.message_class(type_name)
    except (ImportError, AttributeError, ValueError, TypeError):
        return None


class GraphMonitor(Node):
    """See module docstring."""

    # Served in 10 ms batches (nodes/executor.py): one wait set rebuild over ~40
    # subscriptions per batch instead of per message; depth 200 covers a batch.
    EXECUTOR_BATCH_S = 0.01

    def __init__(self, **kwargs: object) -> None:
        super().__init__("graph_monitor", **kwargs)
        self.config = declare_params(self, GraphMonitorConfig).config
        self.recorder = BagRecorder(self.config.bag_path) if self.config.bag_path else None
        self._subs: dict[str, object] = {}
        self._recorded: set[str] = set()
        self._outputs_seen: set[str] = set()
        self._watch_done: set[str] = set()  # readiness-only topics whose first message came
        self._last_report = ""
        self._sim_time_s: float | None = None
        self._last_sim_report = -1.0
        # Sim-time log times: the newest sample of this host's clock (remapped /clock).
        self._clock_topic = self.resolve_topic_name(CLOCK)
        self._log_clock_ns: int | None = 0 if self.config.log_time == "sim" else None
        # Lockstep runs: the orchestrator measures run length in sim time.
        self._clock_reader = OnDemandReader(helper_node(self), ClockMsg, CLOCK)
        self._timer = self.create_timer(self.config.report_period_s, self._poll)

    def _wanted(self, topic: str) -> bool:
        if topic in _NEVER_RECORDED or topic in self.config.skip_topics:
            return False
        if not self.config.record_nodes:
            return True
        publishers = self.get_publishers_info_by_topic(topic)
        fqns = {f"{p.node_namespace.rstrip('/')}/{p.node_name}" for p in publishers}
        return bool(fqns & set(self.config.record_nodes))

    def _subscribe(self, topic: str, type_name: str) -> None:
        cls = _msg_class(type_name)
        if cls is None:
            return
        record = self.recorder is not None and self._wanted(topic)
        if record and not self.recorder.add_topic(topic, type_name):
            record = False
        clock = self._log_clock_ns is not None and topic == self._clock_topic
        if not record and not clock and topic not in self.config.expected_outputs:
            return
        if record:
            self._recorded.add(topic)
        events = SubscriptionEventCallbacks(
            message_lost=(
                lambda info, t=topic: self.recorder.count_lost(t, info.total_count_change)
            )
            if record else None
        )  # fmt: skip
        self._subs[topic] = self.create_subscription(
            cls, topic, lambda data, t=topic, r=record: self._on_message(t, data, r),
            _RECORD_QOS, raw=True, event_callbacks=events,
        )  # fmt: skip

    def _on_message(self, topic: str, data: bytes, record: bool) -> None:
        if self._log_clock_ns is not None:
            if topic == self._clock_topic:
                clock_ns = clock_ns_from_cdr(data)
                if clock_ns is not None:
                    self._log_clock_ns = max(self._log_clock_ns, clock_ns)
            if record:
                self.recorder.write(topic, self._log_clock_ns, data)
        elif record:
            self.recorder.write(topic, wall_ns(), data)
        if topic in self.config.expected_outputs and topic not in self._outputs_seen:
            self._outputs_seen.add(topic)
            if not record and topic != self._clock_topic:  # readiness only: let go at next poll
                self._watch_done.add(topic)  # (not here: the executor may still drain it)
            self._report()

    def _poll(self) -> None:
        for topic in self._watch_done & self._subs.keys():
            if topic not in self._recorded:
                self.destroy_subscription(self._subs.pop(topic))
        for topic, types in self.get_topic_names_and_types():
            if topic in self._watch_done and not self._should_record(topic):
                continue
            if topic not in self._subs and types:
                self._subscribe(topic, types[0])
            elif topic in self._subs and topic not in self._recorded and self._should_record(topic):
                # Watched for readiness before its publisher was known (a
                # subscriber made the topic appear first): now record it too.
                self.destroy_subscription(self._subs.pop(topic))
                self._subscribe(topic, types[0])
        self._report()

    def _should_record(self, topic: str) -> bool:
        return self.recorder is not None and self._wanted(topic)

    def _report(self) -> None:
        clock = self._clock_reader.take()
        if clock is not None:
            self._sim_time_s = clock.clock.sec + clock.clock.nanosec * 1e-9
        nodes = sorted(
            f"{ns.rstrip('/')}/{name}" for name, ns in self.get_node_names_and_namespaces()
        )
        body: dict[str, object] = {"nodes": nodes, "outputs_seen": sorted(self._outputs_seen)}
        if self._sim_time_s is not None and self._sim_time_s != self._last_sim_report:
            self._last_sim_report = self._sim_time_s
            body["sim_time_s"] = self._sim_time_s
        report = json.dumps({"monitor": body})
        if report != self._last_report:
            self._last_report = report
            print(report, file=sys.stdout, flush=True)

    def destroy_node(self) -> None:
        """Close the bag before the node goes."""
        if self.recorder is not None:
            self.recorder.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Process entry point."""
    return run_node(GraphMonitor, args)


if __name__ == "__main__":
    raise SystemExit(main())
