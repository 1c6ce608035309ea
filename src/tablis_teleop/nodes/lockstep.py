"""Node side of the lockstep protocol: QoS, the inbox pump and the deadlock guard.

A lockstep node (``use_sim_time``, every node of a ``clock: lockstep`` graph)
feeds each received sample into its :class:`~tablis_teleop.core.lockstep.Inbox`
and runs every cycle whose inputs are complete, in stamp order. It never runs
a cycle on an older sample because one is late: if it waits longer than the
deadlock guard (``lockstep.deadlock_guard_s`` of wall time) for an input, the
process ends with exit code 1 and one line naming the stage, the topic and
the stamp (:class:`~tablis_teleop.core.lockstep.LockstepStall`); the
orchestrator stops the run and reports it. The guard starts after the
stage's first cycle (start-up waits belong to the orchestrator's readiness
timeout).

Lockstep streams are reliable with a transient-local history: a sample is
never lost between two stages (a lost one would stall the run), and a stage
that joins late still gets the samples it missed. Realtime runs keep the
best-effort streams of :mod:`tablis_teleop.nodes.base`.

Streams from the other side of the master-slave link (``lockstep.link_*``,
set by the orchestrator for the bilateral graphs): with ``link_mode`` sim the
receiving stage applies the link profile in sim time
(:class:`~tablis_teleop.core.lockstep.Released`, a
:class:`~tablis_teleop.core.network.sim_link.SimLink` per stream, seeded by
``link_seed``), so the robot feels the profile's delays whatever the machine's
speed and two runs give the same bits; with ``wall`` (per-host runs on two
real machines, where ``tc netem`` or the real Wi-Fi delays the traffic) or
``none`` the newest sample received is used.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from tablis_teleop.core.config import param
from tablis_teleop.core.lockstep import Cycle, Inbox, Latest, LockstepStall, Released, Rule
from tablis_teleop.core.network.profiles import Direction, load_profile
from tablis_teleop.core.network.sim_link import SimLink
from tablis_teleop.nodes.base import STREAM_QOS

# Depth covers the samples in flight between two stages (one per cycle) with room.
LOCKSTEP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=20,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
# Streams across the emulated link: the sender may lead the receiver by the link's
# lookahead (150 ms of delay = 75 samples at 500 Hz), and all of them must arrive.
LINK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
GUARD_CHECK_PERIOD_S = 0.5


@dataclass(frozen=True)
class LockstepConfig:
    """Lockstep parameters every lockstep node shares (``lockstep.*``)."""

    deadlock_guard_s: float = param(
        60.0,
        "stop the run when an input has not come for this long (wall s; lockstep only)",
        lo=0.1,
        hi=3600.0,
    )
    link_mode: str = param(
        "none", "streams from the other side: sim (profile in sim time), wall, none",
        choices=("none", "sim", "wall"),
    )  # fmt: skip
    link_profile: str = param("", "link profile YAML (link_mode sim)")
    link_seed: int = param(0, "link seed (link_mode sim)", lo=0, hi=2**31 - 1)


_RELEASED_ATTR = "_tablis_sim_clock_released"


def is_lockstep(node: Node) -> bool:
    """Whether ``node`` runs on sim time (every node of a lockstep graph)."""
    if getattr(node, _RELEASED_ATTR, False):
        return True
    return bool(node.get_parameter("use_sim_time").value)


def release_sim_clock(node: Node) -> None:
    """Drop rclpy's /clock subscription of a lockstep node that never reads its clock.

    A lockstep stage takes every stamp from its inputs; the node clock would
    only cost a wake-up per sim step (500 or 1000 a second, for every node
    of the graph). After this call ``use_sim_time`` reads False and the node
    clock is the wall clock (log stamps, wall timers); :func:`is_lockstep`
    still says True. A node that sets sim-time timers or reads sim time from
    its clock must not call it. Realtime nodes: nothing changes.
    """
    if not is_lockstep(node):
        return
    from rclpy.parameter import Parameter

    setattr(node, _RELEASED_ATTR, True)
    node.set_parameters([Parameter("use_sim_time", value=False)])


def stream_qos(node: Node) -> QoSProfile:
    """The QoS of per-cycle streams: reliable in lockstep, best effort in realtime."""
    return LOCKSTEP_QOS if is_lockstep(node) else STREAM_QOS


def link_input_qos(node: Node) -> QoSProfile:
    """QoS of a subscription to a stream from the other side of the link."""
    return LINK_QOS if is_lockstep(node) else STREAM_QOS


def link_output_qos(node: Node) -> QoSProfile:
    """QoS of a publisher whose stream crosses the link (a deep reliable history)."""
    return LINK_QOS if is_lockstep(node) else STREAM_QOS


def remote_rule(
    node: Node, config: LockstepConfig, topic: str, direction: Direction, sender_period_ns: int
) -> Rule:
    """The inbox rule of a stream from the other side (module doc).

    Raises:
        ConfigError: link_mode sim without a loadable profile (file, key, reason).

    """
    if not is_lockstep(node) or config.link_mode != "sim":
        return Latest()
    if not config.link_profile:
        from tablis_teleop.core.errors import ConfigError

        raise ConfigError(f"node {node.get_name()} parameters", "lockstep.link_profile", "",
                          "link_mode sim needs a profile")  # fmt: skip
    profile = load_profile(config.link_profile)
    return Released(SimLink(profile, config.link_seed, direction, topic, sender_period_ns))


class LockstepPump:
    """Runs an inbox's complete cycles and guards its waits (module doc).

    ``run`` is called with each complete :class:`~tablis_teleop.core.lockstep.Cycle`.
    ``topics`` maps input names to the topic names shown in a stall error.
    """

    def __init__(
        self,
        node: Node,
        inbox: Inbox,
        run: Callable[[Cycle], None],
        guard_s: float | None,
        topics: dict[str, str] | None = None,
    ) -> None:
        self.node = node
        self.inbox = inbox
        self._run = run
        self.guard_s = guard_s
        self.topics = topics or {}
        self._waiting_key: tuple[str, int] | None = None
        self._waiting_since = 0.0
        if guard_s is not None:
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            node.create_timer(GUARD_CHECK_PERIOD_S, self._check, clock=steady)

    def reset(self, inbox: Inbox) -> None:
        """Start over with a new inbox (a restarted producer)."""
        self.inbox = inbox
        self._waiting_key = None

    def put(self, name: str, stamp_ns: int, value: object, size_bytes: int = 0) -> None:
        """Store a sample, then run every cycle it completes."""
        self.inbox.put(name, stamp_ns, value, size_bytes)
        self.pump()

    def pump(self) -> None:
        """Run the complete cycles; note what the next one waits for."""
        for cycle in self.inbox.cycles():
            self._run(cycle)
        waiting = self.inbox.waiting
        key = None if waiting is None else (waiting.input, waiting.stamp_ns)
        if key != self._waiting_key:
            self._waiting_key = key
            self._waiting_since = time.monotonic()

    def _check(self) -> None:
        if self._waiting_key is None or self.inbox.start_ns is None or self.guard_s is None:
            return
        waited_s = time.monotonic() - self._waiting_since
        if waited_s > self.guard_s:
            name, stamp_ns = self._waiting_key
            raise LockstepStall(self.node.get_name(), self.topics.get(name, name), stamp_ns,
                                waited_s)  # fmt: skip


class WaitGuard:
    """Deadlock guard of a sim waiting for the command of its step (no inbox)."""

    def __init__(self, node: Node, topic: str, guard_s: float) -> None:
        self.node = node
        self.topic = topic
        self.guard_s = guard_s
        self.stamp_ns: int | None = None  # the stamp waited for; None: not waiting
        self._since = 0.0
        self.armed = False  # the first command came: from now on waits are guarded
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        node.create_timer(GUARD_CHECK_PERIOD_S, self._check, clock=steady)

    def wait_for(self, stamp_ns: int | None) -> None:
        """Start waiting for ``stamp_ns`` (None: stop waiting)."""
        self.stamp_ns = stamp_ns
        self._since = time.monotonic()

    def _check(self) -> None:
        if not self.armed or self.stamp_ns is None:
            return
        waited_s = time.monotonic() - self._since
        if waited_s > self.guard_s:
            raise LockstepStall(self.node.get_name(), self.topic, self.stamp_ns, waited_s)
