"""Scenes of the slave world: a floor plus rigid objects built from boxes (``sim/scenes/*.yaml``).

A scene file::

    name: unknown_step
    description: free text
    parameters: {step_height_m: 0.07}     # numbers a value may name as "$step_height_m"
    floor: {friction: 1.0}
    robot_start: {position_m: [0, 0], yaw_rad: 0}
    objects:
      - name: step
        parts: [{size_m: [0.4, 1.2, $step_height_m]}]   # boxes in the object frame
        position_m: [0.45, 0.0, 0.0]
        on_floor: true          # lift the object so its lowest face rests on z = 0
        mass_kg: 0              # 0: static (part of the environment)

Each object is one rigid body whose collision and visual shapes are the
listed boxes (``size_m`` full extents, ``offset_m`` and ``rpy_rad`` in the
object frame). ``contact_stiffness_npm`` / ``contact_damping_nspm`` make its
contacts compliant (a soft block); 0 keeps Bullet's rigid contact.
Parameters are overridden by the caller (``load_scene(..., overrides)``,
node parameter ``scene_parameters: ["step_height_m=0.1"]``). Every problem
raises :class:`~tablis_teleop.core.errors.ConfigError` naming the file and key.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from tablis_teleop.core.config import config_from_mapping, param, require, safe_load_unique
from tablis_teleop.core.errors import ConfigError

SCENE_DIR = Path(__file__).resolve().parent / "scenes"


def _require_triple(cls: str, key: str, value: tuple[float, ...], positive: bool = False) -> None:
    require(len(value) == 3, cls, key, value, "expected 3 numbers")
    if positive:
        require(all(v > 0.0 for v in value), cls, key, value, "every extent must be > 0")


@dataclass(frozen=True)
class BoxPart:
    """One box of an object: full extents, centre offset and orientation in the object frame."""

    size_m: tuple[float, ...]
    offset_m: tuple[float, ...] = (0.0, 0.0, 0.0)
    rpy_rad: tuple[float, ...] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        _require_triple("BoxPart", "size_m", self.size_m, positive=True)
        _require_triple("BoxPart", "offset_m", self.offset_m)
        _require_triple("BoxPart", "rpy_rad", self.rpy_rad)

    def corners(self) -> np.ndarray:
        """(8, 3) corners in the object frame."""
        half = 0.5 * np.asarray(self.size_m)
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return signs * half @ _rpy_matrix(self.rpy_rad).T + np.asarray(self.offset_m)


def _rpy_matrix(rpy: tuple[float, ...]) -> np.ndarray:
    roll, pitch, yaw = rpy
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll),
        math.sin(roll),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(yaw),
        math.sin(yaw),
    )
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


@dataclass(frozen=True)
class SceneObject:
    """A rigid body made of boxes (see module docstring)."""

    name: str
    parts: tuple[BoxPart, ...]
    position_m: tuple[float, ...] = (0.0, 0.0, 0.0)
    yaw_rad: float = 0.0
    on_floor: bool = False
    mass_kg: float = param(0.0, "0: static", lo=0.0, hi=1000.0)
    friction: float = param(0.9, "lateral friction coefficient", lo=0.0, hi=10.0)
    contact_stiffness_npm: float = param(0.0, "0: rigid contact", lo=0.0)
    contact_damping_nspm: float = param(0.0, "with contact_stiffness_npm", lo=0.0)
    color_rgba: tuple[float, ...] = (0.6, 0.6, 0.6, 1.0)
    role: str = ""

    def __post_init__(self) -> None:
        require(bool(self.name), "SceneObject", "name", self.name, "must not be empty")
        require(len(self.parts) > 0, "SceneObject", "parts", self.parts, "needs at least one box")
        _require_triple("SceneObject", "position_m", self.position_m)
        require(
            len(self.color_rgba) == 4,
            "SceneObject",
            "color_rgba",
            self.color_rgba,
            "expected 4 numbers",
        )
        soft = self.contact_stiffness_npm > 0.0
        require(
            soft or self.contact_damping_nspm == 0.0,
            "SceneObject",
            "contact_damping_nspm",
            self.contact_damping_nspm,
            "needs contact_stiffness_npm > 0",
        )

    def base_position_m(self) -> np.ndarray:
        """World position of the object frame (``on_floor`` applied)."""
        position = np.asarray(self.position_m, dtype=float).copy()
        if self.on_floor:
            lowest = min(float(part.corners()[:, 2].min()) for part in self.parts)
            position[2] = -lowest
        return position


@dataclass(frozen=True)
class FloorConfig:
    """The infinite plane at z = 0."""

    friction: float = param(1.0, "lateral friction coefficient", lo=0.0, hi=10.0)
    restitution: float = param(0.0, "bounciness", lo=0.0, hi=1.0)


@dataclass(frozen=True)
class RobotStart:
    """Where the robot's initial posture is placed (soles' midpoint, on z = 0)."""

    position_m: tuple[float, ...] = (0.0, 0.0)
    yaw_rad: float = 0.0

    def __post_init__(self) -> None:
        require(
            len(self.position_m) == 2,
            "RobotStart",
            "position_m",
            self.position_m,
            "expected [x, y]",
        )


@dataclass(frozen=True)
class SceneConfig:
    """A validated scene file."""

    name: str
    description: str = ""
    parameters: Mapping[str, float] = field(default_factory=dict)
    floor: FloorConfig = FloorConfig()
    robot_start: RobotStart = RobotStart()
    objects: tuple[SceneObject, ...] = ()

    def __post_init__(self) -> None:
        names = [o.name for o in self.objects]
        for i, name in enumerate(names):
            require(names.index(name) == i, "SceneConfig", f"objects[{i}].name", name, "duplicate")

    def object(self, name: str) -> SceneObject:
        """The object called ``name``."""
        for obj in self.objects:
            if obj.name == name:
                return obj
        raise KeyError(f"scene {self.name!r} has no object {name!r}")


def available_scenes() -> list[str]:
    """Names of the scenes shipped in ``sim/scenes``."""
    return sorted(p.stem for p in SCENE_DIR.glob("*.yaml"))


def scene_path(name_or_path: str | Path) -> Path:
    """``sim/scenes/<name>.yaml`` for a bare name, else the path itself."""
    text = str(name_or_path)
    if text.endswith((".yaml", ".yml")) or "/" in text:
        return Path(text)
    return SCENE_DIR / f"{text}.yaml"


def parse_overrides(items: tuple[str, ...] | list[str], source: str) -> dict[str, float]:
    """``["name=value", ...]`` → ``{name: float(value)}``."""
    out: dict[str, float] = {}
    for i, item in enumerate(items):
        name, sep, raw = item.partition("=")
        try:
            value = float(raw)
        except ValueError:
            value = math.nan
        if not sep or not name.strip() or not math.isfinite(value):
            raise ConfigError(source, f"scene_parameters[{i}]", item, "expected NAME=NUMBER")
        out[name.strip()] = value
    return out


def _substitute(value: Any, parameters: Mapping[str, float], source: str, key: str) -> Any:
    if isinstance(value, str) and value.startswith("$"):
        name = value[1:]
        if name not in parameters:
            raise ConfigError(
                source, key, value, f"unknown scene parameter (known: {sorted(parameters)})"
            )
        return parameters[name]
    if isinstance(value, Mapping):
        return {
            k: _substitute(v, parameters, source, f"{key}.{k}" if key else str(k))
            for k, v in value.items()
        }
    if isinstance(value, list):
        return [_substitute(v, parameters, source, f"{key}[{i}]") for i, v in enumerate(value)]
    return value


def load_scene(
    name_or_path: str | Path, overrides: Mapping[str, float] | None = None
) -> SceneConfig:
    """Load, substitute and validate a scene file.

    Raises:
        ConfigError: missing file, bad YAML, unknown keys, bad values, an
            unknown ``$parameter`` or an override of a parameter the scene lacks.

    """
    path = scene_path(name_or_path)
    source = str(path)
    if not path.is_file():
        raise ConfigError(
            source,
            "<file>",
            str(name_or_path),
            f"no such scene (known: {', '.join(available_scenes())})",
        )
    try:
        data = safe_load_unique(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(source, "<file>", None, f"invalid YAML: {exc}") from None
    if not isinstance(data, Mapping):
        raise ConfigError(source, "<root>", data, "expected a mapping")
    raw_parameters = data.get("parameters") or {}
    if not isinstance(raw_parameters, Mapping):
        raise ConfigError(source, "parameters", raw_parameters, "expected a mapping")
    parameters: dict[str, float] = {}
    for name, value in raw_parameters.items():
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(source, f"parameters.{name}", value, "expected a number")
        parameters[str(name)] = float(value)
    for name, value in (overrides or {}).items():
        if name not in parameters:
            raise ConfigError(
                source,
                f"parameters.{name}",
                value,
                f"the scene has no such parameter (known: {sorted(parameters)})",
            )
        parameters[name] = float(value)
    body = {k: v for k, v in data.items() if k != "parameters"}
    body = _substitute(body, parameters, source, "")
    body["parameters"] = parameters
    return config_from_mapping(SceneConfig, body, source)
