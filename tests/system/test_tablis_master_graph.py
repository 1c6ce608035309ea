"""The tablis_master graph through the orchestrator: lockstep sim + controller, recorded."""

from __future__ import annotations

import numpy as np
import pytest
from system_helpers import run_teleop

from sim.tablis.model import load_tablis
from tablis_teleop.analysis.bags import read_topics

pytestmark = pytest.mark.slow


def test_tablis_master_graph_walks_in_lockstep(tmp_path):
    bag = tmp_path / "bag"
    result = run_teleop(
        "run", "--graph", "tablis_master", "--duration", "6", "--record", str(bag),
        timeout_s=120.0,
    )  # fmt: skip
    output = result.stdout + result.stderr
    assert result.returncode == 0, output
    assert "graph 'tablis_master' ready" in result.stdout, output
    topics = ("/master/state", "/master/joint_states", "/master/joint_torque_command")
    by_topic: dict[str, list] = {t: [] for t in topics}
    for _host, topic, _t, msg in read_topics(bag, topics):
        by_topic[topic].append(msg)
    states = by_topic["/master/joint_states"]
    assert len(states) > 500, output
    stamps = np.array([s.header.stamp.sec * 10**9 + s.header.stamp.nanosec for s in states])
    # Sim time never goes back; steps of exactly 1 ms (the repeats at t = 0 are the
    # sim waiting for the controller's first command).
    assert np.all(np.diff(stamps) >= 0)
    assert np.median(np.diff(np.unique(stamps))) == 1_000_000
    limit = load_tablis().master.tau_limit_nm
    for cmd in by_topic["/master/joint_torque_command"]:
        assert np.all(np.abs(np.array(cmd.effort)) <= limit)
    master = by_topic["/master/state"]
    assert master and master[-1].walked_distance_m > 0.02  # the virtual operator walks
    assert any(m.left_foot_contact for m in master) and any(not m.left_foot_contact for m in master)
