"""Recorded tracker files: CSV/MCAP round trips, errors naming the line/record, clock jumps."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tablis_teleop.core.errors import ConfigError, InputRejected
from tablis_teleop.core.operator.replay import (
    CSV_COLUMNS,
    ReplayConfig,
    ReplayFileError,
    ReplayPlayer,
    load_csv,
    load_mcap,
    load_recording,
    write_csv,
    write_mcap,
)
from tablis_teleop.core.operator.sample import OperatorSample
from tablis_teleop.core.operator.scenarios import make_scenario
from tablis_teleop.core.operator.source import make_source
from tablis_teleop.core.operator.tablis_source import TablisSource


def _samples(n: int = 50, dt_s: float = 0.011, t0_s: float = 100.0) -> list[OperatorSample]:
    """A 90 Hz-like recording of a moving operator (recorder clock starts at t0_s)."""
    scenario = make_scenario("tennis_swing", {"start_s": 0.0})
    out = []
    for k in range(n):
        s = scenario.sample(1.0 + k * dt_s)
        out.append(OperatorSample(t0_s + k * dt_s, s.poses, s.left_foot_force_n,
                                  s.right_foot_force_n))  # fmt: skip
    return out


def _item(sample: OperatorSample, left_n: float | None = None, right_n: float | None = None):
    names = ("head", "waist", "left_hand", "right_hand", "left_foot", "right_foot")
    return {"t_s": sample.t_s, **{n: sample.poses[i].tolist() for i, n in enumerate(names)},
            "left_foot_force_n": sample.left_foot_force_n if left_n is None else left_n,
            "right_foot_force_n": sample.right_foot_force_n if right_n is None else right_n}  # fmt: skip


def _write_json_mcap(path, items, topics=None):
    """An MCAP file of this project's JSON schema, one message per item (topics cycle)."""
    from mcap.writer import Writer

    topics = topics or ("/operator/tracker_samples",)
    with path.open("wb") as handle:
        writer = Writer(handle)
        writer.start()
        schema = writer.register_schema("tablis_teleop/OperatorSample", "jsonschema", b"{}")
        channels = [writer.register_channel(t, "json", schema) for t in topics]
        for i, item in enumerate(items):
            writer.add_message(channels[i % len(channels)], log_time=i, publish_time=i,
                               data=json.dumps(item).encode())  # fmt: skip
        writer.finish()
    return path


def _assert_same(recording, samples, times_s=None):
    assert len(recording) == len(samples)
    np.testing.assert_array_equal(recording.poses, np.array([s.poses for s in samples]))
    forces = [[s.left_foot_force_n, s.right_foot_force_n] for s in samples]
    np.testing.assert_array_equal(recording.forces_n, forces)
    expected = [s.t_s for s in samples] if times_s is None else times_s
    np.testing.assert_allclose(recording.times_s, expected, rtol=0, atol=1e-12)


def test_csv_round_trip_is_exact(tmp_path):
    samples = _samples()
    path = write_csv(tmp_path / "rec.csv", samples, comment="tennis\nrecorded by a test")
    text = path.read_text().splitlines()
    assert text[0] == "# tennis" and text[2] == ",".join(CSV_COLUMNS) and len(CSV_COLUMNS) == 45
    recording = load_csv(path)
    _assert_same(recording, samples)
    assert recording.clock_jumps == () and recording.duplicates_dropped == 0
    assert recording.duration_s == pytest.approx(49 * 0.011)


def test_mcap_round_trip_is_exact(tmp_path):
    samples = _samples()
    path = write_mcap(tmp_path / "rec.mcap", samples)
    _assert_same(load_mcap(path), samples)
    _assert_same(load_recording(path), samples)
    # One file with two tracker channels: the topic must be chosen.
    two = _write_json_mcap(tmp_path / "two.mcap", [_item(samples[0]), _item(samples[1], 1.0, 2.0)],
                           topics=("/a", "/b"))  # fmt: skip
    with pytest.raises(ReplayFileError, match="more than one tracker channel"):
        load_mcap(two)
    assert load_mcap(two, topic="/b").forces_n.tolist() == [[1.0, 2.0]]


