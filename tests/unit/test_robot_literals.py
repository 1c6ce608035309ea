"""Nothing robot-specific is written outside the robot descriptions (issue: the humanoid is a parameter).

Every robot fact is derived from ``config/robots/NAME.yaml``. This test reads
the product's code (``src/``, ``sim/``, the Python of ``bringup_scripts/``)
and configuration (``config/`` but the descriptions) and fails on

* a robot's name as a string literal (only ``core/kinematics/robot_names.py``
  names the default one), and
* a robot's sole size: a number equal to a coordinate or a dimension of a
  described sole's bounding box, where it is given to something named
  ``*sole*`` (an assignment, a keyword, a dict or YAML key).

Tests themselves may name the robot they run on.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import yaml

from tablis_teleop.core.kinematics.robot_model import load_robot_config, sole_box_m
from tablis_teleop.core.kinematics.robot_names import ROBOT_CONFIG_DIR, described_robots

REPO = Path(__file__).resolve().parents[2]
NAMES_MODULE = REPO / "src" / "tablis_teleop" / "core" / "kinematics" / "robot_names.py"
#: Numbers that are a sole size of no robot here but equal one by chance:
#: BalanceConfig's defaults are JAXON's sole (the thesis' robot, not described
#: here; every run gives the assist its robot's sole), whose front edge 0.13 m
#: is Talos' sole width and whose inner edge 0.06 m is the G1's.
NOT_OURS = {
    ("src/tablis_teleop/core/balance/assist.py", "sole_x_max_m", 0.13),
    ("src/tablis_teleop/core/balance/assist.py", "sole_y_max_m", 0.06),
}


def _python_files() -> list[Path]:
    files = [*(REPO / "src").rglob("*.py"), *(REPO / "sim").rglob("*.py")]
    for path in (REPO / "bringup_scripts").iterdir():
        if path.is_file() and path.read_bytes()[:64].startswith(b"#!/usr/bin/env python"):
            files.append(path)
    return sorted(p for p in files if p != NAMES_MODULE)


def _sole_numbers() -> set[float]:
    """Each described sole's box edges and its length and width, as magnitudes."""
    out: set[float] = set()
    for name in described_robots():
        x0, x1, y0, y1 = sole_box_m(load_robot_config(ROBOT_CONFIG_DIR / f"{name}.yaml"))
        out |= {round(abs(v), 6) for v in (x0, x1, y0, y1, x1 - x0, y1 - y0)}
    return out - {0.0}


def _numbers(node: ast.AST) -> Iterator[tuple[int, float]]:
    for sub in ast.walk(node):
        if isinstance(sub, ast.Constant) and type(sub.value) in (int, float):
            yield sub.lineno, float(sub.value)


def _sole_valued(tree: ast.AST) -> Iterator[tuple[int, float, str]]:
    """(line, number, name) for numbers given to something whose name says sole."""
    for node in ast.walk(tree):
        pairs: list[tuple[str, ast.AST]] = []
        if isinstance(node, ast.Assign):
            pairs = [(ast.unparse(t), node.value) for t in node.targets]
        elif isinstance(node, ast.AnnAssign) and node.value is not None:
            pairs = [(ast.unparse(node.target), node.value)]
        elif isinstance(node, ast.keyword) and node.arg:
            pairs = [(node.arg, node.value)]
        elif isinstance(node, ast.Dict):
            pairs = [(k.value, v) for k, v in zip(node.keys, node.values, strict=True)
                     if isinstance(k, ast.Constant) and isinstance(k.value, str)]  # fmt: skip
        for name, value in pairs:
            if "sole" in name.lower():
                yield from ((line, v, name) for line, v in _numbers(value))


def _yaml_sole_values(data: object, key: str = "") -> Iterator[tuple[str, float]]:
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _yaml_sole_values(v, f"{key}.{k}" if key else str(k))
    elif isinstance(data, list):
        for v in data:
            yield from _yaml_sole_values(v, key)
    elif type(data) in (int, float) and "sole" in key.lower():
        yield key, float(data)


def test_the_scan_knows_every_robot_and_its_sole():
    robots = described_robots()
    assert {"talos", "g1"} <= set(robots)
    numbers = _sole_numbers()
    x0, x1, _, _ = sole_box_m(load_robot_config(ROBOT_CONFIG_DIR / "talos.yaml"))
    assert round(abs(x1), 6) in numbers and round(x1 - x0, 6) in numbers
    assert len(_python_files()) > 100


def test_no_robot_name_is_written_in_the_code():
    robots = set(described_robots())
    found = []
    for path in _python_files():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Constant) and node.value in robots:
                found.append(f"{path.relative_to(REPO)}:{node.lineno}: {node.value!r}")
    assert not found, "robot names outside config/robots/ and robot_names.py:\n" + "\n".join(found)


def test_no_sole_size_is_written_in_the_code():
    numbers = _sole_numbers()
    found = []
    for path in _python_files():
        for line, value, name in _sole_valued(ast.parse(path.read_text(encoding="utf-8"))):
            where = str(path.relative_to(REPO))
            if round(abs(value), 6) in numbers and (where, name, value) not in NOT_OURS:
                found.append(f"{path.relative_to(REPO)}:{line}: {name} = {value}")
    assert not found, "sole sizes outside config/robots/:\n" + "\n".join(found)


@pytest.mark.parametrize(
    "path",
    sorted(p for p in (REPO / "config").rglob("*.yaml") if ROBOT_CONFIG_DIR not in p.parents),
    ids=lambda p: str(p.relative_to(REPO / "config")),
)
def test_no_sole_size_is_written_in_the_configuration(path):
    numbers = _sole_numbers()
    found = [f"{key} = {value}"
             for key, value in _yaml_sole_values(yaml.safe_load(path.read_text(encoding="utf-8")))
             if round(abs(value), 6) in numbers]  # fmt: skip
    assert not found, f"{path}: sole sizes outside config/robots/: {found}"


def test_the_scan_fails_on_what_it_forbids():
    bad = ast.parse('SOLE_BACK_M = 0.105\ncall(sole_x_max_m=0.105)\nd = {"sole_y_min_m": -0.065}')
    hits = {(name, value) for _line, value, name in _sole_valued(bad)}
    # (a negative number is a minus sign and its magnitude: the magnitude is compared)
    assert hits == {("SOLE_BACK_M", 0.105), ("sole_x_max_m", 0.105), ("sole_y_min_m", 0.065)}
    assert np.isin([0.105, 0.065], sorted(_sole_numbers())).all()
    yaml_hits = list(_yaml_sole_values({"balance": {"sole_x_min_m": -0.105, "inset_m": 0.105}}))
    assert yaml_hits == [("balance.sole_x_min_m", -0.105)]
