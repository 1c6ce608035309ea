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

Parameters: role, segments (string array), link_segments (the segments whose
probes cross the master-slave link), probe_rate_hz (1-1000), stats_period_s,
loss_timeout_s, reflector_period_s, lockstep.* (set by the orchestrator).

Clocks. Every probe's round trip is measured in wall time (CLOCK_REALTIME):
the real DDS crossing. With the link in sim time (a lockstep graph with
``lockstep.link_mode`` sim) probes are also sent on a grid of sim time and
take the link's path in sim time (:mod:`~tablis_teleop.core.network.sim_probe`):
each completed probe carries both round trips, and each window is published
twice, ``clock`` "sim" and "wall". Timers run on the node's clock (sim time in
a lockstep graph), so a window covers ``stats_period_s`` of the robot's time.

Bad input: an echo with an unknown sequence number, from another segment, or
arriving after the loss timeout is counted (``ignored_echoes``) and dropped;
a probe not back within ``loss_timeout_s`` counts as lost (in sim time: one
the link model dropped, or one not back by its sent time + the timeout).
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field, replace

from rclpy.node import Node
from tablis_interfaces.msg import DelayProbe
from tablis_interfaces.msg import DelayStatistics as DelayStatisticsMsg

from tablis_teleop.conversions import to_msg
from tablis_teleop.core.config import param, require
from tablis_teleop.core.network.delay_stats import DelayWindow, DelayWindowConfig
from tablis_teleop.core.network.profiles import load_profile
from tablis_teleop.core.network.sim_probe import LOST, SimProbePath
from tablis_teleop.nodes.base import RELIABLE_QOS, run_node, wall_ns
from tablis_teleop.nodes.lockstep import LockstepConfig, is_lockstep
from tablis_teleop.nodes.params import declare_params
from tablis_teleop.nodes.probe_reflector import PROBE_QOS, ProbeReflector, probe_topics
from tablis_teleop.topics import DELAY_COMPLETED, DELAY_STATISTICS

STATISTICS_TOPIC = DELAY_STATISTICS
COMPLETED_TOPIC = DELAY_COMPLETED


@dataclass(frozen=True)
class DelayProberConfig:
    """Parameters of the delay_prober node."""

    role: str = param(
        "boundary",
        "boundary (sends probes) or reflector (echoes them)",
        choices=("boundary", "reflector"),
    )
    segments: tuple[str, ...] = param(("master", "slave"), "segments to probe / reflect")
    link_segments: tuple[str, ...] = param(
        (), "segments whose probes cross the master-slave link (sim-time link only)"
    )
    probe_rate_hz: float = param(100.0, "probes per second per segment", lo=1.0, hi=1000.0)
    stats_period_s: float = param(1.0, "statistics window and publish period (s)", lo=0.05, hi=60.0)
    loss_timeout_s: float = param(1.0, "a probe not back within this is lost (s)", lo=0.01, hi=60.0)
    reflector_period_s: float = param(
        0.001, "reflector role: its cycle in sim time (s)", lo=1e-5, hi=1.0
    )
    lockstep: LockstepConfig = field(default_factory=LockstepConfig)

    def __post_init__(self) -> None:
        segments = self.segments
        require(
            len(segments) > 0 and all(segments),
            "DelayProberConfig",
            "segments",
            segments,
            "needs at least one non-empty segment name",
        )
        require(
            len(set(segments)) == len(segments),
            "DelayProberConfig",
            "segments",
            segments,
            "segment names must be unique",
        )
        unknown = sorted(set(self.link_segments) - set(segments))
        require(
            not unknown,
            "DelayProberConfig",
            "link_segments",
            self.link_segments,
            f"names segments that are not probed: {unknown}",
        )


