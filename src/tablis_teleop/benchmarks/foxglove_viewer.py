"""A headless Foxglove viewer: subscribes to every channel a live view advertises and counts.

Used by ``teleop bench timing --foxglove PORT --viewer`` so the live view's
cost is measured with a client connected, as when someone watches the run
(the live view does nothing while no client subscribes). It speaks the
``foxglove.sdk.v1`` WebSocket subprotocol: reads ``serverInfo`` and
``advertise`` (JSON text frames), subscribes to each channel as soon as it is
advertised, and counts the binary ``messageData`` frames (opcode 1, uint32
subscription id, uint64 log time, payload; little endian) per topic. It keeps
counts and byte totals, not payloads, so a long run costs no memory.

It runs in a thread of the benchmark's process, outside the run's process
tree: its CPU is not in the run's CPU table, but it competes for the same
cores, as a viewer on the robot's machine would (a real Foxglove app also
renders, and costs more).
"""

from __future__ import annotations

import json
import struct
import threading
import time
from dataclasses import dataclass, field
from typing import Any

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA = 0x01
HEADER_BYTES = 13  # opcode (1) + subscription id (4) + log time (8)


@dataclass
class TopicCount:
    """What one channel delivered."""

    messages: int = 0
    payload_bytes: int = 0


@dataclass
class ViewerStats:
    """What the viewer saw, from its connection to its close."""

    connected_s: float | None = None  # monotonic time of the connection
    closed_s: float | None = None
    topics: dict[str, TopicCount] = field(default_factory=dict)

    @property
    def messages(self) -> int:
        """Messages received on all topics."""
        return sum(c.messages for c in self.topics.values())

    @property
    def payload_bytes(self) -> int:
        """Payload bytes received on all topics (frame headers not counted)."""
        return sum(c.payload_bytes for c in self.topics.values())


class HeadlessViewer:
    """Connects to ``url`` (retrying up to ``connect_timeout_s``) and subscribes to everything.

    Subclasses choose what to subscribe to (:meth:`wants`) and what to keep
    (:meth:`on_message`); they set their own attributes before calling
    ``super().__init__``, which starts the thread.
    """

    # Whether the server closing the connection is an error (it is the normal
    # end of a benchmarked run; a test whose server must stay up says so).
    closed_is_error = False

    def __init__(self, url: str, connect_timeout_s: float = 120.0) -> None:
        self.url = url
        self.connect_timeout_s = connect_timeout_s
        self.stats = ViewerStats()
        self.server_info: dict[str, Any] | None = None
        self.channels: dict[str, dict[str, Any]] = {}  # topic -> advertised channel
        self.error: BaseException | None = None
        self._by_subscription: dict[int, str] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="headless-viewer", daemon=True)
        self._thread.start()

    def wants(self, topic: str) -> bool:
        """Whether to subscribe to an advertised ``topic`` (here: every one)."""
        return True

    def on_message(self, topic: str, payload: bytes) -> None:
        """One message received on ``topic`` (here: counted)."""
        count = self.stats.topics.setdefault(topic, TopicCount())
        count.messages += 1
        count.payload_bytes += len(payload)

    def _connect(self) -> Any:
        deadline = time.monotonic() + self.connect_timeout_s
        while True:
            try:
                # No frame size limit: the mesh update is several MB.
                return connect(self.url, subprotocols=[SUBPROTOCOL], open_timeout=10, max_size=None)
            except ConnectionRefusedError:
                if time.monotonic() > deadline or self._stop.is_set():
                    raise
                time.sleep(0.2)

    def _run(self) -> None:
        try:
            with self._connect() as ws:
                self.stats.connected_s = time.monotonic()
                while not self._stop.is_set():
                    try:
                        frame = ws.recv(timeout=0.1)
                    except TimeoutError:
                        continue
                    if isinstance(frame, str):
                        self._on_text(ws, json.loads(frame))
                    elif frame and frame[0] == MESSAGE_DATA:
                        (sub_id,) = struct.unpack_from("<I", frame, 1)
                        topic = self._by_subscription.get(sub_id)
                        if topic is not None:
                            self.on_message(topic, bytes(frame[HEADER_BYTES:]))
        except ConnectionClosed as exc:
            if self.closed_is_error and not self._stop.is_set():
                self.error = exc
        except BaseException as exc:  # reported through .error
            self.error = exc
        finally:
            self.stats.closed_s = time.monotonic()

    def _on_text(self, ws: Any, op: dict[str, Any]) -> None:
        if op.get("op") == "serverInfo":
            self.server_info = op
        if op.get("op") != "advertise":
            return
        subscriptions = []
        for channel in op["channels"]:
            self.channels[channel["topic"]] = channel
            if self.wants(channel["topic"]):
                sub_id = len(self._by_subscription) + 1
                self._by_subscription[sub_id] = channel["topic"]
                subscriptions.append({"id": sub_id, "channelId": channel["id"]})
        if subscriptions:
            ws.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))

    def close(self) -> ViewerStats:
        """Disconnect, join the thread and return what was counted."""
        self._stop.set()
        self._thread.join(timeout=5.0)
        return self.stats


def format_stats(stats: ViewerStats) -> list[str]:
    """Report lines: the totals, then one line per topic (most bytes first)."""
    if stats.connected_s is None:
        return ["viewer: never connected"]
    span_s = max((stats.closed_s or time.monotonic()) - stats.connected_s, 1e-9)
    lines = [
        f"viewer: {stats.messages} messages, {stats.payload_bytes / 1e6:.2f} MB "
        f"in {span_s:.1f} s connected, {len(stats.topics)} topics"
    ]
    for topic, count in sorted(stats.topics.items(), key=lambda kv: -kv[1].payload_bytes):
        lines.append(
            f"  {topic:28s} {count.messages:7d} msgs {count.payload_bytes / 1e3:10.1f} kB "
            f"{count.messages / span_s:7.1f} /s"
        )
    return lines
