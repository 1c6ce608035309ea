import ast
import re
import time
from pathlib import Path

import numpy as np

from tablis_teleop.benchmarks import balance as bench
from tablis_teleop.core.balance.assist import BalanceAssist, BalanceConfig

BALANCE_DIR = Path(bench.__file__).resolve().parents[1] / "core" / "balance"


def test_benchmark_main_runs_and_writes_the_figure(tmp_path, capsys, monkeypatch):
    # The runs main makes, kept (the same function, only recorded): what it prints is then
    # compared with them and with a replay of its stream.
    runs: list[bench.KinematicRun] = []
    run_kinematic = bench.run_kinematic

    def recorded(*args, **kwargs):
        runs.append(run_kinematic(*args, **kwargs))
        return runs[-1]

    monkeypatch.setattr(bench, "run_kinematic", recorded)
    figure = tmp_path / "fig3_4.png"
    wall_0, cpu_0 = time.perf_counter(), time.process_time()
    assert bench.main(["--seconds", "1", "--seed", "1", "--fig3-4", str(figure)]) == 0
    wall_s, cpu_s = time.perf_counter() - wall_0, time.process_time() - cpu_0
    out = capsys.readouterr().out
    print(out)
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and figure.stat().st_size > 10_000
    timing, fig = runs
    # Cycles: every sample of the seed's stream (0.2 s standing, then random 0.5-4 s segments
    # until at least 1 s, at 500 Hz), one step each; the first step initialises.
    samples = list(bench.stream(bench.random_segments(np.random.default_rng(1), 1.0)))
    n = int(re.search(r"BalanceAssist.step, (\d+) cycles", out)[1])
    assert n == len(samples) - 1 == len(timing.step_times_s) - 1 == len(timing.step_cpu_times_s) - 1
    assert (0.2 + 1.0) * 500 <= len(samples) < (0.2 + 1.0 + 4.0) * 500
    # Step times (ms) by clock: p50 <= p99 <= max, and what the run's own clocks allow.
    ms = {
        m[1].strip(): [float(m[2]), float(m[3]), float(m[4])]
        for m in re.finditer(r"(wall|cpu ) p50 ([\d.]+) ms  p99 ([\d.]+) ms  max ([\d.]+) ms", out)
    }
    assert set(ms) == {"wall", "cpu"}, out
    for clock, elapsed_s in (("wall", wall_s), ("cpu", cpu_s)):
        p50, p99, worst = ms[clock]
        assert 0.001 <= p50 <= p99 <= worst, (clock, ms[clock])  # a step does work: >= 1 us
        # Half of the cycles took p50 or longer: together no longer than the whole call took.
        assert 0.5 * n * p50 * 1e-3 <= elapsed_s, (clock, p50, n, elapsed_s)
        assert worst * 1e-3 <= elapsed_s
    # The COM-limited count is the assist's: the same stream replayed through a fresh assist
    # flags as many cycles (per-cycle states, not the counter main printed), some but not all.
    limited = int(re.search(r"cycles with COM limited (\d+)", out)[1])
    replay = run_kinematic(BalanceAssist(BalanceConfig()), samples)
    assert limited == sum(state.com_limited for state in replay.states)
    assert 0 < limited < n
    # Fig 3.4: the whole scenario ran, every output finite, and the printed margins are the
    # smallest ones of its states ...
    assert len(fig.states) == len(fig.outputs) == len(bench.fig3_4_samples())
    assert all(np.isfinite(o.com.position_m).all() for o in fig.outputs)
    dcm, ccm = (
        float(re.search(rf"min {name} margin (-?[\d.]+) m", out)[1]) for name in ("ext-DCM", "CCM")
    )
    assert dcm == float(f"{min(s.dcm_margin_m for s in fig.states):.4f}")
    assert ccm == float(f"{min(s.ccm_margin_m for s in fig.states):.4f}")
    # ... which keep the guarantee (the extended DCM and the CCM stay inside the PSR by their
    # margins, up to the 4 printed decimals) ...
    config = BalanceConfig()
    assert dcm >= config.dcm_margin_m - 5e-5 and ccm >= config.ccm_margin_m - 5e-5
    # ... and the spiral's outer turns leave the PSR, so the limit works: both come closer to
    # the PSR's edge than the COM's own margin.
    assert dcm < config.com_margin_m and ccm < config.com_margin_m


def test_balance_core_is_pure():
    """No ROS, no messages, no clocks, no logging in core/balance."""
    banned_modules = {"rclpy", "time", "logging", "datetime"}
    for path in BALANCE_DIR.glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            else:
                continue
            for name in names:
                root = name.split(".")[0]
                assert root not in banned_modules and not root.endswith("_msgs"), (path.name, name)
