"""The orchestrator end to end on one host: run, record, stop, restart, refuse bad input."""

from __future__ import annotations

import signal
import subprocess
import textwrap

import pytest
from system_helpers import (
    TELEOP,
    OutputReader,
    processes_matching,
    run_teleop,
    teleop_env,
)

from tablis_teleop.analysis.delay import load_delay_samples

pytestmark = pytest.mark.slow


def test_local_graph_runs_records_and_leaves_nothing_behind(tmp_path):
    bag = tmp_path / "bag"
    result = run_teleop(
        "run", "--graph", "delay_probe_local", "--duration", "3", "--record", str(bag)
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "graph 'delay_probe_local' ready" in result.stdout
    assert "[boundary_prober]" in result.stdout  # prefixed logs
    assert "\033[" not in result.stdout  # colourless when piped
    assert (bag / "run.yaml").is_file()  # resolved configuration beside the bag
    samples = load_delay_samples(bag)
    assert set(samples) == {"master", "slave"}
    for s in samples.values():
        summary = s.summary()
        assert summary["count"] > 100
        assert 0.0 < summary["p50_ms"] < 50.0
    assert not processes_matching(str(bag))  # the monitors' command lines carry the bag path


def test_sigint_stops_the_whole_tree_and_closes_the_bag(tmp_path):
    bag = tmp_path / "bag"
    proc = subprocess.Popen(
        [str(TELEOP), "run", "--graph", "delay_probe_local", "--record", str(bag)],
        env=teleop_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    try:
        OutputReader(proc).wait_for("ready in", timeout_s=60)
        children = processes_matching(str(bag))
        assert children, "the monitors' command lines carry the bag path"
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert not processes_matching(str(bag))
    assert (bag / "local" / "metadata.yaml").is_file()
    assert (bag / "local" / "recording_stats.json").is_file()


def _flaky_graph(tmp_path, fail_times: int, max_restarts: int):
    path = tmp_path / "flaky.yaml"
    path.write_text(
        textwrap.dedent(f"""\
        name: flaky
        nodes:
          - name: flaky
            executable: flaky_node
            params: {{fail_after_s: 0.3, fail_times: {fail_times}, counter_file: {tmp_path}/count}}
            restart: {{policy: on-failure, max_restarts: {max_restarts}, backoff_s: 0.1}}
    """)
    )
    return path


def test_crashing_node_is_restarted_per_policy(tmp_path):
    result = run_teleop("run", "--graph", str(_flaky_graph(tmp_path, 1, 2)), "--duration", "2")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "flaky exited with code 1; restarting in 0.10 s (restart 1/2)" in result.stdout
    assert (tmp_path / "count").read_text() == "2"


def test_node_failing_beyond_its_restarts_fails_the_run(tmp_path):
    result = run_teleop("run", "--graph", str(_flaky_graph(tmp_path, 5, 1)), "--duration", "20")
    assert result.returncode == 1, result.stdout + result.stderr
    assert "flaky failed (exit code 1, no restarts left)" in result.stdout
    assert (tmp_path / "count").read_text() == "2"


def test_bad_parameter_value_starts_nothing(tmp_path):
    result = run_teleop("run", "--graph", "delay_probe_local", "--set",
                        "boundary_prober.probe_rate_hz=-5", "--record", str(tmp_path / "bag"))  # fmt: skip
    assert result.returncode == 2
    assert "command line --set" in result.stderr and "probe_rate_hz" in result.stderr
    assert "-5" in result.stderr
    assert not (tmp_path / "bag").exists()


def test_dry_run_prints_the_plan_and_starts_nothing(tmp_path):
    result = run_teleop("run", "--graph", "delay_probe", "--link", "loaded", "--dry-run",
                        "--record", str(tmp_path / "bag"))  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "profile: loaded" in result.stdout
    assert "FASTDDS_BUILTIN_TRANSPORTS: UDPv4" in result.stdout
    assert not (tmp_path / "bag").exists()
