"""Per-host runs: meet the peer host before starting anything, and compare interfaces.

When a graph runs split across two machines (``teleop run --only-host H``),
each side's orchestrator first exchanges a small JSON hello over UDP with the
other side (port ``HANDSHAKE_PORT`` on the graph's host addresses): host name,
graph name, the RIHS01 type hash of every ``tablis_interfaces`` message and
service, and the fingerprint of its link key. A peer that does not answer
within the timeout, a peer running another graph, a peer whose message
definitions differ or one with another link key stops the run with a
readable message before any node starts. The responder keeps answering
during the run, so a restarted peer can meet us again.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from tablis_teleop.core.errors import TeleopError

HANDSHAKE_PORT = 17_900
_MAX_DATAGRAM = 65_000


class PeerError(TeleopError):
    """The peer host is unreachable or incompatible."""


def interfaces_share_dir() -> Path:
    """Installed share dir of tablis_interfaces (``TABLIS_INTERFACES_SHARE`` overrides)."""
    override = os.environ.get("TABLIS_INTERFACES_SHARE")
    if override:
        return Path(override)
    from tablis_teleop.orchestrator.recorder import interfaces_share_dir as installed

    return installed()


def interface_hashes(share_dir: Path | None = None) -> dict[str, str]:
    """Type name -> RIHS01 hash of every installed tablis_interfaces type."""
    share_dir = share_dir or interfaces_share_dir()
    hashes: dict[str, str] = {}
    for path in sorted([*share_dir.glob("msg/*.json"), *share_dir.glob("srv/*.json")]):
        for entry in json.loads(path.read_text()).get("type_hashes", []):
            hashes[entry["type_name"]] = entry["hash_string"]
    if not hashes:
        raise PeerError(
            f"{share_dir}: no type descriptions (*.json) found; run ./bringup_scripts/setup"
        )
    return hashes


def diff_hashes(ours: dict[str, str], theirs: dict[str, str]) -> list[str]:
    """Human-readable differences between two interface hash sets (empty when equal)."""
    lines = []
    for name in sorted(set(ours) | set(theirs)):
        a, b = ours.get(name), theirs.get(name)
        if a == b:
            continue
        if a is None:
            lines.append(f"{name}: only on the peer")
        elif b is None:
            lines.append(f"{name}: missing on the peer")
        else:
            lines.append(f"{name}: definitions differ ({a[:18]}… here, {b[:18]}… on the peer)")
    return lines


@dataclass(frozen=True)
class Hello:
    """What each side says about itself."""

    host: str
    graph: str
    hashes: dict[str, str]
    key_fingerprint: str = ""  # the link key's public name ("" when the graph has no gateway)

    def encode(self, reply: bool) -> bytes:
        """UDP payload; ``reply`` marks an answer (which is not answered again)."""
        return json.dumps({"tablis_hello": 1, "reply": reply, "host": self.host,
                           "graph": self.graph, "hashes": self.hashes,
                           "key": self.key_fingerprint}).encode()  # fmt: skip

    @staticmethod
    def decode(data: bytes) -> tuple[Hello, bool] | None:
        """Parse a payload into (hello, is_reply); None for anything that is not a hello."""
        try:
            d = json.loads(data.decode())
            if d.get("tablis_hello") != 1:
                return None
            hello = Hello(str(d["host"]), str(d["graph"]), dict(d["hashes"]), str(d.get("key", "")))
            return hello, bool(d["reply"])
        except (ValueError, KeyError, TypeError, AttributeError):
            return None


class PeerHandshake:
    """Answers hellos on ``bind_address`` and greets the peer until it answers."""

    def __init__(self, me: Hello, bind_address: str, peer_address: str,
                 port: int = HANDSHAKE_PORT) -> None:  # fmt: skip
        self.me = me
        self.peer_address = peer_address
        self.port = port
        self.peer: Hello | None = None
        self._seen = threading.Event()
        self._stop = threading.Event()
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self._sock.bind((bind_address, port))
        except OSError as exc:
            self._sock.close()
            raise PeerError(f"cannot listen on {bind_address}:{port} ({exc.strerror}): is "
                            f"{bind_address} an address of this machine?") from None  # fmt: skip
        self._sock.settimeout(0.2)
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    def _serve(self) -> None:
        while not self._stop.is_set():
            try:
                data, sender = self._sock.recvfrom(_MAX_DATAGRAM)
            except TimeoutError:
                continue
            except OSError:
                return
            decoded = Hello.decode(data)
            if decoded is None:
                continue
            hello, is_reply = decoded
            if sender[0] == self.peer_address:
                self.peer = hello
                self._seen.set()
            if not is_reply:
                self._send(sender[0], reply=True)

    def _send(self, address: str, reply: bool = False) -> None:
        # No route yet is normal: the peer may come up later, and we retry.
        with contextlib.suppress(OSError):
            self._sock.sendto(self.me.encode(reply), (address, self.port))

    def wait_for_peer(self, timeout_s: float) -> Hello:
        """Greet the peer every 0.5 s until it answers; PeerError after ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while not self._seen.is_set():
            if time.monotonic() > deadline:
                raise PeerError(f"peer {self.peer_address}:{self.port} did not answer within "
                                f"{timeout_s:g} s: is its orchestrator started, the address right "
                                "and UDP open between the hosts?")  # fmt: skip
            self._send(self.peer_address)
            self._seen.wait(0.5)
        assert self.peer is not None
        return self.peer

    def check(self, peer: Hello, expected_host: str) -> None:
        """Raise PeerError if ``peer`` is not the expected, compatible host."""
        if peer.host != expected_host:
            raise PeerError(f"{self.peer_address} runs host {peer.host!r} of the graph, "
                            f"expected {expected_host!r}")  # fmt: skip
        if peer.graph != self.me.graph:
            raise PeerError(f"peer runs graph {peer.graph!r}, this side {self.me.graph!r}")
        if peer.key_fingerprint != self.me.key_fingerprint:
            theirs, ours = peer.key_fingerprint or "(none)", self.me.key_fingerprint or "(none)"
            raise PeerError(
                f"the hosts have different link keys: {peer.host} uses key {theirs}, this "
                f"host {ours}; give both the same --key file (teleop keygen)"
            )
        differences = diff_hashes(self.me.hashes, peer.hashes)
        if differences:
            raise PeerError("message definitions differ between the hosts (rebuild both with "
                            "./bringup_scripts/setup from the same commit):\n  "
                            + "\n  ".join(differences))  # fmt: skip

    def close(self) -> None:
        """Stop answering."""
        self._stop.set()
        self._thread.join(1.0)
        self._sock.close()
