"""link_gateway: a host's one door to the master-slave link, with signed messages.

In a two-host graph every other node discovers only its own host
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` inside the host's namespace or
machine): a process elsewhere on the network cannot reach their topics. The
gateway is the only process of the host with a DDS participant on the link.
It forwards what the graph lists, and nothing else, in both directions:

* **send**: each listed topic of this host is read raw (serialized bytes, never
  decoded), wrapped in a signed frame (:mod:`~tablis_teleop.core.network.signing`:
  link id, 48-bit timestamp, HMAC-SHA256 tag) and published on the link as
  ``/link/<host>/reliable`` or ``/link/<host>/best_effort`` (LinkFrame), by the
  topic's QoS class;
* **receive**: frames on the peer's two link topics are verified; a good one
  is published on this host under its topic with its QoS class, exactly the
  bytes the peer's node sent (stamps untouched: the sim-time link model of the
  receiving stages sees what it would without the gateway).

QoS classes (``send``/``receive`` entries are ``"TOPIC TYPE CLASS"``, TYPE as
``pkg/msg/Name``): ``link`` (reliable, deep, transient local: the lockstep
streams across the link), ``stream`` (best effort, a few deep), ``probe``
(best effort, deep: the delay prober), ``pace`` (best effort, depth 1: a
clock to pace on), ``mode`` (reliable, transient local, depth 1: /teleop/mode;
its last sample is sent again every ``hello_period_s`` so a peer that starts
late or lost it still gets it). Reliable classes travel on the reliable link
topic (in order: replay window 0), best-effort classes on the best-effort one
(reordering tolerated within ``window_s``).

Services (``serve`` / ``call``, entries ``"SERVICE pkg/srv/Name"``): a
service listed in ``serve`` is offered on this host and its requests are
answered by the peer's server of it, through the peer's gateway, whose
``call`` lists it (:mod:`~tablis_teleop.nodes.link_services`); in the
two-host graphs ``/teleop/set_mode`` is served on the master host, so the
operator's mode requests (ESTOP among them) reach the robot signed.

Key: ``key_file`` (``teleop keygen``; mode 0600), never logged — only its
fingerprint. Every ``hello_period_s`` the gateway sends a signed hello with
its key's fingerprint; a hello from the peer that does not verify but names
another fingerprint, before any frame of the peer verified, ends the process
with exit code 2 naming both fingerprints ("the hosts have different keys").

Parameters: host, peer, key_file, send, receive, serve, call,
service_timeout_s, window_s, max_age_s, hello_period_s, status_period_s.
The link participant's discovery comes from the environment the
orchestrator gives it: ``TABLIS_LINK_DISCOVERY_RANGE`` (SUBNET between
emulated hosts) and ``TABLIS_LINK_STATIC_PEERS`` (the peer's address, for
per-host runs on two machines).

Status: ``/link/status`` (LinkGatewayStatus, reliable, local only) every
``status_period_s``: frames sent and accepted per topic class, rejections
per reason (unsigned, forged, unknown_link, replayed, too_old) and unknown
channels. A rejected frame is dropped, counted, and warned about (throttled).

Rate: event-driven (each message); no sim clock of its own.
"""

from __future__ import annotations

import array
import contextlib
import os
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, ShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header
from tablis_interfaces.msg import LinkFrame, LinkGatewayStatus

from tablis_teleop import wire
from tablis_teleop.conversions import time_from_ns
from tablis_teleop.core.config import param
from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.network.signing import (
    HELLO_CHANNEL,
    REJECTION_REASONS,
    TICKS_PER_S,
    Frame,
    Signer,
    Verifier,
    channel_of,
    key_fingerprint,
    split_frame,
)
from tablis_teleop.link_key import read_key
from tablis_teleop.nodes.base import EXIT_CONFIG_ERROR, RELIABLE_QOS, STREAM_QOS, make_executor
from tablis_teleop.nodes.executor import LeanExecutor
from tablis_teleop.nodes.link_services import ServiceRelay, parse_service
from tablis_teleop.nodes.lockstep import LINK_QOS
from tablis_teleop.nodes.params import declare_params
from tablis_teleop.nodes.probe_reflector import PROBE_QOS
from tablis_teleop.topics import LINK_STATUS, link_frame_topic

