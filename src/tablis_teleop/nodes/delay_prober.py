"""delay_prober: network/processing delay between the master and slave systems.

Thesis 5.3 (Fig 5.3): a node at the boundary between the two systems sends
time-stamped probes into each side's control process, which echoes them at
once; the round trip is that segment's delay.

Roles (parameter ``role``):

* ``boundary``: every ``1/probe_rate_hz`` s sends one probe per segment on
  ``/delay/probe/<segment>/out`` (DelayProbe, best effort), matches echoes on
  ``/delay/probe/<segment>/back``, republishes each completed probe on
  ``/delay/completed`` (for delay-over-time plots) and publishes one
  ``/delay/statistics`` (DelayStatistics, reliable) per segment every
  ``stats_period_s`` covering the probes of that window.
* ``reflector``: hosts a :class:`ProbeReflector` for ``segments[0]``; control
  nodes embed the same class instead.

Parameters: role, segments (string array), probe_rate_hz (1-1000),
stats_period_s, loss_timeout_s. Clock: wall time (CLOCK_REALTIME), also in
lockstep runs, because delay is a wall-clock quantity.

Bad input: an echo with an unknown sequence number, from another segment, or
arriving after the loss timeout is counted (``ignored_echoes``) and dropped;
a probe not back within ``loss_timeout_s`` counts as lost.
"""

from __future__ import annotations

from dataclasses import dataclass

from rclpy.node import Node
from tablis_interfaces.msg import DelayProbe
from tablis_interfaces.msg import DelayStatistics as DelayStatisticsMsg

from tablis_teleop.conversions import to_msg
from tablis_teleop.core.config import param, require
from tablis_teleop.core.network.delay_stats import DelayWindow, DelayWindowConfig
from tablis_teleop.nodes.base import RELIABLE_QOS, run_node, wall_ns
from tablis_teleop.nodes.params import declare_params
from tablis_teleop.nodes.probe_reflector import PROBE_QOS, ProbeReflector, probe_topics

STATISTICS_TOPIC = "/delay/statistics"
COMPLETED_TOPIC = "/delay/completed"


@dataclass(frozen=True)
class DelayProberConfig:
    """Parameters of the delay_prober node."""

    role: str = param("boundary", "boundary (sends probes) or reflector (echoes them)",
                      choices=("boundary", "reflector"))  # fmt: skip
    segments: tuple[str, ...] = param(("master", "slave"), "segments to probe / reflect")
    probe_rate_hz: float = param(100.0, "probes per second per segment", lo=1.0, hi=1000.0)
    stats_period_s: float = param(1.0, "statistics window and publish period (s)", lo=0.05, hi=60.0)
    loss_timeout_s: float = param(1.0, "a probe not back within this is lost (s)", lo=0.01, hi=60.0)

    def __post_init__(self) -> None:
        require(len(self.segments) > 0 and all(self.segments), "DelayProberConfig", "segments",
                self.segments, "needs at least one non-empty segment name")  # fmt: skip
        require(len(set(self.segments)) == len(self.segments), "DelayProberConfig", "segments",
                self.segments, "segment names must be unique")  # fmt: skip


class DelayProber(Node):
    """See module docstring."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("delay_prober", **kwargs)
        self.params = declare_params(self, DelayProberConfig)
        config = self.params.config
        self.reflectors: list[ProbeReflector] = []
        self.windows: dict[str, DelayWindow] = {}
        self.ignored_echoes = 0
        if config.role == "reflector":
            self.reflectors.append(ProbeReflector(self, config.segments[0]))
            self.get_logger().info(f"reflecting segment {config.segments[0]!r}")
            return
        window_config = DelayWindowConfig(loss_timeout_s=config.loss_timeout_s)
        self._out = {}
        self._subs = []
        for segment in config.segments:
            out_topic, back_topic = probe_topics(segment)
            self.windows[segment] = DelayWindow(segment, window_config)
            self._out[segment] = self.create_publisher(DelayProbe, out_topic, PROBE_QOS)
            self._subs.append(self.create_subscription(
                DelayProbe, back_topic, lambda m, s=segment: self._on_echo(s, m), PROBE_QOS
            ))  # fmt: skip
        self._seq = 0
        self._stats_pub = self.create_publisher(DelayStatisticsMsg, STATISTICS_TOPIC, RELIABLE_QOS)
        self._completed_pub = self.create_publisher(DelayProbe, COMPLETED_TOPIC, PROBE_QOS)
        # Wall-clock timers: probes measure real delay even when the graph runs on sim time.
        self._probe_timer = self.create_timer(1.0 / config.probe_rate_hz, self._send_probes)
        self._stats_timer = self.create_timer(config.stats_period_s, self._publish_stats)
        self.get_logger().info(
            f"probing {list(config.segments)} at {config.probe_rate_hz:g} Hz, "
            f"statistics every {config.stats_period_s:g} s"
        )

    def _send_probes(self) -> None:
        self._seq += 1
        now_ns = wall_ns()
        for segment, pub in self._out.items():
            self.windows[segment].on_sent(self._seq, now_ns * 1e-9)
            pub.publish(DelayProbe(seq=self._seq, segment=segment, sent_wall_ns=now_ns))

    def _on_echo(self, segment: str, echo: DelayProbe) -> None:
        now_ns = wall_ns()
        if echo.segment != segment or echo.reflected_wall_ns == 0:
            self.ignored_echoes += 1
            return
        if self.windows[segment].on_returned(echo.seq, now_ns * 1e-9) is None:
            self.ignored_echoes += 1
            return
        echo.returned_wall_ns = now_ns
        self._completed_pub.publish(echo)

    def _publish_stats(self) -> None:
        now_ns = wall_ns()
        for window in self.windows.values():
            self._stats_pub.publish(to_msg(window.summary(now_ns * 1e-9, now_ns)))


CONFIG = DelayProberConfig


def main(args: list[str] | None = None) -> int:
    """Process entry point."""
    return run_node(DelayProber, args)


if __name__ == "__main__":
    raise SystemExit(main())
