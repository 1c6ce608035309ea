"""rosbag2-compatible MCAP writing of serialized (CDR) messages, without rclpy.

Bags are written with ``rosbags`` (storage plugin MCAP, rosbag2 metadata
version 9), so ``ros2 bag``, Foxglove, ``rosbags`` and the ``mcap`` reader can
open them. Message definitions of the standard types come from the rosbags
Jazzy type store; ``tablis_interfaces`` types are registered from their
installed ``.msg`` files, so the MCAP schemas are complete.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from tablis_teleop.core.errors import TeleopError


class RecordingError(TeleopError):
    """The bag cannot be created or written."""


def interfaces_share_dir() -> Path:
    """Installed share directory of tablis_interfaces (holds msg/*.msg)."""
    import tablis_interfaces

    # <prefix>/lib/pythonX.Y/site-packages/tablis_interfaces -> <prefix>/share/...
    prefix = Path(tablis_interfaces.__file__).resolve().parents[4]
    share = prefix / "share" / "tablis_interfaces"
    if (share / "msg").is_dir():
        return share
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("tablis_interfaces"))


def project_typestore(msg_dir: Path | None = None) -> Typestore:
    """Jazzy type store plus every tablis_interfaces message."""
    store = get_typestore(Stores.ROS2_JAZZY)
    msg_dir = msg_dir or interfaces_share_dir() / "msg"
    types = {}
    for path in sorted(msg_dir.glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"tablis_interfaces/msg/{path.stem}"))
    store.register(types)
    return store


def clock_ns_from_cdr(data: bytes) -> int | None:
    """The time of a serialized ``rosgraph_msgs/Clock`` in ns; None if it is not one.

    CDR: a 4-byte encapsulation header (byte 1 is 1 for little endian), then
    ``int32 sec`` and ``uint32 nanosec``. Negative times are not sim times.
    """
    if len(data) < 12 or data[1] not in (0, 1):
        return None
    sec, nanosec = struct.unpack("<iI" if data[1] == 1 else ">iI", data[4:12])
    if sec < 0 or nanosec >= 1_000_000_000:
        return None
    return sec * 1_000_000_000 + nanosec


class BagRecorder:
    """Appends serialized messages to a new rosbag2 MCAP bag at ``path``."""

    def __init__(self, path: Path, typestore: Typestore | None = None) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise RecordingError(f"{self.path}: bag already exists (choose a new path)")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._store = typestore or project_typestore()
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self._connections: dict[str, object] = {}
        self.received: dict[str, int] = {}
        self.lost: dict[str, int] = {}
        self.skipped_types: dict[str, str] = {}
        self._closed = False

    def add_topic(self, topic: str, msgtype: str) -> bool:
        """Start recording ``topic``; False (remembered) if its type is unknown."""
        if topic in self._connections:
            return True
        if msgtype not in self._store.fielddefs:
            self.skipped_types[topic] = msgtype
            return False
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=self._store
        )
        self.received[topic] = 0
        self.lost[topic] = 0
        return True

    def write(self, topic: str, stamp_ns: int, data: bytes) -> None:
        """Write one serialized message logged at ``stamp_ns`` (wall or sim time, ns)."""
        if self._closed:
            return
        self._writer.write(self._connections[topic], stamp_ns, data)
        self.received[topic] += 1

    def count_lost(self, topic: str, count: int) -> None:
        """Record ``count`` samples that DDS reported lost on ``topic``."""
        self.lost[topic] = self.lost.get(topic, 0) + count

    def close(self) -> None:
        """Finish the bag (metadata.yaml) and write recording_stats.json beside it."""
        if self._closed:
            return
        self._closed = True
        self._writer.close()
        stats = {
            "topics": {t: {"received": self.received[t], "lost": self.lost.get(t, 0)}
                       for t in sorted(self.received)},
            "skipped_unknown_types": self.skipped_types,
            "total_received": sum(self.received.values()),
            "total_lost": sum(self.lost.values()),
        }  # fmt: skip
        (self.path / "recording_stats.json").write_text(json.dumps(stats, indent=2))
