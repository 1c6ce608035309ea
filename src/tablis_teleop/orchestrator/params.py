"""Parameter layering for node processes, validated before anything starts.

Layers, lowest first (a later layer overrides an earlier one key by key):

1. the node's code defaults (its config dataclass, module attribute ``CONFIG``);
2. the graph node's ``params_files`` (``config/params/*.yaml``), in order;
3. the graph node's inline ``params``;
4. the robot: what its description ``config/robots/<robot>.yaml`` gives the node
   (:func:`robot_values`), then its tuned values ``config/params/robots/<robot>.yaml``
   if it has any;
5. the scenario: ``config/scenarios/<scenario>.yaml``, its ``params`` section;
6. the run: what the orchestrator derives from the run's options (the link's
   time mode, profile and seed: :func:`tablis_teleop.orchestrator.run.link_values`);
7. the command line: ``--set node.key=value``.

Layers 2, 4 and 5 use the ROS form ``{<key>: {ros__parameters: {...}}}`` where
``<key>`` is ``/**`` (every node), the node's module name (every node of that
type, e.g. ``delay_prober``) or the node's own name, applied in that order.
Each layer is checked on its own against the node's config class, so an
unknown key or a bad value is reported with the file it came from; then the
merged result is validated as a whole.
"""

from __future__ import annotations

import dataclasses
import importlib
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from tablis_teleop.core.config import config_from_mapping
from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.kinematics.robot_model import load_robot_config, sole_box_m
from tablis_teleop.core.kinematics.robot_names import ROBOT_CONFIG_DIR, described_robots
from tablis_teleop.orchestrator.graph import CONFIG_DIR, Graph, NodeSpec, load_yaml

ROBOT_LAYER_DIR = CONFIG_DIR / "params" / "robots"
ROBOT_DESCRIPTION_DIR = ROBOT_CONFIG_DIR
_SOLE_KEYS = ("sole_x_min_m", "sole_x_max_m", "sole_y_min_m", "sole_y_max_m")


def robot_layer_path(robot: str, source: str = "command line") -> Path | None:
    """The robot's tuned parameters ``config/params/robots/<robot>.yaml``, None if it has none.

    A robot must have a description ``config/robots/<robot>.yaml`` (everything
    the nodes take from it is derived: :func:`robot_values`); an unknown name
    is a ConfigError listing the robots there are.
    """
    if (
        Path(robot).name != robot
        or robot.startswith(".")
        or not (ROBOT_DESCRIPTION_DIR / f"{robot}.yaml").is_file()
    ):
        described = ", ".join(described_robots())
        key = "--robot" if source == "command line" else "robot"
        reason = f"no robot description {robot}.yaml in config/robots/ (robots: {described})"
        raise ConfigError(source, key, robot, reason)
    path = ROBOT_LAYER_DIR / f"{robot}.yaml"
    return path if path.is_file() else None


def robot_values(robot: str, cls: type | None) -> dict[str, Any]:
    """What a node's config takes from the robot's description (flat keys).

    ``robot`` for every config with that field (the sim, the IK, the
    stabilizer, the tracker, ...); the balance assist's sole rectangle
    (``balance.sole_*``: the bounding box of the right sole's polygon, sole
    frame), so a sole size is written only in ``config/robots/``.
    """
    if cls is None or not dataclasses.is_dataclass(cls):
        return {}
    fields = typing.get_type_hints(cls)
    out: dict[str, Any] = {}
    if "robot" in fields:
        out["robot"] = robot
    balance_type = fields.get("balance")
    if isinstance(balance_type, type) and dataclasses.is_dataclass(balance_type):
        names = {f.name for f in dataclasses.fields(balance_type)}
        if set(_SOLE_KEYS) <= names:
            values = sole_box_m(load_robot_config(ROBOT_DESCRIPTION_DIR / f"{robot}.yaml"))
            out |= {f"balance.{k}": v for k, v in zip(_SOLE_KEYS, values, strict=True)}
    return out


@dataclass(frozen=True)
class Layer:
    """One source of parameter values for one node (flat dotted keys)."""

    source: str
    values: Mapping[str, Any]


def robot_layer(robot: str, node: NodeSpec, path: Path | None = None) -> Layer:
    """The robot's layer for ``node``: :func:`robot_values`, then its tuned values.

    One layer, not two: the derived values may be valid only with the tuned
    ones (the G1's sole rectangle with its insets), and each layer is checked
    on its own. ``path``: the tuned file (default: :func:`robot_layer_path`).
    """
    path = robot_layer_path(robot) if path is None else path
    values = robot_values(robot, config_class(node))
    source = f"config/robots/{robot}.yaml (derived)"
    if path is not None:
        values |= ros_params_section(path, load_yaml(path), node)
        source = f"{path} + {source}"
    return Layer(source, values)


def flatten(mapping: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": 1}}`` -> ``{"a.b": 1}`` (ROS' own rule for nested parameters)."""
    out: dict[str, Any] = {}
    for key, value in mapping.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten(value, name + "."))
        else:
            out[name] = value
    return out


def nest(flat: Mapping[str, Any]) -> dict[str, Any]:
    """Inverse of :func:`flatten`; lists become tuples as config dataclasses expect."""
    out: dict[str, Any] = {}
    for key, value in flat.items():
        node = out
        *parents, leaf = key.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = tuple(value) if isinstance(value, list) else value
    return out