def test_malformed_csv_names_the_line(tmp_path):
    samples = _samples(10)
    path = write_csv(tmp_path / "rec.csv", samples)
    lines = path.read_text().splitlines()
    # Line 7 (header is line 1, data from line 2): one value missing.
    lines[6] = lines[6].rsplit(",", 1)[0]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ReplayFileError) as err:
        load_csv(path)
    assert (
        err.value.line == 7
        and "line 7" in str(err.value)
        and "expected 45 values, got 44" in str(err.value)
    )
    assert isinstance(err.value, ConfigError) and err.value.source == str(path)
    # A non-number names the line and the column.
    lines = write_csv(path, samples).read_text().splitlines()
    fields = lines[4].split(",")
    fields[CSV_COLUMNS.index("right_hand_qw")] = "0.7O7"
    lines[4] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ReplayFileError) as err:
        load_csv(path)
    assert err.value.line == 5 and "right_hand_qw" in str(err.value) and "0.7O7" in str(err.value)
    # A wrong header names its line and column, after comment lines.
    path.write_text("# comment\n\nt_s,head_x,head_y\n1,2,3\n")
    with pytest.raises(ReplayFileError) as err:
        load_csv(path)
    assert err.value.line == 3 and "head_z" in str(err.value)
    # A non-finite time.
    lines = write_csv(path, samples).read_text().splitlines()
    lines[3] = "nan" + lines[3][lines[3].index(",") :]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ReplayFileError, match="line 4, column t_s"):
        load_csv(path)
    for text, what in (("", "no header"), (",".join(CSV_COLUMNS) + "\n", "no samples")):
        path.write_text(text)
        with pytest.raises(ReplayFileError, match=what):
            load_csv(path)
    with pytest.raises(ReplayFileError, match="no such file"):
        load_recording(tmp_path / "missing.csv")
    with pytest.raises(ReplayFileError, match=r"expected a \.csv or \.mcap"):
        load_recording(tmp_path / "rec.txt")


