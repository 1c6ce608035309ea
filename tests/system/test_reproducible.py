"""Same graph, scenario, parameters and seed: bit-identical streams (exact lockstep).

Each graph runs twice through the orchestrator, as a user would; the two
recordings must agree element-wise at every common stamp (difference exactly
0) on the robot's joint command, and on the bilateral graph also on the
master's torque command. One run may hold a few more samples at its end (a
run stops at a wall-clock moment), never a hole or a conflicting repeat.
"""

from __future__ import annotations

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
)
BILATERAL = (("--duration", "1.5"), ("/slave/joint_command", "/master/joint_torque_command"))


@pytest.mark.parametrize(
    ("graph", "extra", "topics"),
    [("unilateral", *UNILATERAL), ("bilateral_local", *BILATERAL)],
    ids=["unilateral", "bilateral_local"],
)
def test_two_runs_are_identical_at_every_stamp(tmp_path, graph, extra, topics):
    a = _record(tmp_path, "a", "--graph", graph, *extra)
    b = _record(tmp_path, "b", "--graph", graph, *extra)
    for topic in topics:
        result = compare_stream(a, b, topic)
        print(f"\n{graph}: {result.summary()}")
        assert result.common >= 500, result.summary()
        assert result.reproducible, result.summary()
