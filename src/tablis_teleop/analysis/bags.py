"""Open the recordings of a run: one rosbag2 MCAP bag per host under BAG/<host>/.

``open_run(path)`` accepts the run's bag directory (holding ``run.yaml`` and
one sub-directory per host) or a single rosbag2 directory, and yields
``(topic, log_time_ns, message)`` for the requested topics, deserialized with
the project's type store.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from struct import error as struct_error
from typing import Any

import yaml
from rosbags.highlevel import AnyReader, AnyReaderError

from tablis_teleop.core.errors import TeleopError
from tablis_teleop.orchestrator.recorder import project_typestore


class BagError(TeleopError):
    """A recording cannot be opened or read."""


def host_bags(path: Path) -> dict[str, Path]:
    """Host name -> rosbag2 directory for a run directory (or a single bag).

    A directory counts as a bag when it holds ``metadata.yaml`` or, for a
    writer killed before closing, at least one ``*.mcap`` file.
    """
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such bag or run directory")
    if not path.is_dir():
        raise BagError(f"{path}: not a directory (give the bag or run directory)")
    if _is_bag(path):
        bags = {path.name: path}
    else:
        bags = {p.name: p for p in sorted(path.iterdir()) if p.is_dir() and _is_bag(p)}
    if not bags:
        raise BagError(
            f"{path}: no rosbag2 bag (metadata.yaml or *.mcap) in it or its sub-directories"
        )
    for bag in bags.values():
        _check_files(bag)
    return bags


MCAP_MAGIC = b"\x89MCAP0\r\n"


def _check_files(bag: Path) -> None:
    """Refuse what is not a recording at all (a truncated real MCAP passes: read what is whole)."""
    for mcap_file in sorted(bag.glob("*.mcap")):
        with mcap_file.open("rb") as f:
            head = f.read(len(MCAP_MAGIC))
        if head != MCAP_MAGIC:
            raise BagError(f"{mcap_file}: not an MCAP file: bad magic")
    metadata = bag / "metadata.yaml"
    if metadata.is_file():
        try:
            document = yaml.safe_load(metadata.read_text())
        except (yaml.YAMLError, UnicodeDecodeError) as exc:
            reason = str(exc).splitlines()[0]
            raise BagError(f"{metadata}: metadata.yaml does not parse: {reason}") from None
        if not isinstance(document, dict):
            raise BagError(f"{metadata}: metadata.yaml does not parse: not a mapping")


def _is_bag(path: Path) -> bool:
    # A recording killed before it closed has its MCAP file but no metadata.yaml.
    return (path / "metadata.yaml").is_file() or any(path.glob("*.mcap"))


def read_topics(
    path: Path, topics: tuple[str, ...], warnings: list[str] | None = None
) -> Iterator[tuple[str, str, int, Any]]:
    """Yield ``(host, topic, log_time_ns, message)`` for ``topics`` from every host bag.

    A bag whose writer was killed (no MCAP summary, last chunk cut) is read
    sequentially up to its last complete chunk; a line saying so is appended
    to ``warnings`` instead of raising. A message that does not deserialize
    with the project's message definitions is skipped and counted the same way.
    """
    store = project_typestore()
    for host, bag in host_bags(path).items():
        bad: dict[str, int] = {}
        try:
            if not (bag / "metadata.yaml").is_file():
                raise AnyReaderError("no metadata.yaml: the writer did not close")
            reader = AnyReader([bag], default_typestore=store)
            reader.open()
        except AnyReaderError as exc:
            count = 0
            for topic, stamp_ns, msg in _read_truncated(bag, topics, store, bad):
                count += 1
                yield host, topic, stamp_ns, msg
            if warnings is not None:
                warnings.append(f"{bag}: incomplete bag ({exc}); read {count} messages up to "
                                "its last complete chunk")  # fmt: skip
        else:
            try:
                yield from _read_complete(reader, host, topics, bad)
            finally:
                reader.close()
        if bad and warnings is not None:
            warnings.append(f"{bag}: skipped messages that do not deserialize: "
                            + ", ".join(f"{t} ({n})" for t, n in sorted(bad.items())))  # fmt: skip


def _read_complete(
    reader: AnyReader, host: str, topics: tuple[str, ...], bad: dict[str, int]
) -> Iterator[tuple[str, str, int, Any]]:
    connections = [c for c in reader.connections if c.topic in topics]
    if not connections:
        return  # (an empty list would mean "every connection" to rosbags)
    for conn, stamp_ns, raw in reader.messages(connections=connections):
        try:
            msg = reader.deserialize(raw, conn.msgtype)
        except AnyReaderError:
            bad[conn.topic] = bad.get(conn.topic, 0) + 1
            continue
        yield host, conn.topic, stamp_ns, msg


def _read_truncated(
    bag: Path, topics: tuple[str, ...], store: Any, bad: dict[str, int]
) -> Iterator[tuple[str, int, Any]]:
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader
    from rosbags.serde import SerdeError

    for mcap_file in sorted(bag.glob("*.mcap")):
        with mcap_file.open("rb") as stream:
            reader = NonSeekingReader(stream, record_size_limit=1 << 30)
            try:
                for schema, channel, message in reader.iter_messages(
                    topics=list(topics), log_time_order=False
                ):
                    if schema is None:
                        continue
                    try:
                        msg = store.deserialize_cdr(message.data, schema.name)
                    except SerdeError:
                        bad[channel.topic] = bad.get(channel.topic, 0) + 1
                        continue
                    yield channel.topic, message.log_time, msg
            except (McapError, EOFError, ValueError, struct_error):
                continue
