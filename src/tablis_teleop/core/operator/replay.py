"""Recorded tracker files: read (CSV, MCAP), check, fix clock jumps, play back.

Formats
-------
**CSV** (``*.csv``). Lines starting with ``#`` and blank lines are ignored.
The first other line is the header and must be exactly :data:`CSV_COLUMNS`::

    t_s,
    head_x, head_y, head_z, head_qx, head_qy, head_qz, head_qw,
    waist_…, left_hand_…, right_hand_…, left_foot_…, right_foot_…  (same 7 each)
    left_foot_force_n, right_foot_force_n

45 columns: time (s), then per tracker in :data:`~.sample.TRACKERS` order
the position (m, operator world frame) and unit quaternion (x, y, z, w),
then both vertical sole forces (N). Every data line must have 45 numbers.

**MCAP** (``*.mcap``, or a rosbag2 directory holding one). Two channel kinds
are understood:

* ``tablis_teleop/OperatorSample`` — this project's own: message encoding
  ``json``, schema encoding ``jsonschema`` (:data:`MCAP_JSON_SCHEMA`), one
  object per sample ``{"t_s": 1.5, "head": [x, y, z, qx, qy, qz, qw],
  "waist": [...], "left_hand": [...], "right_hand": [...], "left_foot": [...],
  "right_foot": [...], "left_foot_force_n": 343.2, "right_foot_force_n": 343.2}``;
  the time is ``t_s`` (not the MCAP log time). :func:`write_mcap` writes it.
* ``tablis_interfaces/msg/WholeBodyTargets`` (``ros2msg`` / ``cdr``), e.g. a
  ``--record`` bag: ``header.stamp`` is the time, ``com`` the waist, the
  other poses and forces by name. Replaying a recording of
  ``/operator/targets`` retargets it again: the robot then moves by
  scale × the recorded (already scaled) displacements.

Without ``topic`` the file must have exactly one such channel. Messages are
read in file order.

Errors: a file that cannot be used raises :class:`ReplayFileError` (a
:class:`~tablis_teleop.core.errors.ConfigError`) naming the file and the
line (CSV, 1-based, with the column) or the record (MCAP: the n-th message of
the channel, 1-based). Non-finite poses or forces and non-unit quaternions
are *data* (a tracker that lost tracking): they load, and the tracker
rejects those samples at run time. The time column must be finite.

Clock jumps
-----------
Let ``dt`` be the step from the previous kept row's recorded time:

* ``dt == 0``: a duplicate: the row is dropped (counted);
* ``dt < 0`` (clock went back) or ``dt > max_gap_s`` (default 1 s; clock
  jumped ahead): a clock jump. With ``on_clock_jump="retime"`` (default) the
  row is placed one nominal period (the median of the other steps) after the
  previous row and every later row shifts with it — the recorded motion
  stays intact, the jump disappears. With ``"error"`` loading fails naming
  the line/record. Every jump is listed in ``TrackerRecording.clock_jumps``.

Gaps up to ``max_gap_s`` are kept: a 0.5 s tracker dropout in a recording
plays back as a 0.5 s dropout.

The player's ``description`` (the tracker node's start log line and its
status ``source`` value) counts the re-timed jumps (naming the first lines or
records) and the dropped duplicates.

Playback: :class:`ReplayPlayer` returns, at playback time ``t``, the last
sample recorded at or before ``t0 + speed · t`` (no interpolation, so gaps
stay gaps), with its own time on the playback time line. After the last
sample it keeps returning it (no new data: the tracker holds) and reports
``finished``.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tablis_teleop.core.config import param, require
from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.operator.sample import TRACKERS, OperatorSample
from tablis_teleop.core.operator.source import OperatorSource
from tablis_teleop.topics import OPERATOR_TRACKER_SAMPLES

Vec = NDArray[np.float64]

_POSE_SUFFIXES = ("x", "y", "z", "qx", "qy", "qz", "qw")
#: The CSV header, in order.
CSV_COLUMNS: tuple[str, ...] = (
    "t_s",
    *(f"{name}_{suffix}" for name in TRACKERS for suffix in _POSE_SUFFIXES),
    "left_foot_force_n",
    "right_foot_force_n",
)
JSON_SCHEMA_NAME = "tablis_teleop/OperatorSample"
ROS_TARGETS_SCHEMA_NAME = "tablis_interfaces/msg/WholeBodyTargets"
DEFAULT_MCAP_TOPIC = OPERATOR_TRACKER_SAMPLES
_POSE_ARRAY = {"type": "array", "items": {"type": "number"}, "minItems": 7, "maxItems": 7}
#: JSON schema stored in MCAP files written by :func:`write_mcap`.
MCAP_JSON_SCHEMA: dict[str, Any] = {
    "title": JSON_SCHEMA_NAME,
    "description": "Six operator tracker poses [x y z qx qy qz qw] (m, unit quaternion, "
    "operator world frame) and both vertical sole forces (N) at time t_s (s).",
    "type": "object",
    "properties": {
        "t_s": {"type": "number"},
        **{name: _POSE_ARRAY for name in TRACKERS},
        "left_foot_force_n": {"type": "number"},
        "right_foot_force_n": {"type": "number"},
    },
    "required": ["t_s", *TRACKERS, "left_foot_force_n", "right_foot_force_n"],
}
CLOCK_JUMP_RULES = ("retime", "error")


class ReplayFileError(ConfigError):
    """A recording cannot be used; names the file and the line or record.

    Attributes:
        line: 1-based CSV line, or None.
        record: 1-based MCAP message index within the channel, or None.

    """

    def __init__(
        self,
        path: str | Path,
        location: str,
        value: object,
        reason: str,
        *,
        line: int | None = None,
        record: int | None = None,
    ) -> None:
        self.line = line
        self.record = record
        super().__init__(str(path), location, value, reason)


@dataclass(frozen=True)
class ClockJump:
    """One non-monotonic or over-long time step found while loading.

    Attributes:
        index: row index (0-based, among the kept rows) of the re-timed sample.
        location: ``"line N"`` (CSV) or ``"record N"`` (MCAP).
        recorded_dt_s: the step as recorded (s): negative, or > ``max_gap_s``.

    """

    index: int
    location: str
    recorded_dt_s: float


@dataclass(frozen=True, eq=False)
class TrackerRecording:
    """A loaded, time-checked recording (times strictly increasing).

    Attributes:
        path: where it came from.
        times_s: (N,) sample times after re-timing (s, the file's own origin).
        poses: (N, 6, 7) tracker poses.
        forces_n: (N, 2) left and right sole forces.
        clock_jumps: the jumps that were re-timed.
        duplicates_dropped: rows dropped because their time repeated the previous.

    """

    path: str
    times_s: Vec
    poses: Vec
    forces_n: Vec
    clock_jumps: tuple[ClockJump, ...] = ()
    duplicates_dropped: int = 0

    def __len__(self) -> int:
        return int(self.times_s.shape[0])

    @property
    def duration_s(self) -> float:
        """Time from the first to the last sample (s)."""
        return float(self.times_s[-1] - self.times_s[0])

    def sample(self, index: int, t_s: float | None = None) -> OperatorSample:
        """Sample ``index``, stamped ``t_s`` (default: its time since the first sample)."""
        t = float(self.times_s[index] - self.times_s[0]) if t_s is None else t_s
        f = self.forces_n[index]
        return OperatorSample(t, self.poses[index].copy(), float(f[0]), float(f[1]))


# --------------------------------------------------------------------------- timing


def _fix_times(
    path: str,
    raw_s: list[float],
    locations: list[str],
    kinds: list[dict[str, int]],
    max_gap_s: float,
    on_clock_jump: str,
) -> tuple[Vec, list[int], tuple[ClockJump, ...], int]:
    """Apply the clock-jump rule (module docstring); return times, kept rows, jumps, dups."""
    steps = np.diff(np.asarray(raw_s, dtype=np.float64))
    normal = steps[(steps > 0.0) & (steps <= max_gap_s)]
    nominal_s = float(np.median(normal)) if normal.size else 0.01
    kept = [0]
    times = [raw_s[0]]
    jumps: list[ClockJump] = []
    offset_s = 0.0
    duplicates = 0
    for i in range(1, len(raw_s)):
        dt = raw_s[i] - raw_s[i - 1]
        if dt == 0.0:
            duplicates += 1
            continue
        if dt < 0.0 or dt > max_gap_s:
            what = "went back" if dt < 0.0 else f"jumped ahead (> max_gap_s {max_gap_s:g} s)"
            if on_clock_jump == "error":
                raise ReplayFileError(
                    path, locations[i], raw_s[i], f"clock {what} by {dt:+.6g} s", **kinds[i]
                )
            offset_s += nominal_s - dt
            jumps.append(ClockJump(len(kept), locations[i], float(dt)))
        kept.append(i)
        times.append(raw_s[i] + offset_s)
    return np.asarray(times, dtype=np.float64), kept, tuple(jumps), duplicates


def _recording(
    path: str,
    raw_s: list[float],
    rows: list[Vec],
    forces: list[tuple[float, float]],
    locations: list[str],
    kinds: list[dict[str, int]],
    max_gap_s: float,
    on_clock_jump: str,
) -> TrackerRecording:
    if not raw_s:
        raise ReplayFileError(path, "<data>", None, "no samples in the file")
    require(max_gap_s > 0.0, "load_recording", "max_gap_s", max_gap_s, "must be > 0")
    require(
        on_clock_jump in CLOCK_JUMP_RULES,
        "load_recording",
        "on_clock_jump",
        on_clock_jump,
        f"not one of {list(CLOCK_JUMP_RULES)}",
    )
    times, kept, jumps, duplicates = _fix_times(
        path, raw_s, locations, kinds, max_gap_s, on_clock_jump
    )
    poses = np.asarray([rows[i] for i in kept], dtype=np.float64).reshape(-1, len(TRACKERS), 7)
    force_array = np.asarray([forces[i] for i in kept], dtype=np.float64).reshape(-1, 2)
    return TrackerRecording(path, times, poses, force_array, jumps, duplicates)


# --------------------------------------------------------------------------- CSV


def load_csv(
    path: str | Path, max_gap_s: float = 1.0, on_clock_jump: str = "retime"
) -> TrackerRecording:
    """Read a CSV recording (format and clock-jump rule in the module docstring).

    Raises:
        ReplayFileError: missing file, bad header, wrong column count, a
            non-number, a non-finite time, no data, or (rule ``error``) a clock jump.

    """
    path = Path(path)
    if not path.is_file():
        raise ReplayFileError(path, "<file>", str(path), "no such file")
    raw_s: list[float] = []
    rows: list[Vec] = []
    forces: list[tuple[float, float]] = []
    locations: list[str] = []
    kinds: list[dict[str, int]] = []
    header_seen = False
    with path.open(newline="") as handle:
        for line_no, line in enumerate(handle, start=1):
            text = line.strip()
            if not text or text.startswith("#"):
                continue
            fields = [f.strip() for f in next(csv.reader([text]))]
            if not header_seen:
                if tuple(fields) != CSV_COLUMNS:
                    wrong = next(
                        (
                            i
                            for i, (a, b) in enumerate(zip(fields, CSV_COLUMNS, strict=False))
                            if a != b
                        ),
                        min(len(fields), len(CSV_COLUMNS)),
                    )
                    got = fields[wrong] if wrong < len(fields) else "<missing>"
                    expected = CSV_COLUMNS[wrong] if wrong < len(CSV_COLUMNS) else "<end of line>"
                    raise ReplayFileError(
                        path,
                        f"line {line_no}, header column {wrong + 1}",
                        got,
                        f"expected {expected!r} (the header must be the "
                        f"{len(CSV_COLUMNS)} columns t_s, head_x, …, "
                        f"right_foot_force_n)",
                        line=line_no,
                    )
                header_seen = True
                continue
            if len(fields) != len(CSV_COLUMNS):
                raise ReplayFileError(
                    path,
                    f"line {line_no}",
                    text[:80],
                    f"expected {len(CSV_COLUMNS)} values, got {len(fields)}",
                    line=line_no,
                )
            values = np.empty(len(CSV_COLUMNS))
            for i, field in enumerate(fields):
                try:
                    values[i] = float(field)
                except ValueError:
                    raise ReplayFileError(
                        path,
                        f"line {line_no}, column {CSV_COLUMNS[i]}",
                        field,
                        "not a number",
                        line=line_no,
                    ) from None
            if not math.isfinite(values[0]):
                raise ReplayFileError(
                    path,
                    f"line {line_no}, column t_s",
                    fields[0],
                    "time must be finite",
                    line=line_no,
                )
            raw_s.append(float(values[0]))
            rows.append(values[1:-2])
            forces.append((float(values[-2]), float(values[-1])))
            locations.append(f"line {line_no}")
            kinds.append({"line": line_no})
    if not header_seen:
        raise ReplayFileError(path, "line 1", None, "empty file: no header")
    return _recording(str(path), raw_s, rows, forces, locations, kinds, max_gap_s, on_clock_jump)


def write_csv(path: str | Path, samples: Iterable[OperatorSample], comment: str = "") -> Path:
    """Write ``samples`` as a CSV recording (exact round trip: ``repr`` of each float)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as handle:
        for text in comment.splitlines():
            handle.write(f"# {text}\n")
        handle.write(",".join(CSV_COLUMNS) + "\n")
        for s in samples:
            values = [s.t_s, *s.poses.reshape(-1), s.left_foot_force_n, s.right_foot_force_n]
            handle.write(",".join(repr(float(v)) for v in values) + "\n")
    return path


# --------------------------------------------------------------------------- MCAP


def _mcap_file(path: Path) -> Path:
    if path.is_dir():
        files = sorted(path.glob("*.mcap"))
        if len(files) != 1:
            raise ReplayFileError(
                path,
                "<file>",
                [f.name for f in files],
                "a bag directory must hold exactly one .mcap file",
            )
        return files[0]
    if not path.is_file():
        raise ReplayFileError(path, "<file>", str(path), "no such file")
    return path


def _row_from_json(
    item: Any, location: str, path: Path, record: int
) -> tuple[float, Vec, tuple[float, float]]:
    def fail(key: str, value: object, reason: str) -> ReplayFileError:
        return ReplayFileError(path, f"{location}, key {key}", value, reason, record=record)

    if not isinstance(item, dict):
        raise fail("<root>", str(item)[:80], "expected a JSON object")
    row = np.empty((len(TRACKERS), 7))
    for i, name in enumerate(TRACKERS):
        value = item.get(name)
        if not isinstance(value, list) or len(value) != 7:
            raise fail(name, value, "expected a list of 7 numbers [x, y, z, qx, qy, qz, qw]")
        try:
            row[i] = [float(v) for v in value]
        except (TypeError, ValueError):
            raise fail(name, value, "not numbers") from None
    numbers = []
    for key in ("t_s", "left_foot_force_n", "right_foot_force_n"):
        value = item.get(key)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise fail(key, value, "expected a number")
        numbers.append(float(value))
    return numbers[0], row.reshape(-1), (numbers[1], numbers[2])


def _row_from_targets(msg: Any) -> tuple[float, Vec, tuple[float, float]]:
    row = np.empty((len(TRACKERS), 7))
    fields = {
        "head": "head",
        "waist": "com",
        "left_hand": "left_hand",
        "right_hand": "right_hand",
        "left_foot": "left_foot",
        "right_foot": "right_foot",
    }
    for i, name in enumerate(TRACKERS):
        pose = getattr(msg, fields[name])
        p, q = pose.position, pose.orientation
        row[i] = (p.x, p.y, p.z, q.x, q.y, q.z, q.w)
    stamp = msg.header.stamp
    t_s = int(stamp.sec) + int(stamp.nanosec) * 1e-9
    return t_s, row.reshape(-1), (float(msg.left_foot_force_n), float(msg.right_foot_force_n))


def _mcap_messages(path: Path, topic: str) -> Iterator[tuple[str, Any, int]]:
    """Yield ``(kind, payload, record)`` for the selected tracker channel, in file order."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    kinds = {JSON_SCHEMA_NAME: "json", ROS_TARGETS_SCHEMA_NAME: "ros2"}
    factory = DecoderFactory()
    decoders: dict[int, Any] = {}
    chosen: str | None = topic or None
    others: set[str] = set()
    record = 0
    with path.open("rb") as handle:
        try:
            reader = make_reader(handle)
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                name = schema.name if schema is not None else ""
                if topic and channel.topic != topic:
                    others.add(channel.topic)
                    continue
                if name not in kinds:
                    if topic:
                        raise ReplayFileError(
                            path,
                            f"topic {topic}",
                            name,
                            f"not a tracker channel (known schemas: {sorted(kinds)})",
                        )
                    others.add(channel.topic)
                    continue
                if chosen is None:
                    chosen = channel.topic
                elif channel.topic != chosen:
                    raise ReplayFileError(
                        path,
                        "topic",
                        sorted({chosen, channel.topic}),
                        "more than one tracker channel: choose one with replay_topic",
                    )
                record += 1
                if kinds[name] == "json":
                    try:
                        payload = json.loads(message.data)
                    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
                        raise ReplayFileError(
                            path,
                            f"record {record}",
                            message.data[:80],
                            f"bad JSON: {exc}",
                            record=record,
                        ) from None
                    yield "json", payload, record
                else:
                    if schema.id not in decoders:
                        decoders[schema.id] = factory.decoder_for(channel.message_encoding, schema)
                    decode = decoders[schema.id]
                    if decode is None:
                        raise ReplayFileError(
                            path,
                            f"record {record}",
                            channel.message_encoding,
                            "WholeBodyTargets must be CDR encoded",
                            record=record,
                        )
                    try:
                        payload = decode(message.data)
                    except Exception as exc:  # any CDR decoding failure is a bad record
                        raise ReplayFileError(
                            path,
                            f"record {record}",
                            None,
                            f"undecodable message: {exc}",
                            record=record,
                        ) from None
                    yield "ros2", payload, record
        except ReplayFileError:
            raise
        except (McapError, EOFError, ValueError, KeyError, OSError) as exc:
            raise ReplayFileError(
                path,
                f"record {record + 1}",
                None,
                f"unreadable MCAP ({type(exc).__name__}: {exc})",
                record=record + 1,
            ) from None
    if chosen is None or record == 0:
        raise ReplayFileError(
            path,
            f"topic {topic}" if topic else "<channels>",
            sorted(others),
            "no tracker samples (a channel of schema "
            f"{JSON_SCHEMA_NAME} or {ROS_TARGETS_SCHEMA_NAME})",
        )


def load_mcap(
    path: str | Path, topic: str = "", max_gap_s: float = 1.0, on_clock_jump: str = "retime"
) -> TrackerRecording:
    """Read an MCAP recording (formats and clock-jump rule in the module docstring).

    Raises:
        ReplayFileError: unreadable file, no or several tracker channels, a
            malformed record (named by its index), or (rule ``error``) a clock jump.

    """
    file = _mcap_file(Path(path))
    raw_s: list[float] = []
    rows: list[Vec] = []
    forces: list[tuple[float, float]] = []
    locations: list[str] = []
    kinds: list[dict[str, int]] = []
    for kind, payload, record in _mcap_messages(file, topic):
        location = f"record {record}"
        if kind == "json":
            t_s, row, force = _row_from_json(payload, location, file, record)
        else:
            t_s, row, force = _row_from_targets(payload)
        if not math.isfinite(t_s):
            raise ReplayFileError(
                file, f"{location}, key t_s", t_s, "time must be finite", record=record
            )
        raw_s.append(t_s)
        rows.append(row)
        forces.append(force)
        locations.append(location)
        kinds.append({"record": record})
    return _recording(str(file), raw_s, rows, forces, locations, kinds, max_gap_s, on_clock_jump)


def write_mcap(
    path: str | Path, samples: Iterable[OperatorSample], topic: str = DEFAULT_MCAP_TOPIC
) -> Path:
    """Write ``samples`` as an MCAP file with this project's JSON schema (module docstring)."""
    from mcap.writer import Writer

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("wb") as handle:
        writer = Writer(handle)
        writer.start(profile="", library="tablis_teleop")
        schema_id = writer.register_schema(
            name=JSON_SCHEMA_NAME,
            encoding="jsonschema",
            data=json.dumps(MCAP_JSON_SCHEMA).encode(),
        )
        channel_id = writer.register_channel(
            topic=topic, message_encoding="json", schema_id=schema_id
        )
        for seq, s in enumerate(samples):
            item = {
                "t_s": s.t_s,
                **{name: s.poses[i].tolist() for i, name in enumerate(TRACKERS)},
                "left_foot_force_n": s.left_foot_force_n,
                "right_foot_force_n": s.right_foot_force_n,
            }
            # MCAP times are unsigned: the sample's own t_s is the time that counts.
            stamp_ns = max(0, round(s.t_s * 1e9)) if math.isfinite(s.t_s) else 0
            writer.add_message(
                channel_id,
                log_time=stamp_ns,
                data=json.dumps(item).encode(),
                publish_time=stamp_ns,
                sequence=seq,
            )
        writer.finish()
    return path


def load_recording(
    path: str | Path, topic: str = "", max_gap_s: float = 1.0, on_clock_jump: str = "retime"
) -> TrackerRecording:
    """Load a ``.csv``, ``.mcap`` or rosbag2 directory by its name (see module docstring)."""
    path = Path(path)
    if path.suffix.lower() == ".csv":
        if topic:
            raise ReplayFileError(path, "replay_topic", topic, "CSV files have no topics")
        return load_csv(path, max_gap_s, on_clock_jump)
    if path.suffix.lower() == ".mcap" or path.is_dir():
        return load_mcap(path, topic, max_gap_s, on_clock_jump)
    raise ReplayFileError(
        path, "<file>", path.suffix, "expected a .csv or .mcap file or a bag directory"
    )


# --------------------------------------------------------------------------- playback


@dataclass(frozen=True)
class ReplayConfig:
    """Playback settings."""

    speed: float = param(1.0, "playback speed factor (2 = twice as fast)", lo=0.01, hi=100.0)

    def __post_init__(self) -> None:
        require(self.speed > 0.0, type(self).__name__, "speed", self.speed, "must be > 0")


class ReplayPlayer(OperatorSource):
    """Plays a :class:`TrackerRecording` by playback time (see module docstring)."""

    def __init__(self, recording: TrackerRecording, config: ReplayConfig | None = None) -> None:
        self.recording = recording
        self.config = config or ReplayConfig()
        self.description = f"replay {recording.path} ({len(recording)} samples, "
        self.description += f"{recording.duration_s:.2f} s, speed {self.config.speed:g}"
        # What loading repaired, so a log or status reader sees the file was not clean.
        if recording.clock_jumps:
            where = ", ".join(j.location for j in recording.clock_jumps[:3])
            more = ", …" if len(recording.clock_jumps) > 3 else ""
            n = len(recording.clock_jumps)
            self.description += f", {n} clock jump{'s' * (n > 1)} re-timed ({where}{more})"
        if recording.duplicates_dropped:
            n = recording.duplicates_dropped
            self.description += f", {n} duplicate time{'s' * (n > 1)} dropped"
        self.description += ")"
        self._index = -1
        self._sample: OperatorSample | None = None

    def _recorded_s(self, t_s: float) -> float:
        return float(self.recording.times_s[0]) + self.config.speed * t_s

    def sample(self, t_s: float) -> OperatorSample | None:
        """Last recorded sample at or before playback time ``t_s`` (its ``t_s`` on that line)."""
        times = self.recording.times_s
        index = int(np.searchsorted(times, self._recorded_s(t_s), side="right")) - 1
        if index < 0:
            return None
        if index != self._index:
            playback_s = float(times[index] - times[0]) / self.config.speed
            self._sample = self.recording.sample(index, playback_s)
            self._index = index
        return self._sample

    def finished(self, t_s: float) -> bool:
        """True once playback time is past the last sample."""
        return self._recorded_s(t_s) > float(self.recording.times_s[-1])
