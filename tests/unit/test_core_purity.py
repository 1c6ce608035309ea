"""core/ stays pure: no rclpy, no message packages, no clocks or logging."""

import ast
from pathlib import Path

import tablis_teleop.core

CORE = Path(tablis_teleop.core.__file__).parent
FORBIDDEN_MODULES = ("rclpy", "rosidl", "builtin_interfaces", "logging", "time", "datetime")


def _imports(path: Path):
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            yield node.module


def test_core_imports_no_ros_no_clock():
    offenders = []
    for path in sorted(CORE.rglob("*.py")):
        for module in _imports(path):
            top = module.split(".")[0]
            if top in FORBIDDEN_MODULES or top.endswith("_msgs") or top.endswith("_interfaces"):
                offenders.append(f"{path.relative_to(CORE)} imports {module}")
    assert not offenders, offenders


def test_scanner_catches_a_forbidden_import(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("from rclpy.node import Node\nimport geometry_msgs.msg\n")
    assert list(_imports(bad)) == ["rclpy.node", "geometry_msgs.msg"]
