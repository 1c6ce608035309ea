"""Issue 18's fault campaign in the suite: a killed recorder leaves a readable bag.

``unilateral``: the recorder (``graph_monitor_local``) is SIGKILLed; the run
stops (a run that cannot record does not go on) and its bag reads up to at
most 1 s of sim time before the kill. Killed and frozen control stages on
both sides are in ``test_reproducible.py`` (compared with an unfaulted run);
every process of a walk, killed in turn: ``teleop bench faults``.
"""

from __future__ import annotations

import json

import pytest
from system_helpers import run_teleop

from tablis_teleop.analysis.bags import read_topics
from tablis_teleop.benchmarks.faults import readable_until_s

pytestmark = pytest.mark.slow


@pytest.mark.timeout(900)
def test_a_killed_recorder_stops_the_run_and_leaves_a_readable_bag(tmp_path):
    bag = tmp_path / "bag"
    result = run_teleop(
        "run",
        "--graph",
        "unilateral",
        "--scenario",
        "walk_forward",
        "--duration",
        "4",
        "--record",
        str(bag),
        "--fault",
        "kill:graph_monitor_local@2",
        timeout_s=800,
    )
    output = result.stdout + result.stderr
    assert result.returncode == 1, output[-4000:]
    assert "graph_monitor_local failed" in result.stdout, output[-4000:]
    injected = json.loads((bag / "faults.json").read_text())["injected"]
    assert injected[0]["node"] == "graph_monitor_local" and injected[0]["injected"]
    warnings: list[str] = []
    list(read_topics(bag, ("/slave/ground_truth",), warnings=warnings))
    assert warnings and "incomplete bag" in warnings[0], warnings
    until_s = readable_until_s(bag)
    print(f"recorder killed at {injected[0]['clock_s']:.3f} s; bag readable up to {until_s:.3f} s")
    assert injected[0]["clock_s"] - 1.0 <= until_s <= injected[0]["clock_s"]
