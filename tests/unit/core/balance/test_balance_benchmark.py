import ast
import re
import time
from pathlib import Path

from tablis_teleop.benchmarks import balance as bench
from tablis_teleop.core.balance.assist import BalanceConfig

BALANCE_DIR = Path(bench.__file__).resolve().parents[1] / "core" / "balance"


def test_benchmark_main_runs_and_writes_the_figure(tmp_path, capsys):
    figure = tmp_path / "fig3_4.png"
    wall_0, cpu_0 = time.perf_counter(), time.process_time()
    assert bench.main(["--seconds", "1", "--fig3-4", str(figure)]) == 0
    wall_s, cpu_s = time.perf_counter() - wall_0, time.process_time() - cpu_0
    out = capsys.readouterr().out
    print(out)
    assert figure.stat().st_size > 10_000
    # Cycles: 0.2 s standing, then random 0.5-4 s segments until at least 1 s, at 500 Hz.
    n = int(re.search(r"BalanceAssist.step, (\d+) cycles", out)[1])
    assert (0.2 + 1.0) * 500 - 1 <= n < (0.2 + 1.0 + 4.0) * 500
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
    # Per step the thread's CPU time is read outside the wall-clock reads: it cannot exceed
    # the wall time (but by the clock calls themselves), at every percentile.
    for cpu, wall in zip(ms["cpu"], ms["wall"], strict=True):
        assert cpu <= wall + 0.01, ms
    limited = int(re.search(r"cycles with COM limited (\d+)", out)[1])
    assert 0 < limited <= n
    # Fig 3.4: the guarantee (the extended DCM and the CCM stay inside the PSR by their margins,
    # up to the 4 printed decimals) ...
    dcm, ccm = (
        float(re.search(rf"min {name} margin (-?[\d.]+) m", out)[1]) for name in ("ext-DCM", "CCM")
    )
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
