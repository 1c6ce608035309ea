"""The slave_sim graph through the orchestrator: lockstep sim + stabilizer + standing command."""

from __future__ import annotations

import itertools
import re
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader
from system_helpers import run_teleop

from tablis_teleop.analysis.bags import read_topics
from tablis_teleop.orchestrator.recorder import project_typestore

pytestmark = pytest.mark.slow

SUMMARY = re.compile(
    r"summary: sim (?P<sim>[\d.]+) s in (?P<wall>[\d.]+) s wall \(RTF (?P<rtf>[\d.]+)\), "
    r"(?P<steps>\d+) steps, (?P<stale>\d+) stale commands, (?P<overruns>\d+) overruns, (?P<rejected>\d+) rejected "
    r"commands, fallen: (?P<fallen>\w+)"
)


def test_slave_sim_graph_stands_in_lockstep_and_records(tmp_path):
    """3 s of sim time (the orchestrator counts lockstep durations in sim time)."""
    bag = tmp_path / "bag"
    result = run_teleop(  # as a user runs it: not verbose
        "run",
        "--graph",
        "slave_sim",
        "--duration",
        "3",
        "--record",
        str(bag),
        timeout_s=240.0,
        TABLIS_VERBOSE="0",
    )
    output = result.stdout + result.stderr
    assert result.returncode == 0, output
    # The nodes' info lines are in the run's log files, not on the terminal.
    logs = Path(re.search(r"node logs: (\S+)", result.stdout)[1])
    assert "[INFO] robot talos" in (logs / "humanoid_sim.log").read_text()
    assert "[INFO]" not in result.stdout.replace("[INFO] summary:", ""), result.stdout
    match = SUMMARY.search(output)
    assert match, output
    print(f"\nslave_sim: {match.group(0)}")
    assert match["fallen"] == "no"
    assert float(match["sim"]) >= 3.0  # lockstep durations are sim time
    assert int(match["rejected"]) == 0
    # Exact lockstep: every step on the joint command stamped with its own time.
    assert (int(match["stale"]), int(match["overruns"])) == (0, 0)

    messages = list(read_topics(bag, ("/slave/ground_truth", "/slave/sensors")))
    truths = [m for _, topic, _, m in messages if topic == "/slave/ground_truth"]
    sensors = [m for _, topic, _, m in messages if topic == "/slave/sensors"]
    assert len(truths) > 50 and len(sensors) > 200
    assert not any(t.fallen for t in truths)
    assert min(t.zmp_margin_m for t in truths[5:]) > 0.03
    stages = [s.stage for s in sensors[-1].trace]
    assert stages == ["command", "slave_stabilizer", "humanoid_sim"]  # every hop stamped
    # t = 0 is offered repeatedly until the chain is up; then one control period per sample.
    stamps = sorted({s.header.stamp.sec * 10**9 + s.header.stamp.nanosec for s in sensors})
    assert {b - a for a, b in itertools.pairwise(stamps)} == {2_000_000}

    # The bag's timeline is the run's sim time (log time = the sim clock at
    # reception), not the wall time the run took: rosbags reads it back.
    with AnyReader([bag / "local"], default_typestore=project_typestore()) as reader:
        start_s, duration_s = reader.start_time * 1e-9, reader.duration * 1e-9
    assert 0.0 <= start_s < 0.5, start_s
    assert 2.9 <= start_s + duration_s <= float(match["sim"]) + 0.01, (start_s, duration_s)
