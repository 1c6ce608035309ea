"""The Unitree G1 through the unilateral graph (``--robot g1``): every node drives it, it stands.

The same graph and scenario as Talos' runs; only ``--robot`` differs. What the
nodes take from config/robots/g1.yaml (and the tuned config/params/robots/g1.yaml)
is checked on the plan in tests/unit/orchestrator; here the G1 stands through
the whole chain in lockstep.
"""

from __future__ import annotations

import pytest
import yaml
from system_helpers import assert_exact_lockstep, run_teleop

from tablis_teleop.analysis.metrics import falls_metrics
from tablis_teleop.analysis.recording import load_recording, run_robot
from tablis_teleop.analysis.unilateral import unilateral_metrics
from tablis_teleop.core.kinematics.robot_model import load_robot

pytestmark = pytest.mark.slow


@pytest.mark.timeout(1200)  # lockstep: ~1.5 min wall on an idle 2-core machine
def test_the_g1_stands_through_the_unilateral_graph(tmp_path):
    bag = tmp_path / "g1"
    result = run_teleop("run", "--graph", "unilateral", "--robot", "g1", "--scenario",
                        "standing_idle", "--duration", "10", "--record", str(bag),
                        timeout_s=1100)  # fmt: skip
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr
    run = yaml.safe_load((bag / "run.yaml").read_text())
    assert run["robot"] == "g1" and run_robot(bag) == "g1"
    robots = {p["name"]: p["params"]["robot"] for p in run["processes"] if "robot" in p["params"]}
    assert set(robots.values()) == {"g1"}, robots
    assert {"humanoid_sim", "slave_stabilizer", "ik_smoother", "operator_tracker"} <= set(robots)
    rec = load_recording(bag)
    assert_exact_lockstep(result.stdout, rec)
    m = unilateral_metrics(bag, load_robot("g1"))
    assert not m["fall"]["fallen"], m["fall"]
    assert m["fall"]["min_zmp_margin_m"] > 0.0  # the measured ZMP stayed inside the G1's soles
    falls = falls_metrics(rec)
    assert falls["max_torso_tilt_rad"] < 0.05, falls  # upright (0.005 rad measured)
