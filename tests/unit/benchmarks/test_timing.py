"""bench timing: process naming, the process-tree CPU reader, and its refusals."""

from __future__ import annotations

import os
import subprocess
import sys
import time

from tablis_teleop.benchmarks import timing


def test_names_come_from_the_node_remap_else_the_module_else_the_program():
    assert timing._name("python -m sim.nodes.humanoid_sim --ros-args -r __node:=sim_a") == "sim_a"
    assert timing._name("/x/python -m tablis_teleop.cli run --graph g") == "tablis_teleop.cli"
    assert timing._name("/usr/bin/sleep 5") == "sleep"
    assert timing._name("") == "?"


def test_tree_cpu_finds_a_busy_child_and_counts_its_cpu():
    code = "import time\nt = time.process_time()\nwhile time.process_time() - t < 0.3: pass\n"
    child = subprocess.Popen([sys.executable, "-c", code + "time.sleep(5)"])
    try:
        deadline = time.monotonic() + 10.0
        cpu = 0.0
        while time.monotonic() < deadline and cpu < 0.25:
            tree = timing._tree_cpu(os.getpid())
            assert os.getpid() in tree
            cpu = tree.get(child.pid, ("", 0.0))[1]
            time.sleep(0.05)
        assert cpu >= 0.25
    finally:
        child.kill()
        child.wait()


def test_a_checkout_without_the_package_is_refused(tmp_path, capsys):
    assert timing.main(["--checkout", str(tmp_path)]) == 2
    assert "no src/tablis_teleop" in capsys.readouterr().err


def test_a_viewer_without_a_live_view_is_refused(capsys):
    assert timing.main(["--viewer"]) == 2
    assert "--viewer needs --foxglove" in capsys.readouterr().err


def test_one_process_is_refused_for_a_graph_without_a_one_process_loop(capsys):
    assert timing.main(["--graph", "bilateral_local", "--one-process"]) == 2
    assert "only the unilateral chain" in capsys.readouterr().err


def test_one_process_runs_the_graphs_own_scenario():
    assert timing._graph_scenario("unilateral") == "standing_idle"


def test_the_one_process_loop_reports_its_rtf_and_cpu(capsys):
    from tablis_teleop.benchmarks import one_process

    assert one_process.main(["--scenario", "standing_idle", "--duration", "0.1"]) == 0
    line = capsys.readouterr().out.strip()
    assert line.startswith(f"{one_process.RESULT_PREFIX} (standing_idle), 0.10 s sim in ")
    assert "(RTF " in line and "ms / sim s" in line and "fell" not in line