STATUS_TOPIC = LINK_STATUS
LINK_DISCOVERY_ENV = "TABLIS_LINK_DISCOVERY_RANGE"
LINK_PEERS_ENV = "TABLIS_LINK_STATIC_PEERS"
HOST_LINK_IDS = {"master": 1, "slave": 2}
_BEST_EFFORT_OFFSET = 128  # link id of a host's best-effort stream: its id + 128

QOS_CLASSES: dict[str, QoSProfile] = {
    "link": LINK_QOS,
    "stream": STREAM_QOS,
    "probe": PROBE_QOS,
    "pace": QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT
    ),
    "mode": QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    ),
}
RELIABLE_CLASSES = ("link", "mode")
# The link topics: a reliable one keeps every frame in order across a stall.
LINK_TOPIC_QOS = {"reliable": LINK_QOS, "best_effort": PROBE_QOS}


def now_ticks() -> int:
    """Wall time in the frames' 10 µs ticks."""
    return time.time_ns() // (1_000_000_000 // TICKS_PER_S)


@dataclass(frozen=True)
class Route:
    """One forwarded topic."""

    topic: str
    msg_type: type
    qos_class: str

    @property
    def stream(self) -> str:
        """Which link topic carries it."""
        return "reliable" if self.qos_class in RELIABLE_CLASSES else "best_effort"


def parse_route(entry: str, key: str) -> Route:
    """``"TOPIC pkg/msg/Name CLASS"`` -> Route; ConfigError naming the parameter."""
    parts = entry.split()
    if len(parts) != 3:
        raise ConfigError("parameters", key, entry, "expected 'TOPIC pkg/msg/Name QOS_CLASS'")
    topic, type_name, qos_class = parts
    if qos_class not in QOS_CLASSES:
        raise ConfigError("parameters", key, entry, f"QoS class not one of {list(QOS_CLASSES)}")
    try:
        msg_type = wire.message_class(type_name)
    except (ImportError, AttributeError, ValueError, TypeError):
        raise ConfigError("parameters", key, entry, f"unknown message type {type_name}") from None
    return Route(topic, msg_type, qos_class)


def stream_link_id(host: str, stream: str) -> int:
    """Link id of ``host``'s ``stream`` (each stream keeps its own timestamps)."""
    base = HOST_LINK_IDS[host]
    return base + _BEST_EFFORT_OFFSET if stream == "best_effort" else base


@dataclass(frozen=True)
class LinkGatewayConfig:
    """Parameters of the link_gateway node."""

    host: str = param("master", "this host", choices=tuple(HOST_LINK_IDS))
    peer: str = param("slave", "the host across the link", choices=tuple(HOST_LINK_IDS))
    key_file: str = param("", "the deployment's link key (teleop keygen)")
    send: tuple[str, ...] = param((), "topics of this host to forward: 'TOPIC TYPE QOS_CLASS'")
    receive: tuple[str, ...] = param((), "topics from the peer to publish here: same form")
    serve: tuple[str, ...] = param((), "services offered here, answered by the peer: "
                                   "'SERVICE pkg/srv/Name'")  # fmt: skip
    call: tuple[str, ...] = param((), "services of this host the peer may call: same form")
    service_timeout_s: float = param(
        5.0, "a forwarded request with no answer is refused after (wall s)", lo=0.1, hi=600.0
    )
    window_s: float = param(
        1.0, "best-effort stream: reordering accepted within (s)", lo=0.0, hi=60.0
    )
    max_age_s: float = param(
        60.0, "frames older than this by our clock are refused (s)", lo=1.0, hi=3600.0
    )
    hello_period_s: float = param(
        0.5, "hello and latched-topic repeat period (s)", lo=0.05, hi=60.0
    )
    status_period_s: float = param(1.0, "/link/status period (s)", lo=0.05, hi=60.0)

    def __post_init__(self) -> None:
        if self.host == self.peer:
            raise ConfigError("parameters", "peer", self.peer, "must differ from host")


class KeyMismatch(Exception):
    """The peer's hello names another key."""


