"""Open the recordings of a run: one rosbag2 MCAP bag per host under BAG/<host>/.

``open_run(path)`` accepts the run's bag directory (holding ``run.yaml`` and
one sub-directory per host) or a single rosbag2 directory, and yields
``(topic, log_time_ns, message)`` for the requested topics, deserialized with
the project's type store.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

from rosbags.highlevel import AnyReader

from tablis_teleop.core.errors import TeleopError
from tablis_teleop.orchestrator.recorder import project_typestore


class BagError(TeleopError):
    """A recording cannot be opened or read."""


def host_bags(path: Path) -> dict[str, Path]:
    """Host name -> rosbag2 directory for a run directory (or a single bag)."""
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such bag or run directory")
    if (path / "metadata.yaml").is_file():
        return {path.name: path}
    bags = {p.name: p for p in sorted(path.iterdir()) if (p / "metadata.yaml").is_file()}
    if not bags:
        raise BagError(f"{path}: no rosbag2 bag (metadata.yaml) in it or its sub-directories")
    return bags


def read_topics(path: Path, topics: tuple[str, ...]) -> Iterator[tuple[str, str, int, Any]]:
    """Yield ``(host, topic, log_time_ns, message)`` for ``topics`` from every host bag."""
    store = project_typestore()
    for host, bag in host_bags(path).items():
        with AnyReader([bag], default_typestore=store) as reader:
            connections = [c for c in reader.connections if c.topic in topics]
            if not connections:
                continue  # (an empty list would mean "every connection" to rosbags)
            for conn, stamp_ns, raw in reader.messages(connections=connections):
                yield host, conn.topic, stamp_ns, reader.deserialize(raw, conn.msgtype)