def test_malformed_mcap_names_the_record(tmp_path):
    samples = _samples(10)
    path = write_mcap(tmp_path / "rec.mcap", samples)
    # Truncated file (a crashed recorder): unreadable from some record on.
    data = path.read_bytes()
    (tmp_path / "cut.mcap").write_bytes(data[: len(data) // 2])
    with pytest.raises(ReplayFileError, match=r"record \d+.*unreadable MCAP"):
        load_mcap(tmp_path / "cut.mcap")
    (tmp_path / "junk.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(ReplayFileError, match="unreadable MCAP"):
        load_mcap(tmp_path / "junk.mcap")
    # A record with a force that is not a number: named by its index.
    items = [json.loads(json.dumps(_item(s))) for s in samples[:4]]
    items[2]["left_foot_force_n"] = "x"
    items[3]["right_hand"] = [0.0, 0.0]
    with pytest.raises(ReplayFileError) as err:
        load_mcap(_write_json_mcap(tmp_path / "bad.mcap", items))
    assert err.value.record == 3 and "record 3, key left_foot_force_n" in str(err.value)
    with pytest.raises(ReplayFileError, match="record 2, key right_hand"):
        load_mcap(_write_json_mcap(tmp_path / "bad2.mcap", [items[0], items[3]]))
    with pytest.raises(ReplayFileError, match="no tracker samples"):
        load_mcap(write_mcap(tmp_path / "empty.mcap", []))


def test_non_finite_poses_are_data_rejected_per_sample(tmp_path):
    samples = _samples(5)
    poses = samples[2].poses.copy()
    poses[3, 0] = np.nan  # the right-hand tracker lost tracking
    samples[2] = OperatorSample(samples[2].t_s, poses, 300.0, 300.0)
    recording = load_csv(write_csv(tmp_path / "rec.csv", samples))
    assert len(recording) == 5
    with pytest.raises(InputRejected) as err:
        recording.sample(2).validated()
    assert err.value.field == "right_hand.position"
    recording.sample(1).validated()


def test_clock_jumps_are_retimed_and_gaps_kept(tmp_path):
    dt = 0.01
    raw = [0.0, 0.01, 0.02, 0.03, -4.97, -4.96, -4.96, -4.46, -4.45, 45.55, 45.56]
    #     line  2     3     4     5     6(back) 7      8(dup) 9(0.5 s gap) 10  11(ahead) 12
    base = _samples(len(raw))
    samples = [OperatorSample(t, s.poses, s.left_foot_force_n, s.right_foot_force_n)
               for t, s in zip(raw, base, strict=True)]  # fmt: skip
    path = write_csv(tmp_path / "jumps.csv", samples)
    recording = load_csv(path)
    kept = [s for i, s in enumerate(samples) if i != 6]  # the duplicate time is dropped
    expected_t = [0.0, 0.01, 0.02, 0.03, 0.04, 0.05, 0.55, 0.56, 0.57, 0.58]
    _assert_same(recording, kept, expected_t)
    assert recording.duplicates_dropped == 1
    assert [(j.location, round(j.recorded_dt_s, 6)) for j in recording.clock_jumps] == [
        ("line 6", -5.0), ("line 11", 50.0),
    ]  # fmt: skip
    assert np.diff(recording.times_s).min() > 0.0
    assert np.diff(recording.times_s).max() == pytest.approx(0.5)  # the dropout stays a dropout
    assert dt == pytest.approx(np.median(np.diff(recording.times_s)))
    # The strict rule refuses the file, naming the line.
    with pytest.raises(ReplayFileError) as err:
        load_csv(path, on_clock_jump="error")
    assert err.value.line == 6 and "clock went back" in str(err.value)
    ahead = write_csv(tmp_path / "ahead.csv", [samples[i] for i in (7, 8, 9, 10)])
    with pytest.raises(ReplayFileError, match=r"line 4.*jumped ahead"):
        load_csv(ahead, on_clock_jump="error")
    # The same rule in MCAP files (times from the samples, not the log times).
    mcap_recording = load_mcap(write_mcap(tmp_path / "jumps.mcap", samples))
    _assert_same(mcap_recording, kept, expected_t)
    assert mcap_recording.clock_jumps[0].location == "record 5"
    # The player's description (node log, status "source") says what loading repaired.
    described = ReplayPlayer(recording).description
    assert "2 clock jumps re-timed (line 6, line 11)" in described
    assert "1 duplicate time dropped" in described
    assert "1 clock jump re-timed (line 4)" in ReplayPlayer(load_csv(ahead)).description
    clean = ReplayPlayer(load_csv(write_csv(tmp_path / "clean.csv", base[:4]))).description
    assert "re-timed" not in clean and "dropped" not in clean


def test_player_plays_at_recorded_and_scaled_speed(tmp_path):
    samples = _samples(20, dt_s=0.01)
    recording = load_recording(write_csv(tmp_path / "rec.csv", samples))
    player = ReplayPlayer(recording)
    first = player.sample(0.0)
    assert first.t_s == 0.0 and np.array_equal(first.poses, samples[0].poses)
    assert player.sample(0.004) is first  # no new data between recorded samples
    assert np.array_equal(player.sample(0.0501).poses, samples[5].poses)
    assert player.sample(0.0501).t_s == pytest.approx(0.05)
    assert not player.finished(0.19) and player.finished(0.2)
    assert player.sample(5.0).t_s == pytest.approx(0.19)  # holds the last sample
    fast = ReplayPlayer(recording, ReplayConfig(speed=2.0))
    s = fast.sample(0.0501)  # 2x: 0.1 s of recording in 0.05 s
    assert np.array_equal(s.poses, samples[10].poses) and s.t_s == pytest.approx(0.05)
    assert fast.finished(0.1)
    with pytest.raises(ConfigError):
        ReplayConfig(speed=0.0)


def test_make_source_kinds(tmp_path):
    path = write_csv(tmp_path / "rec.csv", _samples(3))
    source = make_source("replay", replay_file=str(path), replay_speed=0.5)
    assert isinstance(source, ReplayPlayer) and source.config.speed == 0.5
    assert "rec.csv" in source.description
    assert make_source("scenario", scenario="high_kick").name == "high_kick"
    # The exoskeleton source (its own tests: test_tablis_source.py) is built by kind too.
    assert isinstance(make_source("tablis"), TablisSource)
    with pytest.raises(ConfigError) as err:
        make_source("replay", replay_file="")
    assert err.value.key == "replay_file"
    with pytest.raises(ConfigError) as err:
        make_source("vive")
    assert err.value.key == "source"
    with pytest.raises(ConfigError, match="CSV files have no topics"):
        make_source("replay", replay_file=str(path), replay_topic="/x")
