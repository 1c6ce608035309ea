"""A Foxglove WebSocket test client (the ``foxglove.sdk.v1`` subprotocol) and a protobuf reader.

The client runs in a thread (the test's main thread spins ROS): it reads the
server's ``serverInfo`` and ``advertise`` (JSON text frames), subscribes to
the channels it is asked for and collects every binary ``messageData`` frame
(opcode 1, uint32 subscription id, uint64 log time, payload; little endian).

The payload of a foxglove schema channel is protobuf; :func:`protobuf_fields`
reads its wire format (enough for FrameTransforms: varints, 64-bit and
length-delimited fields) so the tests need no protobuf package.
"""

from __future__ import annotations

import json
import struct
import threading
import time
from collections.abc import Iterable
from typing import Any

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA = 0x01


class FoxgloveClient:
    """Connects to ``url`` and subscribes to ``topics`` as soon as they are advertised."""

    def __init__(self, url: str, topics: Iterable[str], connect_timeout_s: float = 10.0) -> None:
        self.url = url
        self.connect_timeout_s = connect_timeout_s
        self.wanted = set(topics)
        self.server_info: dict[str, Any] | None = None
        self.channels: dict[str, dict[str, Any]] = {}  # topic -> advertised channel
        self.messages: dict[str, list[bytes]] = {}  # topic -> payloads, oldest first
        self.error: BaseException | None = None
        self._by_subscription: dict[int, str] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _connect(self) -> Any:
        """Connect, trying again while nothing listens yet (a graph still starting)."""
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
                            self.messages.setdefault(topic, []).append(bytes(frame[13:]))
        except ConnectionClosed as exc:  # the server went, or refused a frame: say so
            if not self._stop.is_set():
                self.error = exc
        except BaseException as exc:  # reported to the test through .error
            self.error = exc

    def _on_text(self, ws: Any, op: dict[str, Any]) -> None:
        if op.get("op") == "serverInfo":
            self.server_info = op
        elif op.get("op") == "advertise":
            subscriptions = []
            for channel in op["channels"]:
                self.channels[channel["topic"]] = channel
                if channel["topic"] in self.wanted:
                    sub_id = len(self._by_subscription) + 1
                    self._by_subscription[sub_id] = channel["topic"]
                    subscriptions.append({"id": sub_id, "channelId": channel["id"]})
            if subscriptions:
                ws.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))

    def wait(self, predicate: Any, timeout_s: float) -> bool:
        """Wait (this thread only sleeps) until ``predicate()`` holds."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.error is not None:
                raise self.error
            if predicate():
                return True
            time.sleep(0.02)
        return bool(predicate())

    def close(self) -> None:
        """Disconnect and join the thread."""
        self._stop.set()
        self._thread.join(timeout=5.0)


def _varint(data: bytes, i: int) -> tuple[int, int]:
    value, shift = 0, 0
    while True:
        byte = data[i]
        i += 1
        value |= (byte & 0x7F) << shift
        if not byte & 0x80:
            return value, i
        shift += 7


def protobuf_fields(data: bytes) -> dict[int, list[Any]]:
    """{field number: [values]}: ints (varint), bytes (length-delimited), doubles (64-bit)."""
    out: dict[int, list[Any]] = {}
    i = 0
    while i < len(data):
        key, i = _varint(data, i)
        number, wire = key >> 3, key & 7
        if wire == 0:
            value, i = _varint(data, i)
        elif wire == 1:
            (value,) = struct.unpack_from("<d", data, i)
            i += 8
        elif wire == 2:
            length, i = _varint(data, i)
            value, i = data[i : i + length], i + length
        elif wire == 5:
            (value,) = struct.unpack_from("<f", data, i)
            i += 4
        else:
            raise ValueError(f"unsupported protobuf wire type {wire}")
        out.setdefault(number, []).append(value)
    return out


def frame_transforms(payload: bytes) -> dict[str, tuple[float, float, float]]:
    """{child frame: translation (m)} of a foxglove.FrameTransforms payload."""
    out = {}
    for raw in protobuf_fields(payload).get(1, []):
        transform = protobuf_fields(raw)
        child = transform[3][0].decode()
        vector = protobuf_fields(transform[4][0]) if 4 in transform else {}
        out[child] = tuple(float(vector.get(k, [0.0])[0]) for k in (1, 2, 3))
    return out


def scene_lines(payload: bytes) -> dict[str, list[list[tuple[float, float, float]]]]:
    """{entity id: [points of each line]} of a foxglove.SceneUpdate payload (m)."""
    out: dict[str, list[list[tuple[float, float, float]]]] = {}
    for raw in protobuf_fields(payload).get(2, []):  # SceneUpdate.entities
        entity = protobuf_fields(raw)
        lines = []
        for line in entity.get(11, []):  # SceneEntity.lines
            points = [protobuf_fields(p) for p in protobuf_fields(line).get(5, [])]
            lines.append([tuple(float(p.get(k, [0.0])[0]) for k in (1, 2, 3)) for p in points])
        out[entity[3][0].decode()] = lines
    return out
