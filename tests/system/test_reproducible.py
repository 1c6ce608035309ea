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
(issue 18's freeze fault). A third bilateral run has a stage *killed* on each
side (``--fault kill:NODE@T``), restarted by its graph's policy: it is
identical up to the kill and close to the first run after it (a restarted
stage rejoins where its predecessor was, without a jump).
"""

from __future__ import annotations

import itertools
import json
import re

import numpy as np
import pytest
from system_helpers import run_teleop

from tablis_teleop.analysis.compare import compare_stream
from tablis_teleop.benchmarks.faults import command_stream, deviation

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


@pytest.fixture(scope="module")
def first_runs(tmp_path_factory):
    """Run "a" of each graph, recorded once for the module's tests."""
    runs = {}

    def get(graph: str, extra: tuple[str, ...]):
        if graph not in runs:
            runs[graph] = _record(tmp_path_factory.mktemp(graph), "a", "--graph", graph, *extra)
        return runs[graph]

    return get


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
def test_two_runs_are_identical_at_every_stamp(tmp_path, first_runs, graph, extra, topics, freezes):
    a = first_runs(graph, extra)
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


# Killed while the robot stands (the bilateral run above: ready at ~1 s, 1.5 s more).
KILLS = {"ik_smoother": 1.4, "tablis_controller": 1.8}
# The recorder (best effort, no history) can lose a stretch of samples around a kill: one
# loaded full-suite run lost 128 of the 1 kHz torque commands after the controller's restart
# (a new publisher it met later than the sim, which waits for it), one run alone lost 22 ms of
# every slave stream at the controller's kill, the never-restarted sim's /slave/sensors
# included, while the sims stepped on (lockstep: no step without the command of its stamp,
# tests/nodes; the first bag's /master/joint_states had every step). So one gap per kill,
# starting within RECORDER_GAP_START_S of it, is the recorder's; any other missing stamp is a
# hole. The lost recording is a recorder defect of its own (its QoS), not a control one.
RECORDER_GAP_START_S = 0.05


def _recorder_gap_holes(run: dict, injected: list) -> int:
    """Stamps missing from ``run`` in the first gap after each kill (see RECORDER_GAP_START_S).

    A killed process may still publish a few steps after the sim time the fault was
    injected at, so a gap counts when it starts at the kill or shortly after.
    """
    stamps = sorted(run)
    period = int(np.min(np.diff(stamps)))
    allowed = 0
    for d in injected:
        kill_ns = round(d["clock_s"] * 1e9)
        latest_ns = kill_ns + round(RECORDER_GAP_START_S * 1e9)
        for a, b in itertools.pairwise(stamps):
            if kill_ns - period <= a <= latest_ns and b - a > period:
                allowed += (b - a) // period - 1
                break
    return allowed


@pytest.mark.timeout(1800)
def test_killed_stages_rejoin_where_they_left_off(tmp_path, first_runs):
    extra, _topics, _ = BILATERAL
    a = first_runs("bilateral_local", extra)
    c = tmp_path / "c"
    faults = [arg for node, t in KILLS.items() for arg in ("--fault", f"kill:{node}@{t:g}")]
    result = run_teleop(
        "run",
        "--graph",
        "bilateral_local",
        *extra,
        "--record",
        str(c),
        "--seed",
        "3",
        *faults,
        timeout_s=900,
    )
    output = result.stdout + result.stderr
    assert result.returncode == 0, output[-3000:]
    for node in KILLS:  # the graph's restart policy brought each back
        assert f"{node} exited with code -9; restarting in" in result.stdout, output[-3000:]
    injected = json.loads((c / "faults.json").read_text())["injected"]
    assert [(d["node"], d["injected"]) for d in injected] == [(n, True) for n in KILLS]
    first_ns = round(min(d["clock_s"] for d in injected) * 1e9)
    last_s = max(d["clock_s"] for d in injected)
    for topic in ("/slave/joint_command", "/master/joint_torque_command"):
        ref, _ = command_stream(a, topic)
        run, _ = command_stream(c, topic)
        before = [s for s in run if s < first_ns and s in ref]
        assert before and all(np.array_equal(run[s], ref[s]) for s in before), topic
        assert max(run) / 1e9 > last_s + 0.5, topic  # the chain went on after the restarts
        allowed = _recorder_gap_holes(run, injected)
        for node, d in zip(KILLS, injected, strict=True):
            dev = deviation(ref, run, round(d["clock_s"] * 1e9))
            print(f"{topic}: kill {node} at {d['clock_s']:.3f} s: {dev}")
            assert dev["holes"] == allowed, (topic, dev, allowed)  # 0, or the recorder's gap
            # No jump on resume: the largest step of the next 0.5 s is the unfaulted run's.
            assert dev["max_step_after"] <= 1.5 * dev["reference_max_step"], (topic, node, dev)
    # The robot's joint targets stay where the unfaulted run has them (the restarted IK
    # warm-starts to the same solution; the controller's restart moves the operator's
    # feedback, not the robot).
    dev = deviation(*(command_stream(b, "/slave/joint_command")[0] for b in (a, c)), first_ns)
    assert dev["max_difference"] <= 0.01, dev
