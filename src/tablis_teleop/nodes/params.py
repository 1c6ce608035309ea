"""Turn a config dataclass schema into ROS parameters, and back.

``declare_params(node, ConfigClass)`` declares one ROS parameter per field
(nested dataclasses become ``outer.inner``), with a ``ParameterDescriptor``
carrying the field's description and range (see
:func:`tablis_teleop.core.config.param`), reads the values given at start-up
(``--params-file`` from the orchestrator), and returns a
:class:`ParamBinding` whose ``config`` is the validated frozen dataclass.
A bad start-up value raises ``ConfigError`` naming the node and key; a bad
live update (``set_parameters``) is refused with the reason.
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Callable
from typing import Any, Generic, TypeVar

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from tablis_teleop.core.config import config_from_mapping
from tablis_teleop.core.errors import ConfigError

C = TypeVar("C")

_SCALAR_TYPES = {
    bool: ParameterType.PARAMETER_BOOL,
    int: ParameterType.PARAMETER_INTEGER,
    float: ParameterType.PARAMETER_DOUBLE,
    str: ParameterType.PARAMETER_STRING,
}
_ARRAY_TYPES = {
    bool: ParameterType.PARAMETER_BOOL_ARRAY,
    int: ParameterType.PARAMETER_INTEGER_ARRAY,
    float: ParameterType.PARAMETER_DOUBLE_ARRAY,
    str: ParameterType.PARAMETER_STRING_ARRAY,
}


@dataclasses.dataclass(frozen=True)
class _Leaf:
    name: str  # dotted ROS parameter name
    path: tuple[str, ...]  # field path into the nested dataclasses
    field: dataclasses.Field
    annotation: Any
    default: Any


def _leaves(cls: type, prefix: tuple[str, ...] = ()) -> list[_Leaf]:
    hints = typing.get_type_hints(cls)
    defaults = cls()
    out = []
    for f in dataclasses.fields(cls):
        ann = hints[f.name]
        if dataclasses.is_dataclass(ann):
            out.extend(_leaves(ann, (*prefix, f.name)))
        else:
            value = getattr(defaults, f.name)
            out.append(_Leaf(".".join((*prefix, f.name)), (*prefix, f.name), f, ann, value))
    return out


def _ros_type(leaf: _Leaf) -> int:
    ann = leaf.annotation
    if typing.get_origin(ann) is tuple:
        return _ARRAY_TYPES[typing.get_args(ann)[0]]
    return _SCALAR_TYPES[ann]


def _descriptor(leaf: _Leaf) -> ParameterDescriptor:
    meta = leaf.field.metadata
    desc = ParameterDescriptor(
        name=leaf.name, type=_ros_type(leaf), description=meta.get("description", "")
    )
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is not None and hi is not None and typing.get_origin(leaf.annotation) is not tuple:
        if leaf.annotation is float:
            desc.floating_point_range = [
                FloatingPointRange(from_value=float(lo), to_value=float(hi))
            ]
        elif leaf.annotation is int:
            desc.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
    if meta.get("choices"):
        desc.additional_constraints = f"one of {list(meta['choices'])}"
    return desc


def _ros_value(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def _nest(flat: dict[tuple[str, ...], Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for path, value in flat.items():
        node = out
        for key in path[:-1]:
            node = node.setdefault(key, {})
        node[path[-1]] = value
    return out


class ParamBinding(Generic[C]):
    """The live, validated configuration of a node; see module docstring."""

    def __init__(self, node: Node, cls: type[C]) -> None:
        self._node = node
        self._cls = cls
        self._leaves = {leaf.name: leaf for leaf in _leaves(cls)}
        self._listeners: list[Callable[[C], None]] = []
        values: dict[tuple[str, ...], Any] = {}
        for leaf in self._leaves.values():
            descriptor = _descriptor(leaf)
            # An empty list has no element type; declare by type instead.
            initial = (Parameter.Type(descriptor.type) if leaf.default == ()
                       else _ros_value(leaf.default))  # fmt: skip
            try:
                param = node.declare_parameter(leaf.name, initial, descriptor)
            except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
                given = node._parameter_overrides.get(leaf.name)
                value = given.value if given is not None else None
                raise ConfigError(f"node {node.get_name()} parameters", leaf.name, value,
                                  str(exc).splitlines()[0]) from exc  # fmt: skip
            values[leaf.path] = leaf.default if param.value is None else param.value
        self._values = values
        self.config: C = self._build(values, f"node {node.get_name()} parameters")
        node.add_on_set_parameters_callback(self._on_set)

    def _build(self, values: dict[tuple[str, ...], Any], source: str) -> C:
        return config_from_mapping(self._cls, _nest(values), source)

    def on_change(self, listener: Callable[[C], None]) -> None:
        """Call ``listener(new_config)`` after each accepted live update."""
        self._listeners.append(listener)

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        candidate = dict(self._values)
        for p in params:
            leaf = self._leaves.get(p.name)
            if leaf is None:
                continue  # not ours (e.g. use_sim_time)
            candidate[leaf.path] = p.value
        try:
            config = self._build(candidate, f"node {self._node.get_name()} set_parameters")
        except ConfigError as exc:
            return SetParametersResult(
                successful=False, reason=f"{exc.key}={exc.value!r}: {exc.reason}"
            )
        self._values = candidate
        self.config = config
        for listener in self._listeners:
            listener(config)
        return SetParametersResult(successful=True)


def declare_params(node: Node, cls: type[C]) -> ParamBinding[C]:
    """Declare ``cls``'s fields as parameters of ``node`` and return the binding."""
    return ParamBinding(node, cls)
