"""Recordings round-trip through rosbags and mcap; a killed recording is still read."""

import pytest
from mcap.reader import make_reader

from tablis_teleop.analysis.bags import BagError, read_topics
from tablis_teleop.orchestrator.recorder import BagRecorder, project_typestore

STORE = project_typestore()
PROBE = STORE.types["tablis_interfaces/msg/DelayProbe"]


def _write(path, n):
    rec = BagRecorder(path, STORE)
    assert rec.add_topic("/delay/completed", "tablis_interfaces/msg/DelayProbe")
    for i in range(n):
        msg = PROBE(
            seq=i, segment="slave", sent_wall_ns=i, reflected_wall_ns=i + 1,
            returned_wall_ns=i + 2, reflected_by="x" * 200, sim_time=True, sent_sim_ns=i,
            due_sim_ns=i + 1, reflected_sim_ns=i + 1, returned_sim_ns=i + 2,
        )  # fmt: skip
        rec.write("/delay/completed", 1_000_000 + i, STORE.serialize_cdr(msg, PROBE.__msgtype__))
    return rec


def test_round_trip_with_rosbags_and_mcap(tmp_path):
    _write(tmp_path / "bag", 100).close()
    got = [m.seq for _h, _t, _s, m in read_topics(tmp_path / "bag", ("/delay/completed",))]
    assert got == list(range(100))
    with (tmp_path / "bag" / "bag.mcap").open("rb") as f:
        reader = make_reader(f)
        assert sum(1 for _ in reader.iter_messages()) == 100
        assert reader.get_summary().schemas  # full message definitions are embedded
    assert (tmp_path / "bag" / "recording_stats.json").is_file()


def test_killed_recording_is_read_up_to_the_last_complete_chunk(tmp_path):
    rec = _write(tmp_path / "bag", 8000)  # > 1 MiB: several chunks
    rec._writer.close()  # finish properly, then cut it as a SIGKILL would
    mcap = tmp_path / "bag" / "bag.mcap"
    data = mcap.read_bytes()
    mcap.write_bytes(data[: int(len(data) * 0.6)])
    warnings = []
    got = [
        m.seq for _h, _t, _s, m in read_topics(tmp_path / "bag", ("/delay/completed",), warnings)
    ]
    assert 1000 < len(got) < 8000
    assert got == list(range(len(got)))  # a prefix, nothing garbled
    assert len(warnings) == 1 and "incomplete bag" in warnings[0]


def test_missing_path_is_a_one_line_error(tmp_path):
    with pytest.raises(BagError, match="no such bag"):
        list(read_topics(tmp_path / "nope", ("/x",)))
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match="no rosbag2 bag"):
        list(read_topics(tmp_path / "empty", ("/x",)))