class LinkGateway:
    """The two nodes (this host's side and the link side) and the forwarding between them."""

    def __init__(self, local: Node, link: Node) -> None:
        self.local, self.link = local, link
        c = self.config = declare_params(local, LinkGatewayConfig).config
        if not c.key_file:
            raise ConfigError("parameters", "key_file", "", "a link key is needed (teleop keygen)")
        secret = read_key(Path(c.key_file))
        self.fingerprint = key_fingerprint(secret)
        self.signers = {s: Signer(secret, stream_link_id(c.host, s)) for s in LINK_TOPIC_QOS}
        self.verifiers = {
            s: Verifier(
                secret,
                stream_link_id(c.peer, s),
                stream_link_id(c.host, s),
                window_s=c.window_s if s == "best_effort" else 0.0,
                max_age_s=c.max_age_s,
            )
            for s in LINK_TOPIC_QOS
        }
        self.lock = threading.Lock()  # the two executors' threads share the counters
        self.sent = dict.fromkeys(LINK_TOPIC_QOS, 0)
        self.unknown_channels = 0
        self.peer_verified = False
        self.key_mismatch: str | None = None
        self._warned_at = 0.0
        self._link_pubs = {
            s: link.create_publisher(LinkFrame, link_frame_topic(c.host, s), q)
            for s, q in LINK_TOPIC_QOS.items()
        }
        sends = [parse_route(e, f"send[{i}]") for i, e in enumerate(c.send)]
        receives = [parse_route(e, f"receive[{i}]") for i, e in enumerate(c.receive)]
        self._latched: dict[int, tuple[str, bytes]] = {}
        for route in sends:
            local.create_subscription(
                route.msg_type,
                route.topic,
                self._sender(route),
                QOS_CLASSES[route.qos_class],
                raw=True,
            )
        self._outlets: dict[int, Any] = {}
        for route in receives:
            channel = channel_of(route.topic)
            if channel in self._outlets:
                raise ConfigError("parameters", "receive", route.topic, "channel collision")
            self._outlets[channel] = local.create_publisher(
                route.msg_type, route.topic, QOS_CLASSES[route.qos_class]
            )
        for stream, qos in LINK_TOPIC_QOS.items():
            link.create_subscription(
                LinkFrame,
                link_frame_topic(c.peer, stream),
                lambda m, s=stream: self._on_frame(s, m),
                qos,
            )
        self.wake_local = lambda: None  # main() sets the local executor's wake
        self.services = ServiceRelay(
            local,
            [parse_service(e, f"serve[{i}]") for i, e in enumerate(c.serve)],
            [parse_service(e, f"call[{i}]") for i, e in enumerate(c.call)],
            self._send,
            lambda: self.wake_local(),
            c.service_timeout_s,
        )
        self._status_pub = local.create_publisher(LinkGatewayStatus, STATUS_TOPIC, RELIABLE_QOS)
        link.create_timer(c.hello_period_s, self._hello)
        local.create_timer(c.status_period_s, self._publish_status)
        local.get_logger().info(
            f"{c.host} -> {c.peer}: {len(sends)} topics out, {len(receives)} in, "
            f"key fingerprint {self.fingerprint}"
        )

    # --- out -------------------------------------------------------------------------
    def _send(self, stream: str, channel: int, payload: bytes) -> None:
        # Signed and published under one lock: the hello timer (link thread) and the
        # forwarding (local thread) share the streams, and a reliable stream's frames must
        # leave in timestamp order (its receiver refuses one older than the newest).
        with self.lock:
            frame = self.signers[stream].sign(channel, payload, now_ticks())
            self._link_pubs[stream].publish(LinkFrame(frame=array.array("B", frame)))
            self.sent[stream] += 1

    def _sender(self, route: Route):
        channel, stream = channel_of(route.topic), route.stream
        latched = route.qos_class == "mode"

        def forward(data: bytes) -> None:
            if latched:
                self._latched[channel] = (stream, bytes(data))
            self._send(stream, channel, bytes(data))

        return forward

    def _hello(self) -> None:
        self._send("best_effort", HELLO_CHANNEL, self.fingerprint.encode())
        for channel, (stream, data) in list(self._latched.items()):
            self._send(stream, channel, data)

    # --- in --------------------------------------------------------------------------
    def _on_frame(self, stream: str, msg: LinkFrame) -> None:
        data = bytes(msg.frame)
        with self.lock:
            verifier = self.verifiers[stream]
            result = verifier.verify(data, now_ticks())
            if not isinstance(result, Frame):
                self._check_hello(data)
                self._warn(f"dropped a frame from the link: {result.reason} ({result.detail})")
                return
            self.peer_verified = True
            if result.channel == HELLO_CHANNEL:
                return
            outlet = self._outlets.get(result.channel)
            to_services = outlet is None and self.services.handles(result.channel)
            if outlet is None and not to_services:
                self.unknown_channels += 1
                self._warn(f"dropped a frame on channel {result.channel}: not a receive topic")
                return
        if to_services:  # outside the lock: an answer is signed and sent from here
            self.services.on_frame(result.channel, result.payload)
            return
        outlet.publish(result.payload)

    def _check_hello(self, data: bytes) -> None:
        parsed = split_frame(data)
        if self.peer_verified or isinstance(parsed, str):
            return
        frame = parsed[0]
        theirs = frame.payload.decode(errors="replace")
        if frame.channel == HELLO_CHANNEL and theirs != self.fingerprint:
            self.key_mismatch = (
                f"the hosts have different link keys: {self.config.peer} uses key "
                f"{theirs}, this host ({self.config.host}) {self.fingerprint} — give both "
                "the same key file (teleop keygen)"
            )

    def _warn(self, text: str) -> None:
        now = time.monotonic()
        if now - self._warned_at >= 1.0:
            self._warned_at = now
            self.local.get_logger().warning(f"{text}; counts on {STATUS_TOPIC}")

    def status(self) -> LinkGatewayStatus:
        """The counters as a message."""
        with self.lock:
            msg = LinkGatewayStatus(
                header=Header(stamp=time_from_ns(time.time_ns())),
                host=self.config.host,
                peer=self.config.peer,
                key_fingerprint=self.fingerprint,
                peer_verified=self.peer_verified,
                unknown_channels=self.unknown_channels,
            )
            msg.sent = sum(self.sent.values())
            msg.accepted = sum(v.accepted for v in self.verifiers.values())
            for reason in REJECTION_REASONS:
                total = sum(v.rejected[reason] for v in self.verifiers.values())
                setattr(msg, f"rejected_{reason}", total)
        return msg

    def _publish_status(self) -> None:
        self._status_pub.publish(self.status())


