"""Fast CDR for the graph's messages: light message objects, bytes in and out.

rclpy turns every received message into Python objects through a generic C
path that builds each nested message with all its defaults first (a
SlaveSensors builds ~70 Vector3s to keep 12), and every ``to_msg`` pays the
same when it constructs the message. Measured on this project's messages,
that conversion was most of a node's CPU per message: SlaveSensors to_msg
~400 µs, deserialize ~500 µs, against a stage's ~200 µs of control.

This module compiles, for each message type, a CDR (XCDR1, little endian, as
ROS 2 Jazzy sends) encoder and decoder from the type's own rosidl field list
(``_fields_and_field_types``), working on *light* messages: classes with the
same field names, nested types and constants as the rclpy ones, but plain
slots (primitive sequences are numpy arrays). A node keeps rclpy's DDS:

* ``subscribe(node, MsgType, topic, callback, qos)``: a raw subscription whose
  callback gets the light message (same attributes as the rclpy one);
* ``Publisher.publish(msg)``: encodes a light (or rclpy) message and publishes
  the bytes (rclpy's ``publish_raw``);
* ``to_msg(data)`` / ``from_msg(msg)``: the mappings of
  :mod:`tablis_teleop.conversions`, run on light messages. They are the
  *same* functions: each is re-bound to a namespace in which the rclpy
  message classes are replaced by their light twins, so the mapping between
  core types and messages is written once.

Any subscriber (rclpy, ``ros2 topic echo``, the recorder) reads the bytes as
the usual message: tests/unit/test_wire.py checks every project message
against rclpy's own serializer in both directions.
"""

from __future__ import annotations

import importlib
import re
import struct
import types
from collections.abc import Callable
from typing import Any

import numpy as np

ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR, little endian

# rosidl primitive -> (struct code, size, numpy dtype)
_PRIMITIVES = {
    "boolean": ("?", 1, "?"), "octet": ("B", 1, "u1"), "uint8": ("B", 1, "u1"),
    "int8": ("b", 1, "i1"), "char": ("B", 1, "u1"), "uint16": ("H", 2, "<u2"),
    "int16": ("h", 2, "<i2"), "uint32": ("I", 4, "<u4"), "int32": ("i", 4, "<i4"),
    "uint64": ("Q", 8, "<u8"), "int64": ("q", 8, "<i8"), "float": ("f", 4, "<f4"),
    "double": ("d", 8, "<f8"),
}  # fmt: skip
_SEQUENCE = re.compile(r"^sequence<([^,>]+)(?:,\s*\d+)?>$")
_ARRAY = re.compile(r"^(.+)\[(\d+)\]$")
_BOUNDED_STRING = re.compile(r"^string<=\d+$")


def type_name(msg_type: type) -> str:
    """``pkg/msg/Name`` of an rclpy message class."""
    return f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"


def message_class(ros_type: str) -> type:
    """The rclpy class of ``pkg/Name`` or ``pkg/msg/Name``."""
    pkg, name = ros_type.split("/")[0], ros_type.split("/")[-1]
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


class LightMessage:
    """Base of the light message classes (see module docstring)."""

    __slots__ = ()
    _fields: tuple[str, ...] = ()
    _defaults: tuple[Callable[[], Any], ...] = ()
    _ros_type = ""

    # __init__(*, field=...) is generated per class (_generate_init); an unknown
    # field name is a TypeError, as with the rclpy classes.

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return all(_equal(getattr(self, f), getattr(other, f)) for f in self._fields)

    __hash__ = None  # mutable, like the rclpy messages

    def __repr__(self) -> str:
        inner = ", ".join(f"{f}={getattr(self, f)!r}" for f in self._fields)
        return f"{self._ros_type}({inner})"


