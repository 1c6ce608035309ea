import ast
from pathlib import Path

from tablis_teleop.benchmarks import balance as bench

BALANCE_DIR = Path(bench.__file__).resolve().parents[1] / "core" / "balance"


def test_benchmark_main_runs_and_writes_the_figure(tmp_path, capsys):
    figure = tmp_path / "fig3_4.png"
    assert bench.main(["--seconds", "1", "--fig3-4", str(figure)]) == 0
    out = capsys.readouterr().out
    assert "p99" in out and "Fig 3.4 written" in out
    assert figure.stat().st_size > 10_000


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