class DelayProber(Node):
    """See module docstring."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("delay_prober", **kwargs)
        self.params = declare_params(self, DelayProberConfig)
        config = self.params.config
        self.reflectors: list[ProbeReflector] = []
        self.windows: dict[str, DelayWindow] = {}
        self.sim_windows: dict[str, DelayWindow] = {}
        self.ignored_echoes = 0
        self.sim_time = is_lockstep(self) and config.lockstep.link_mode == "sim"
        if config.role == "reflector":
            period_ns = round(config.reflector_period_s * 1e9)
            self.reflectors.append(ProbeReflector(self, config.segments[0], period_ns))
            self.get_logger().info(f"reflecting segment {config.segments[0]!r}")
            return
        window_config = DelayWindowConfig(loss_timeout_s=config.loss_timeout_s)
        self._period_ns = round(1e9 / config.probe_rate_hz)
        self._profile = load_profile(config.lockstep.link_profile) if self.sim_time else None
        self._paths: dict[str, SimProbePath] = {}
        self._next_sim_ns: int | None = None
        self._returns: list[tuple[int, int, str, DelayProbe]] = []  # (back_ns, seq, segment, echo)
        self._out = {}
        self._subs = []
        for segment in config.segments:
            out_topic, back_topic = probe_topics(segment)
            self.windows[segment] = DelayWindow(segment, window_config)
            if self.sim_time:
                self.sim_windows[segment] = DelayWindow(segment, window_config)
            self._out[segment] = self.create_publisher(DelayProbe, out_topic, PROBE_QOS)
            self._subs.append(self.create_subscription(
                DelayProbe, back_topic, lambda m, s=segment: self._on_echo(s, m), PROBE_QOS
            ))  # fmt: skip
        self._seq = 0
        self._stats_pub = self.create_publisher(DelayStatisticsMsg, STATISTICS_TOPIC, RELIABLE_QOS)
        self._completed_pub = self.create_publisher(DelayProbe, COMPLETED_TOPIC, PROBE_QOS)
        self._probe_timer = self.create_timer(1.0 / config.probe_rate_hz, self._send_probes)
        self._stats_timer = self.create_timer(config.stats_period_s, self._publish_stats)
        self.get_logger().info(
            f"probing {list(config.segments)} at {config.probe_rate_hz:g} Hz, "
            f"statistics every {config.stats_period_s:g} s, "
            + ("round trips in sim and wall time" if self.sim_time else "round trips in wall time")
        )

    # --- sending --------------------------------------------------------------------
    def _send_probes(self) -> None:
        if not self.sim_time:
            self._send(wall_ns(), None)
            return
        now_sim = self.get_clock().now().nanoseconds
        if self._next_sim_ns is None:
            self._next_sim_ns = now_sim // self._period_ns * self._period_ns
            self._make_paths(self._next_sim_ns)
        # One probe per grid stamp the clock has passed (a timer tick may cover several).
        while self._next_sim_ns <= now_sim:
            self._send(wall_ns(), self._next_sim_ns)
            self._next_sim_ns += self._period_ns
        self._release_returns(now_sim)

    def _make_paths(self, start_ns: int) -> None:
        config = self.params.config
        for segment in config.segments:
            profile = self._profile if segment in config.link_segments else None
            self._paths[segment] = SimProbePath(
                segment, profile, config.lockstep.link_seed, self._period_ns, start_ns
            )

    def _send(self, now_wall_ns: int, sent_sim_ns: int | None) -> None:
        self._seq += 1
        for segment, pub in self._out.items():
            self.windows[segment].on_sent(self._seq, now_wall_ns * 1e-9)
            probe = DelayProbe(seq=self._seq, segment=segment, sent_wall_ns=now_wall_ns)
            if sent_sim_ns is not None:
                self.sim_windows[segment].on_sent(self._seq, sent_sim_ns * 1e-9)
                probe.sim_time = True
                probe.sent_sim_ns = sent_sim_ns
                probe.due_sim_ns = self._paths[segment].outbound(sent_sim_ns)
            pub.publish(probe)

    # --- echoes ---------------------------------------------------------------------
    def _on_echo(self, segment: str, echo: DelayProbe) -> None:
        now_ns = wall_ns()
        if echo.segment != segment or echo.reflected_wall_ns == 0:
            self.ignored_echoes += 1
            return
        wall_rtt_s = self.windows[segment].on_returned(echo.seq, now_ns * 1e-9)
        echo.returned_wall_ns = now_ns
        if not self.sim_time:
            if wall_rtt_s is None:
                self.ignored_echoes += 1
                return
            self._completed_pub.publish(echo)
            return
        # The sim-time path does not depend on how late the echo is in wall time.
        if not echo.sim_time or not self.sim_windows[segment].is_pending(echo.seq):
            self.ignored_echoes += 1
            return
        back_ns = self._paths[segment].inbound(echo.reflected_sim_ns)
        echo.returned_sim_ns = back_ns
        if back_ns == LOST:
            # Lost in sim time: the sim window counts it when its timeout expires.
            self._completed_pub.publish(echo)
            return
        heapq.heappush(self._returns, (back_ns, echo.seq, segment, echo))
        self._release_returns(self.get_clock().now().nanoseconds)

    def _release_returns(self, now_sim_ns: int) -> None:
        """Complete the echoes whose sim return time the boundary's clock has reached."""
        while self._returns and self._returns[0][0] <= now_sim_ns:
            back_ns, seq, segment, echo = heapq.heappop(self._returns)
            self.sim_windows[segment].on_returned(seq, back_ns * 1e-9)
            self._completed_pub.publish(echo)

    # --- statistics -----------------------------------------------------------------
    def _publish_stats(self) -> None:
        now_ns = wall_ns()
        for window in self.windows.values():
            self._stats_pub.publish(to_msg(window.summary(now_ns * 1e-9, now_ns)))
        if not self.sim_time:
            return
        now_sim = self.get_clock().now().nanoseconds
        self._release_returns(now_sim)
        for window in self.sim_windows.values():
            stats = window.summary(now_sim * 1e-9, now_sim)
            self._stats_pub.publish(to_msg(replace(stats, clock="sim")))


CONFIG = DelayProberConfig


def main(args: list[str] | None = None) -> int:
    """Process entry point."""
    return run_node(DelayProber, args)


if __name__ == "__main__":
    raise SystemExit(main())