def ros_params_section(path: Path, data: Any, node: NodeSpec, key_prefix: str = "") -> dict:
    """The flat parameters for ``node`` in a ROS-form params mapping."""
    if data is None:
        return {}
    if not isinstance(data, Mapping):
        raise ConfigError(
            str(path), key_prefix or "<root>", data, "expected a mapping of node names"
        )
    out: dict[str, Any] = {}
    # Most general first: any node, then the node type (module name), then this node.
    module_name = node.executable.rsplit(".", 1)[-1]
    for node_key in ("/**", module_name, node.name, node.fqn.lstrip("/"), node.fqn):
        if node_key not in data:
            continue
        section = data[node_key]
        where = f"{key_prefix}{node_key}"
        if not isinstance(section, Mapping) or set(section) != {"ros__parameters"}:
            raise ConfigError(str(path), where, section, "expected {ros__parameters: {...}}")
        values = section["ros__parameters"] or {}
        if not isinstance(values, Mapping):
            raise ConfigError(str(path), f"{where}.ros__parameters", values, "expected a mapping")
        out.update(flatten(values))
    return out


def config_class(node: NodeSpec) -> type | None:
    """The node module's ``CONFIG`` dataclass, or None if it declares none."""
    module = importlib.import_module(node.executable)
    return getattr(module, "CONFIG", None)


def _check_layer(cls: type, layer: Layer, node: NodeSpec) -> None:
    # Keys that every rclpy node accepts but that are not part of the schema.
    values = {k: v for k, v in layer.values.items() if k != "use_sim_time"}
    try:
        config_from_mapping(cls, nest(values), layer.source)
    except ConfigError as exc:
        raise ConfigError(layer.source, f"{node.name}.{exc.key}", exc.value, exc.reason) from None


def _preflight(cls: type, merged: Mapping[str, Any], node: NodeSpec) -> None:
    """Run the node module's ``preflight(config)`` hook, if it has one.

    A hook checks what the node would otherwise only find after start (a
    replay file that does not parse, say), so the run stops with the file,
    line and reason before any node of the graph has started.
    """
    hook = getattr(importlib.import_module(node.executable), "preflight", None)
    if hook is not None:
        values = {k: v for k, v in merged.items() if k != "use_sim_time"}
        hook(config_from_mapping(cls, nest(values), "merged parameters of " + node.name))


def parse_set(arg: str) -> tuple[str, str, Any]:
    """``node.key=value`` (value parsed as YAML) -> (node, key, value)."""
    target, sep, raw = arg.partition("=")
    node, dot, key = target.partition(".")
    if not sep or not dot or not node or not key:
        raise ConfigError("command line", "--set", arg, "expected NODE.KEY=VALUE")
    try:
        value = yaml.safe_load(raw)
    except yaml.YAMLError:
        value = raw
    return node, key, value


def resolve_layers(
    graph: Graph,
    node: NodeSpec,
    robot: str | None = None,
    scenario: str | None = None,
    sets: tuple[str, ...] = (),
    run_values: Mapping[str, Any] | None = None,
) -> list[Layer]:
    """All parameter layers of ``node`` (see module docstring), lowest first."""
    layers = [Layer(str(p), ros_params_section(p, load_yaml(p), node)) for p in node.params_files]
    layers.append(Layer(f"{graph.path}: nodes[{node.name}].params", flatten(node.params)))
    if robot:
        path = robot_layer_path(robot, "command line" if robot != graph.robot else str(graph.path))
        layers.append(robot_layer(robot, node, path))
    if scenario:
        path = CONFIG_DIR / "scenarios" / f"{scenario}.yaml"
        data = load_yaml(path)
        if not isinstance(data, Mapping):
            raise ConfigError(str(path), "<root>", data, "expected a mapping")
        layers.append(
            Layer(str(path), ros_params_section(path, data.get("params"), node, "params."))
        )
    if run_values:
        layers.append(Layer("run options (link)", dict(run_values)))
    cli = {}
    for arg in sets:
        target, key, value = parse_set(arg)
        if target == node.name:
            cli[key] = value
    layers.append(Layer("command line --set", cli))
    return layers


def resolve_params(
    graph: Graph,
    node: NodeSpec,
    robot: str | None = None,
    scenario: str | None = None,
    sets: tuple[str, ...] = (),
    run_values: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Merged, validated flat parameters of ``node``; raises ConfigError naming the source."""
    layers = resolve_layers(graph, node, robot, scenario, sets, run_values)
    cls = config_class(node)
    merged: dict[str, Any] = {}
    for layer in layers:
        if cls is not None:
            _check_layer(cls, layer, node)
        merged.update(layer.values)
    if cls is not None:
        _check_layer(cls, Layer("merged parameters of " + node.name, merged), node)
        _preflight(cls, merged, node)
    if graph.clock == "lockstep":
        merged["use_sim_time"] = True
    return merged


def check_sets_target_nodes(
    graph: Graph, sets: tuple[str, ...], extra_nodes: Sequence[NodeSpec] = ()
) -> None:
    """Every ``--set`` must name a node of the graph (or one the run adds, ``extra_nodes``)."""
    names = {n.name for n in (*graph.nodes, *extra_nodes)}
    for arg in sets:
        target, _, _ = parse_set(arg)
        if target not in names:
            raise ConfigError("command line", "--set", arg,
                              f"unknown node {target!r} (nodes: {', '.join(sorted(names))})"
            )  # fmt: skip


def write_params_file(path: Path, params: Mapping[str, Any]) -> None:
    """Write a ROS params file applying ``params`` to whatever node reads it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        yaml.safe_dump({"/**": {"ros__parameters": nest_for_yaml(params)}}, sort_keys=True)
    )


def nest_for_yaml(flat: Mapping[str, Any]) -> dict[str, Any]:
    """Like :func:`nest` but with lists (YAML has no tuples)."""
    out: dict[str, Any] = {}
    for key, value in flat.items():
        node = out
        *parents, leaf = key.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = list(value) if isinstance(value, tuple) else value
    return out