def _init_context(discovery_range: str | None, static_peers: str | None) -> Context:
    """A context whose participant discovers as asked (rcl reads the environment at init)."""
    saved = {k: os.environ.get(k) for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_STATIC_PEERS")}
    try:
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = discovery_range or "LOCALHOST"
        if static_peers:
            os.environ["ROS_STATIC_PEERS"] = static_peers
        else:
            os.environ.pop("ROS_STATIC_PEERS", None)
        context = Context()
        rclpy.init(args=sys.argv, context=context)
        return context
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def main(args: list[str] | None = None) -> int:
    """Process entry point: a local context (this host) and a link context."""
    del args  # the ROS arguments are read from sys.argv by both contexts
    local_ctx = _init_context("LOCALHOST", None)
    link_ctx = _init_context(
        os.environ.get(LINK_DISCOVERY_ENV, "LOCALHOST"), os.environ.get(LINK_PEERS_ENV)
    )
    local = Node("link_gateway", context=local_ctx)
    link = Node("link_gateway_link", context=link_ctx, use_global_arguments=False)
    try:
        gateway = LinkGateway(local, link)
    except ConfigError as exc:
        print(f"[ERROR] link_gateway: configuration error: {exc}", file=sys.stderr, flush=True)
        return EXIT_CONFIG_ERROR
    # The lean executor where it can serve the node (nodes/executor.py: ~0.3 ms of
    # Python less per wake-up, paid twice per link crossing); the master's service
    # server (a coroutine) and the slave's client keep the local node on the stock one.
    executors = [make_executor(local), make_executor(link)]
    if isinstance(executors[0], SingleThreadedExecutor):
        gateway.wake_local = executors[0].wake
    thread = threading.Thread(target=_spin, args=(executors[1],), daemon=True)
    thread.start()
    code = 0
    try:
        while rclpy.ok(context=local_ctx):
            executors[0].spin_once(timeout_sec=0.1)
            if gateway.key_mismatch:
                print(f"[ERROR] link_gateway: {gateway.key_mismatch}", file=sys.stderr, flush=True)
                code = EXIT_CONFIG_ERROR
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for ctx in (local_ctx, link_ctx):
            if ctx.ok():
                ctx.try_shutdown()
        thread.join(timeout=2.0)
    return code


def _spin(executor: LeanExecutor | SingleThreadedExecutor) -> None:
    with contextlib.suppress(ExternalShutdownException, KeyboardInterrupt, ShutdownException):
        executor.spin()


if __name__ == "__main__":
    raise SystemExit(main())
