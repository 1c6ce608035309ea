"""Signed frames for the master-slave link, modelled on MAVLink 2 message signing.

Every message that crosses the link travels in one frame::

    magic "TT" | version 1 | link id (1) | channel (2) | timestamp (6) | length (4)
    | payload (length bytes) | tag (16)

all integers big-endian. The **link id** names the sending host; the
**channel** names the topic (:func:`channel_of`: the first two bytes of the
topic name's SHA-256, the same on both hosts without a table to agree on;
0 is the gateways' own hello); the **timestamp** is a 48-bit count of 10 µs
since the Unix epoch that the sender increases by at least one per frame;
the **tag** is HMAC-SHA256 under the deployment's 32-byte secret over
everything before it, truncated to 16 bytes. MAVLink 2 truncates its
signature to 6 bytes and hashes key + message; here it is a standard HMAC
and 16 bytes (128 bits), which costs 10 more bytes per message and nothing
measurable in time at the link's rates.

A :class:`Verifier` accepts a frame only if it is well formed (else
``unsigned``), its tag is right (else ``forged``), it comes from the peer's
link id (else ``unknown_link``; our own frames sent back to us count as
``replayed``), its timestamp has not been accepted before (``replayed``) and
is not older than ``window_s`` behind the newest accepted one nor ``max_age_s``
behind the receiver's clock (``too_old``). Frames reordered by the network
within the window are accepted once each. Time is passed in (``now_10us``),
so the rules are tested without a clock.
"""

from __future__ import annotations

import hashlib
import heapq
import hmac
import struct
from dataclasses import dataclass

KEY_BYTES = 32
TAG_BYTES = 16
MAGIC = b"TT"
VERSION = 1
HELLO_CHANNEL = 0
TICKS_PER_S = 100_000  # timestamp unit: 10 µs, as MAVLink 2
_HEADER = struct.Struct(">2sBBH6sI")
HEADER_BYTES = _HEADER.size  # 16
OVERHEAD_BYTES = HEADER_BYTES + TAG_BYTES
REJECTION_REASONS = ("unsigned", "forged", "unknown_link", "replayed", "too_old")


def channel_of(topic: str) -> int:
    """The frame channel of ``topic``: two bytes of its name's SHA-256 (never 0)."""
    value = int.from_bytes(hashlib.sha256(topic.encode()).digest()[:2], "big")
    return value or 1


def key_fingerprint(secret: bytes) -> str:
    """A short public name of a key (hex), to tell keys apart without showing them."""
    return hashlib.sha256(b"tablis-link-key\0" + secret).hexdigest()[:16]


def _check_key(secret: bytes) -> bytes:
    if not isinstance(secret, bytes | bytearray) or len(secret) != KEY_BYTES:
        raise ValueError(f"a link key is {KEY_BYTES} bytes")
    return bytes(secret)


@dataclass(frozen=True)
class Frame:
    """A verified frame."""

    link_id: int
    channel: int
    timestamp: int  # 10 µs ticks
    payload: bytes


@dataclass(frozen=True)
class Rejected:
    """A refused frame and why (one of ``REJECTION_REASONS``)."""

    reason: str
    detail: str


def split_frame(data: bytes) -> tuple[Frame, bytes, bytes] | str:
    """``(frame, signed bytes, tag)`` of ``data``, unchecked; or why it is not a frame."""
    if len(data) < OVERHEAD_BYTES:
        return f"{len(data)} bytes: shorter than a frame"
    magic, version, link_id, channel, stamp, length = _HEADER.unpack_from(data)
    if magic != MAGIC or version != VERSION:
        return f"not a v{VERSION} frame"
    if len(data) != OVERHEAD_BYTES + length:
        return f"length {length} does not match {len(data)} bytes"
    end = HEADER_BYTES + length
    frame = Frame(link_id, channel, int.from_bytes(stamp, "big"), data[HEADER_BYTES:end])
    return frame, data[:end], data[end:]


class Signer:
    """Frames one sender's messages (one per host and link)."""

    def __init__(self, secret: bytes, link_id: int) -> None:
        if not 0 <= link_id <= 255:
            raise ValueError(f"link id {link_id} outside 0..255")
        self._key = _check_key(secret)
        self.link_id = link_id
        self._last = -1

    def sign(self, channel: int, payload: bytes, now_10us: int) -> bytes:
        """The frame of ``payload`` on ``channel``; its timestamp is after every earlier one."""
        timestamp = max(int(now_10us), self._last + 1)
        self._last = timestamp
        header = _HEADER.pack(
            MAGIC, VERSION, self.link_id, channel, timestamp.to_bytes(6, "big"), len(payload)
        )
        tag = hmac.new(self._key, header + payload, hashlib.sha256).digest()[:TAG_BYTES]
        return header + payload + tag


class Verifier:
    """Checks the frames of one peer (module doc); counts every rejection by reason."""

    def __init__(
        self,
        secret: bytes,
        peer_link_id: int,
        own_link_id: int,
        window_s: float = 1.0,
        max_age_s: float = 60.0,
    ) -> None:
        self._key = _check_key(secret)
        self.peer_link_id = peer_link_id
        self.own_link_id = own_link_id
        self.window = round(window_s * TICKS_PER_S)
        self.max_age = round(max_age_s * TICKS_PER_S)
        self.newest = -1
        self._seen: set[int] = set()
        self._seen_heap: list[int] = []
        self.accepted = 0
        self.rejected = dict.fromkeys(REJECTION_REASONS, 0)

    def _reject(self, reason: str, detail: str) -> Rejected:
        self.rejected[reason] += 1
        return Rejected(reason, detail)

    def verify(self, data: bytes, now_10us: int) -> Frame | Rejected:
        """The frame in ``data`` if it passes every check (module doc), else why not."""
        parsed = split_frame(data)
        if isinstance(parsed, str):
            return self._reject("unsigned", parsed)
        frame, signed, tag = parsed
        expected = hmac.new(self._key, signed, hashlib.sha256).digest()[:TAG_BYTES]
        if not hmac.compare_digest(tag, expected):
            return self._reject("forged", f"bad tag on channel {frame.channel}")
        if frame.link_id == self.own_link_id:
            return self._reject("replayed", "our own frame sent back")
        if frame.link_id != self.peer_link_id:
            return self._reject("unknown_link", f"link id {frame.link_id}")
        ts = frame.timestamp
        if ts < now_10us - self.max_age:
            age_s = (now_10us - ts) / TICKS_PER_S
            return self._reject("too_old", f"{age_s:.1f} s behind this host's clock")
        # A signer's timestamps only grow: the newest one was seen, even where the
        # window (0 on a reliable stream) keeps no other.
        if ts in self._seen or ts == self.newest:
            return self._reject("replayed", f"timestamp {ts} seen before")
        if ts <= self.newest - self.window:
            behind_s = (self.newest - ts) / TICKS_PER_S
            return self._reject("too_old", f"{behind_s:.3f} s behind the newest frame")
        self._remember(ts)
        self.accepted += 1
        return frame

    def _remember(self, ts: int) -> None:
        self.newest = max(self.newest, ts)
        self._seen.add(ts)
        heapq.heappush(self._seen_heap, ts)
        horizon = self.newest - self.window
        while self._seen_heap and self._seen_heap[0] <= horizon:
            self._seen.discard(heapq.heappop(self._seen_heap))
