"""Same graph, scenario, parameters and seed: bit-identical streams (exact lockstep).

Each graph runs twice through the orchestrator, as a user would; the two
recordings must agree element-wise at every common stamp (difference exactly
0) on the robot's joint command, and on the bilateral graph also on the
master's torque command. One run may hold a few more samples at its end (a
run stops at a wall-clock moment), never a hole or a conflicting repeat.

The second run has processes *frozen* (``--fault freeze:NODE@T+D``: SIGSTOP,
then SIGCONT after D s of wall time) on the robot's side and, in the
bilateral graph, on the operator's: a hung process stops the lockstep chain,
no sim time passes, and the run goes on bit for bit as if nothing happened
(issue 18's freeze fault).
"""

from __future__ import annotations

import json
import re

import pytest
from system_helpers import run_teleop

from tablis_teleop.analysis.compare import compare_stream

pytestmark = pytest.mark.slow

STALE = re.compile(r"summary: .* (?P<stale>\d+) stale commands, (?P<overruns>\d+) overruns")


def _record(tmp_path, name: str, *args: str) -> object:
    bag = tmp_path / name
    result = run_teleop("run", *args, "--record", str(bag), "--seed", "3", timeout_s=600)
    output = result.stdout + result.stderr
    assert result.returncode == 0, output[-3000:]
    match = STALE.search(output)
    assert match, output[-3000:]
    assert (int(match["stale"]), int(match["overruns"])) == (0, 0), match.group(0)
    return bag


UNILATERAL = (
    ("--scenario", "walk_forward", "--duration", "2"),
    ("/slave/joint_command", "/slave/whole_body_command"),
    ("freeze:ik_smoother@1.2+1", "freeze:slave_stabilizer@1.6+0.5"),
)
BILATERAL = (
    ("--duration", "1.5"),
    ("/slave/joint_command", "/master/joint_torque_command"),
    ("freeze:balance_assist@1.5+1", "freeze:tablis_controller@1.8+1"),
)


@pytest.mark.parametrize(
    ("graph", "extra", "topics", "freezes"),
    [("unilateral", *UNILATERAL), ("bilateral_local", *BILATERAL)],
    ids=["unilateral", "bilateral_local"],
)
def test_two_runs_are_identical_at_every_stamp(tmp_path, graph, extra, topics, freezes):
    a = _record(tmp_path, "a", "--graph", graph, *extra)
    faults = [arg for spec in freezes for arg in ("--fault", spec)]
    b = _record(tmp_path, "b", "--graph", graph, *extra, *faults)
    injected = json.loads((b / "faults.json").read_text())["injected"]
    assert [d["kind"] + ":" + d["node"] for d in injected] == [
        spec.split("@")[0] for spec in freezes
    ]
    assert all(d["injected"] and d["clock_s"] >= d["at_s"] for d in injected), injected
    for topic in topics:
        result = compare_stream(a, b, topic)
        print(f"\n{graph}: {result.summary()}")
        assert result.common >= 500, result.summary()
        assert result.reproducible, result.summary()