def _equal(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(np.asarray(a), np.asarray(b))
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    return a == b


class _Codec:
    """Light class, encoder and decoder of one message type."""

    def __init__(self, light: type, encode: Callable, decode: Callable) -> None:
        self.light = light
        self.encode_into = encode  # (msg, bytearray) -> None, payload offsets from byte 4
        self.decode_from = decode  # (buffer, offset) -> (light message, offset)


_CODECS: dict[str, _Codec] = {}


def codec(ros_type: str) -> _Codec:
    """The compiled codec of ``pkg/msg/Name`` (or ``pkg/Name``), built once."""
    found = _CODECS.get(ros_type)
    if found is None:
        key = f"{ros_type.split('/')[0]}/msg/{ros_type.split('/')[-1]}"
        if key not in _CODECS:
            _CODECS[key] = _compile(key)
        found = _CODECS[ros_type] = _CODECS[key]
    return found


def _element(spec: str) -> tuple[str, str | None, int | None]:
    """``(kind, element, length)``: kind in prim/string/msg/seq/array."""
    if m := _SEQUENCE.match(spec):
        return "seq", m.group(1), None
    if m := _ARRAY.match(spec):
        return "array", m.group(1), int(m.group(2))
    if spec == "string" or _BOUNDED_STRING.match(spec):
        return "string", None, None
    if spec in _PRIMITIVES:
        return "prim", spec, None
    if "/" in spec:
        return "msg", spec, None
    raise TypeError(f"wire: unsupported field type {spec!r}")


def _default_factory(spec: str, rclpy_default: Any) -> Callable[[], Any]:
    """Factory of the field's default (``rclpy_default``: the rclpy class's, e.g. w = 1)."""
    kind, elem, length = _element(spec)
    if kind in ("prim", "string"):
        return lambda: rclpy_default
    if kind == "msg":
        return lambda: codec(elem).light()
    if kind == "seq":
        if elem in _PRIMITIVES and elem != "boolean":
            dtype = _PRIMITIVES[elem][2]
            return lambda: np.empty(0, dtype=dtype)
        return list
    if elem in _PRIMITIVES:
        values = np.array(rclpy_default, dtype=_PRIMITIVES[elem][2])
        return values.copy
    if elem == "string" or _BOUNDED_STRING.match(elem):
        return lambda: list(rclpy_default)
    return lambda: [codec(elem).light() for _ in range(length)]


def _compile(ros_type: str) -> _Codec:
    rclpy_class = message_class(ros_type)
    spec = dict(rclpy_class._fields_and_field_types)
    fields = tuple(spec)
    meta = type(rclpy_class)
    constants = getattr(meta, f"_{meta.__name__}__constants", {})
    proto = rclpy_class()
    defaults = tuple(_default_factory(s, getattr(proto, f)) for f, s in spec.items())
    light = type(rclpy_class.__name__, (LightMessage,), {
        "__slots__": fields, "_fields": fields, "_ros_type": ros_type, "_defaults": defaults,
        "__init__": _generate_init(ros_type, fields, defaults), **constants,
    })  # fmt: skip
    for s in spec.values():  # nested types first: their functions are bound below
        kind, elem, _ = _element(s)
        if kind == "msg" or (kind in ("seq", "array") and "/" in elem):
            codec(elem)
    enc, dec = _generate(ros_type, spec, light)
    return _Codec(light, enc, dec)


def _generate_init(ros_type: str, fields: tuple[str, ...], defaults: tuple) -> Callable:
    """``__init__(self, *, field=<default>, ...)``: a default is made only when not given."""
    env: dict[str, Any] = {"UNSET": _UNSET}
    lines = [f"def __init__(self, *, {', '.join(f'{f}=UNSET' for f in fields)}):"]
    for k, f in enumerate(fields):
        env[f"d{k}"] = defaults[k]
        lines.append(f"    self.{f} = d{k}() if {f} is UNSET else {f}")
    if not fields:
        lines.append("    pass")
    exec(compile("\n".join(lines), f"<wire init {ros_type}>", "exec"), env)
    return env["__init__"]


_UNSET = object()


def _generate(ros_type: str, spec: dict[str, str], light: type) -> tuple[Callable, Callable]:
    """Python source of the encoder and decoder, compiled (as dataclasses does)."""
    env: dict[str, Any] = {"pack": struct.pack, "unpack": struct.unpack_from, "np": np,
                           "new": object.__new__, "cls": light, "PAD": _PAD}  # fmt: skip
    enc = ["def encode(m, out):"]
    dec = ["def decode(b, o):", "    m = new(cls)"]
    items = list(spec.items())
    i = 0
    while i < len(items):
        name, s = items[i]
        kind, elem, length = _element(s)
        if kind == "prim":  # a run of the same primitive: one pack/unpack
            run = [name]
            while i + 1 < len(items) and items[i + 1][1] == s:
                i += 1
                run.append(items[i][0])
            code, size, _ = _PRIMITIVES[elem]
            fmt = f"<{len(run)}{code}"
            values = ", ".join(f"m.{f}" for f in run)
            if size > 1:
                enc.append(f"    out += PAD[(4 - len(out)) & {size - 1}]")  # payload starts at 4
                dec.append(f"    o += (-o) & {size - 1}")
            enc.append(f"    out += pack({fmt!r}, {values})")
            dec.append(f"    {values}, = unpack({fmt!r}, b, o)")
            dec.append(f"    o += {size * len(run)}")
        elif kind == "string":
            enc.append(f"    _string(m.{name}, out)")
            dec.append(f"    m.{name}, o = _read_string(b, o)")
        elif kind == "msg":
            env[f"enc_{name}"] = codec(elem).encode_into
            env[f"dec_{name}"] = codec(elem).decode_from
            enc.append(f"    enc_{name}(m.{name}, out)")
            dec.append(f"    m.{name}, o = dec_{name}(b, o)")
        else:
            env[f"e_{name}"] = elem
            n = "None" if length is None else str(length)
            enc.append(f"    _write_many(m.{name}, e_{name}, {n}, out)")
            dec.append(f"    m.{name}, o = _read_many(b, o, e_{name}, {n})")
        i += 1
    enc.append("    return None")
    dec.append("    return m, o")
    env.update(_string=_string, _read_string=_read_string, _write_many=_write_many,
               _read_many=_read_many)  # fmt: skip
    exec(compile("\n".join(enc), f"<wire encode {ros_type}>", "exec"), env)
    exec(compile("\n".join(dec), f"<wire decode {ros_type}>", "exec"), env)
    return env["encode"], env["decode"]


_PAD = tuple(bytes(n) for n in range(8))


def _string(value: str, out: bytearray) -> None:
    data = value.encode()
    out += _PAD[(4 - len(out)) & 3]
    out += struct.pack("<I", len(data) + 1)
    out += data
    out += b"\x00"


def _read_string(b: memoryview, o: int) -> tuple[str, int]:
    o += (-o) & 3
    (n,) = struct.unpack_from("<I", b, o)
    o += 4
    return bytes(b[o : o + n - 1]).decode(), o + n


def _write_many(values: Any, elem: str, length: int | None, out: bytearray) -> None:
    if length is None:
        out += _PAD[(4 - len(out)) & 3]
        out += struct.pack("<I", len(values))
    elif len(values) != length:
        raise ValueError(f"wire: array of {length} {elem} given {len(values)}")
    if elem in _PRIMITIVES:
        _, size, dtype = _PRIMITIVES[elem]
        if len(values):
            if size > 1:
                out += _PAD[(4 - len(out)) & (size - 1)]
            out += np.asarray(values, dtype=dtype).tobytes()
    elif elem == "string" or _BOUNDED_STRING.match(elem):
        for value in values:
            _string(value, out)
    else:
        encode = codec(elem).encode_into
        for value in values:
            encode(value, out)


# string[] fields repeat from message to message (joint names): their decoded lists,
# keyed by the field's bytes. Bounded so a stream of ever-new names cannot grow it.
_STRINGS_CACHE: dict[bytes, tuple[str, ...]] = {}
_STRINGS_CACHE_SIZE = 256


def _read_strings(b: memoryview, o: int, n: int) -> tuple[list[str], int]:
    """``n`` CDR strings from ``o``: the lengths are walked, the text decoded once per content."""
    start = o
    for _ in range(n):
        o += (-o) & 3
        o += 4 + struct.unpack_from("<I", b, o)[0]
    key = bytes(b[start:o])
    found = _STRINGS_CACHE.get(key)
    if found is None:
        values, p = [], start
        for _ in range(n):
            value, p = _read_string(b, p)
            values.append(value)
        if len(_STRINGS_CACHE) >= _STRINGS_CACHE_SIZE:
            _STRINGS_CACHE.clear()
        found = _STRINGS_CACHE[key] = tuple(values)
    return list(found), o


def _read_many(b: memoryview, o: int, elem: str, length: int | None) -> tuple[Any, int]:
    n = length
    if n is None:
        o += (-o) & 3
        (n,) = struct.unpack_from("<I", b, o)
        o += 4
    if elem in _PRIMITIVES:
        _, size, dtype = _PRIMITIVES[elem]
        if n and size > 1:
            o += (-o) & (size - 1)
        values = np.frombuffer(b, dtype=dtype, count=n, offset=o).copy()
        if elem == "boolean" and length is None:
            values = values.tolist()  # rclpy gives a list of bool here
        return values, o + n * size
    items = []
    if elem == "string" or _BOUNDED_STRING.match(elem):
        return _read_strings(b, o, n)
    else:
        decode = codec(elem).decode_from
        for _ in range(n):
            value, o = decode(b, o)
            items.append(value)
    return items, o


def encode(msg: Any, ros_type: str | None = None) -> bytes:
    """Serialized CDR of a light (or rclpy) message."""
    name = ros_type or getattr(msg, "_ros_type", None) or type_name(type(msg))
    out = bytearray(ENCAPSULATION)
    codec(name).encode_into(msg, out)
    return bytes(out)


def decode(data: bytes, ros_type: str) -> Any:
    """The light message of serialized CDR ``data`` of type ``ros_type``."""
    if data[:2] != ENCAPSULATION[:2]:
        raise ValueError(f"wire: {ros_type}: not little-endian CDR (header {data[:4].hex()})")
    msg, _ = codec(ros_type).decode_from(memoryview(data)[4:], 0)
    return msg


def light_class(msg_type: type) -> type:
    """The light twin of an rclpy message class."""
    return codec(type_name(msg_type)).light


# --- the conversions, re-bound to light messages ---------------------------
def _light_conversions() -> types.SimpleNamespace:
    from tablis_teleop import conversions

    def is_message_class(value: Any) -> bool:
        return isinstance(value, type) and hasattr(value, "_fields_and_field_types")

    namespace = dict(vars(conversions))
    swap: dict[int, Any] = {}  # id(rclpy-side object) -> its light twin
    for key, value in vars(conversions).items():
        if is_message_class(value):
            swap[id(value)] = namespace[key] = light_class(value)
        elif isinstance(value, types.ModuleType) and value.__name__.endswith(".msg"):
            classes = {n: c for n, c in vars(value).items() if is_message_class(c)}
            for c in classes.values():
                swap[id(c)] = light_class(c)
            module = types.SimpleNamespace(**{n: swap[id(c)] for n, c in classes.items()})
            swap[id(value)] = namespace[key] = module
    for key, value in vars(conversions).items():
        if isinstance(value, types.FunctionType) and value.__module__ == conversions.__name__:
            clone = types.FunctionType(value.__code__, namespace, value.__name__,
                                       value.__defaults__, value.__closure__)  # fmt: skip
            swap[id(value)] = namespace[key] = clone
    for key, value in vars(conversions).items():
        if key.startswith("__") or not isinstance(value, dict):
            continue
        if any(id(k) in swap or id(v) in swap for k, v in value.items()):  # dispatch tables
            namespace[key] = {swap.get(id(k), k): swap.get(id(v), v) for k, v in value.items()}
    return types.SimpleNamespace(**namespace)


_LIGHT: types.SimpleNamespace | None = None


def light_conversions() -> types.SimpleNamespace:
    """:mod:`tablis_teleop.conversions` on light messages (built once)."""
    global _LIGHT
    if _LIGHT is None:
        _LIGHT = _light_conversions()
    return _LIGHT


def to_msg(data: Any) -> Any:
    """The light message of a core value (``conversions.to_msg`` on light classes)."""
    return light_conversions().to_msg(data)


def from_msg(msg: Any) -> Any:
    """The core value of a light (or rclpy) message."""
    if isinstance(msg, LightMessage):
        return light_conversions().from_msg(msg)
    from tablis_teleop import conversions

    return conversions.from_msg(msg)
