"""A Foxglove WebSocket test client (the ``foxglove.sdk.v1`` subprotocol) and a protobuf reader.

The client is the benchmark's headless viewer
(:class:`~tablis_teleop.benchmarks.foxglove_viewer.HeadlessViewer`, a thread:
the test's main thread spins ROS) subscribed to the channels the test asks
for, keeping every payload.

The payload of a foxglove schema channel is protobuf; :func:`protobuf_fields`
reads its wire format (enough for FrameTransforms: varints, 64-bit and
length-delimited fields) so the tests need no protobuf package.
"""

from __future__ import annotations

import struct
import time
from collections.abc import Iterable
from typing import Any

from tablis_teleop.benchmarks.foxglove_viewer import HeadlessViewer


class FoxgloveClient(HeadlessViewer):
    """Subscribes to ``topics`` as soon as they are advertised and keeps every payload."""

    closed_is_error = True  # the server under test must stay up while the test reads

    def __init__(self, url: str, topics: Iterable[str], connect_timeout_s: float = 10.0) -> None:
        self.wanted = set(topics)
        self.messages: dict[str, list[bytes]] = {}  # topic -> payloads, oldest first
        super().__init__(url, connect_timeout_s)

    def wants(self, topic: str) -> bool:
        """Only the topics the test asked for."""
        return topic in self.wanted

    def on_message(self, topic: str, payload: bytes) -> None:
        """Kept for the test to decode."""
        self.messages.setdefault(topic, []).append(payload)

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
