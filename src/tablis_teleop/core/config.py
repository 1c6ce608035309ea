"""Frozen configuration dataclasses and their construction from plain mappings.

Every core algorithm takes one frozen dataclass as its configuration. Fields
carry SI units in their names (``cutoff_hz``, ``margin_m``) and thesis defaults.
Validation lives in the dataclass' ``__post_init__`` and raises
:class:`~tablis_teleop.core.errors.ConfigError` naming the offending key.

``config_from_mapping`` builds such a dataclass from a YAML-like mapping,
rejecting unknown keys and values of the wrong type, so a typo in a YAML file
fails at start-up with the file and key named instead of being ignored.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from typing import Any, TypeVar

import yaml

from tablis_teleop.core.errors import ConfigError

C = TypeVar("C")

_NO_DEFAULT = object()


def param(
    default: Any = _NO_DEFAULT,
    description: str = "",
    *,
    lo: float | None = None,
    hi: float | None = None,
    choices: tuple[Any, ...] | None = None,
) -> Any:
    """A dataclass field with a parameter schema: description, range, choices.

    ``config_from_mapping`` enforces the range (inclusive) and the choices; the
    node adapter turns the same schema into a ROS ``ParameterDescriptor``.
    Mutable defaults (lists) are not allowed: use tuples.
    """
    metadata = {"description": description, "lo": lo, "hi": hi, "choices": choices}
    if default is _NO_DEFAULT:
        return dataclasses.field(metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def check_schema(value: Any, field: dataclasses.Field, source: str, key: str) -> None:
    """Raise ConfigError if ``value`` violates the range/choices in ``field.metadata``."""
    meta = field.metadata
    lo, hi, choices = meta.get("lo"), meta.get("hi"), meta.get("choices")
    values = value if isinstance(value, tuple) else (value,)
    for v in values:
        if isinstance(v, int | float) and not isinstance(v, bool):
            if lo is not None and v < lo:
                raise ConfigError(source, key, value, f"below the minimum {lo}")
            if hi is not None and v > hi:
                raise ConfigError(source, key, value, f"above the maximum {hi}")
    if choices is not None and value not in choices:
        raise ConfigError(source, key, value, f"not one of {list(choices)}")


def _coerce(value: Any, annotation: Any, source: str, key: str) -> Any:
    """Convert ``value`` to ``annotation`` where that is lossless, else raise."""
    origin = typing.get_origin(annotation)
    if annotation is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(annotation)
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _coerce(value, arg, source, key)
            except ConfigError as exc:
                errors.append(exc.reason)
        raise ConfigError(source, key, value, "; ".join(errors))
    if origin is tuple:
        args = typing.get_args(annotation)
        if not isinstance(value, list | tuple):
            raise ConfigError(source, key, value, "expected a list")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, args[0], source, f"{key}[{i}]") for i, v in enumerate(value))
        if len(args) != len(value):
            raise ConfigError(source, key, value, f"expected {len(args)} items")
        return tuple(
            _coerce(v, a, source, f"{key}[{i}]")
            for i, (v, a) in enumerate(zip(value, args, strict=True))
        )
    if dataclasses.is_dataclass(annotation) and isinstance(annotation, type):
        if isinstance(value, annotation):
            return value
        if not isinstance(value, Mapping):
            raise ConfigError(source, key, value, "expected a mapping")
        return config_from_mapping(annotation, value, source, prefix=f"{key}.")
    if annotation is bool:
        if isinstance(value, bool):
            return value
        raise ConfigError(source, key, value, "expected true or false")
    if annotation is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise ConfigError(source, key, value, "expected an integer")
    if annotation is float:
        if isinstance(value, int | float) and not isinstance(value, bool):
            if not math.isfinite(float(value)):
                raise ConfigError(source, key, value, "expected a finite number")
            return float(value)
        raise ConfigError(source, key, value, "expected a number")
    if annotation is str:
        if isinstance(value, str):
            return value
        raise ConfigError(source, key, value, "expected a string")
    return value


def config_from_mapping(
    cls: type[C], mapping: Mapping[str, Any], source: str, prefix: str = ""
) -> C:
    """Build the frozen dataclass ``cls`` from ``mapping``.

    Args:
        cls: a dataclass type whose fields all have defaults or appear in ``mapping``.
        mapping: plain values (as loaded from YAML).
        source: where the mapping came from (file path), used in error messages.
        prefix: key prefix for nested dataclasses in error messages.

    Raises:
        ConfigError: on an unknown key, a missing required key, a value of the
            wrong type, or whatever the dataclass' own validation rejects.

    """
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(mapping) - set(fields))
    if unknown:
        raise ConfigError(
            source,
            prefix + unknown[0],
            mapping[unknown[0]],
            f"unknown key (known: {sorted(fields)})",
        )
    kwargs = {}
    for name, field in fields.items():
        if name in mapping:
            kwargs[name] = _coerce(mapping[name], hints[name], source, prefix + name)
            check_schema(kwargs[name], field, source, prefix + name)
        elif field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING:
            raise ConfigError(source, prefix + name, None, "required key is missing")
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        if exc.source == source:
            raise
        raise ConfigError(source, prefix + exc.key, exc.value, exc.reason) from exc


def require(condition: bool, cls_name: str, key: str, value: object, reason: str) -> None:
    """Raise ``ConfigError(cls_name, key, value, reason)`` unless ``condition`` holds.

    Meant for ``__post_init__`` validation of config dataclasses.
    """
    if not condition:
        raise ConfigError(cls_name, key, value, reason)


class DuplicateKeyError(yaml.YAMLError):
    """A key given twice in one YAML mapping (plain YAML keeps the last one, silently)."""

    def __init__(self, key: object, line: int) -> None:
        super().__init__(f"key {key!r} given twice in one mapping (again on line {line})")
        self.key, self.line = key, line


class _UniqueKeyLoader(yaml.SafeLoader):
    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        seen: set[object] = set()
        for key_node, _value in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise DuplicateKeyError(key, key_node.start_mark.line + 1)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def safe_load_unique(text: str) -> Any:
    """``yaml.safe_load`` that raises :class:`DuplicateKeyError` on a key given twice."""
    return yaml.load(text, Loader=_UniqueKeyLoader)
