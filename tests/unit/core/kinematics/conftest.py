"""Fixtures shared by the kinematics tests: the Talos model and its YAML description."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import yaml

from tablis_teleop.core.kinematics.robot_model import ROBOT_CONFIG_DIR, RobotModel, load_robot


@pytest.fixture(scope="module")
def talos() -> RobotModel:
    """One Talos model per test module (loading the URDF takes ~0.2 s)."""
    return load_robot("talos")


@pytest.fixture
def talos_yaml() -> dict[str, Any]:
    """A fresh, editable copy of config/robots/talos.yaml."""
    return yaml.safe_load((ROBOT_CONFIG_DIR / "talos.yaml").read_text())


@pytest.fixture
def write_robot_yaml(tmp_path: Path) -> Callable[[dict[str, Any]], Path]:
    """Writes a robot description to tmp_path/robot.yaml and returns its path."""

    def write(data: dict[str, Any]) -> Path:
        path = tmp_path / "robot.yaml"
        path.write_text(yaml.safe_dump(data))
        return path

    return write
