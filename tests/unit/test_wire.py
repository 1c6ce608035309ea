"""wire: the fast CDR codec agrees with rclpy's serializer on every project message.

rclpy (``serialize_message`` / ``deserialize_message``) is the oracle: bytes we
encode must read back as the same message, bytes rclpy writes must decode to
the same fields, and ``wire.to_msg`` / ``wire.from_msg`` must give what
``conversions`` gives.
"""

from __future__ import annotations

import array

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Polygon
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Header, String
from tablis_interfaces import msg as tm

from tablis_teleop import conversions as cv
from tablis_teleop import wire

RNG = np.random.default_rng(11)
PROJECT_TYPES = sorted(
    (c for c in vars(tm).values() if hasattr(c, "_fields_and_field_types")),
    key=lambda c: c.__name__,
)
OTHER_TYPES = [Bool, String, Time, Header, Polygon, Clock, JointState]
_INTS = {"uint8": (0, 255), "uint32": (0, 2**32 - 1), "int64": (-(2**62), 2**62),
         "int32": (-(2**31), 2**31 - 1), "octet": (0, 255), "uint64": (0, 2**63 - 1)}  # fmt: skip


def _value(spec: str, depth: int = 0):
    """A random value of rosidl type ``spec`` (sequences of 0-3 elements)."""
    kind, elem, length = wire._element(spec)
    if kind == "prim":
        if elem == "boolean":
            return bool(RNG.integers(2))
        if elem in ("double", "float"):
            return float(np.float32(RNG.normal())) if elem == "float" else float(RNG.normal())
        lo, hi = _INTS[elem]
        return int(RNG.integers(lo, hi))
    if kind == "string":
        return "".join(RNG.choice(list("abcxyz_é"), size=int(RNG.integers(0, 9))))
    if kind == "msg":
        return _filled(wire.message_class(elem), depth + 1)
    n = length if length is not None else int(RNG.integers(0, 4))
    items = [_value(elem, depth + 1) for _ in range(n)]
    if elem == "double":
        return array.array("d", items) if length is None else np.array(items)
    if elem == "boolean" and length is None:
        return items
    return items


def _filled(cls: type, depth: int = 0):
    msg = cls()
    for name, spec in cls._fields_and_field_types.items():
        setattr(msg, name, _value(spec, depth))
    return msg


def _enums_valid(msg):
    """``msg`` with every uint8 field 0 (the enums' first value), nested ones too."""
    for name, spec in msg.get_fields_and_field_types().items():
        value = getattr(msg, name)
        if spec == "uint8":
            setattr(msg, name, 0)
        elif hasattr(value, "get_fields_and_field_types"):
            _enums_valid(value)
        elif isinstance(value, list) and value and hasattr(value[0], "get_fields_and_field_types"):
            for item in value:
                _enums_valid(item)
    return msg


def _same_fields(light, ros) -> None:
    for name in ros.get_fields_and_field_types():
        a, b = getattr(light, name), getattr(ros, name)
        if hasattr(b, "get_fields_and_field_types"):
            _same_fields(a, b)
        elif isinstance(b, list) and b and hasattr(b[0], "get_fields_and_field_types"):
            assert len(a) == len(b)
            for x, y in zip(a, b, strict=True):
                _same_fields(x, y)
        elif isinstance(b, array.array | np.ndarray):
            assert np.array_equal(np.asarray(a), np.asarray(b)), name
        else:
            assert a == b, (name, a, b)


@pytest.mark.parametrize("cls", PROJECT_TYPES + OTHER_TYPES, ids=lambda c: c.__name__)
def test_both_directions_agree_with_rclpy(cls):
    for _ in range(5):
        ros = _filled(cls)
        ours = wire.decode(serialize_message(ros), wire.type_name(cls))
        _same_fields(ours, ros)
        assert deserialize_message(wire.encode(ours), cls) == ros
        assert deserialize_message(wire.encode(ros), cls) == ros  # rclpy objects encode too


def test_defaults_match_the_rclpy_defaults():
    for cls in PROJECT_TYPES + OTHER_TYPES:
        assert deserialize_message(wire.encode(wire.light_class(cls)()), cls) == cls()


def test_conversions_on_light_messages_give_the_same_bytes_and_values():
    from test_conversions import SAMPLES, _same

    for data in SAMPLES:
        ros = cv.to_msg(data)
        on_the_wire = deserialize_message(serialize_message(ros), type(ros))  # float32 rounded
        assert deserialize_message(wire.encode(wire.to_msg(data)), type(ros)) == on_the_wire
        back = wire.from_msg(wire.decode(serialize_message(ros), wire.type_name(type(ros))))
        assert _same(cv.from_msg(on_the_wire), back), type(data).__name__


@pytest.mark.parametrize(
    "cls", [tm.SlaveSensors, tm.MasterState, tm.StabilizerState, tm.SlaveGroundTruth,
            tm.VirtualOperatorState, tm.MotorThermalState, tm.TeleopMode],
    ids=lambda c: c.__name__,
)  # fmt: skip
def test_light_to_msg_of_the_other_core_types_matches(cls):
    for _ in range(3):
        data = cv.from_msg(_enums_valid(_filled(cls)))
        assert deserialize_message(wire.encode(wire.to_msg(data)), cls) == cv.to_msg(data)


def test_light_messages_keep_constants_and_refuse_unknown_fields():
    light = wire.light_class(tm.TeleopMode)
    assert light.ESTOP == tm.TeleopMode.ESTOP
    with pytest.raises(TypeError, match="unexpected keyword"):
        light(stat=1)


def test_a_big_endian_or_foreign_buffer_is_refused():
    with pytest.raises(ValueError, match="little-endian"):
        wire.decode(b"\x00\x00\x00\x00\x01", "std_msgs/msg/Bool")


def test_repeated_string_lists_decode_equal_and_independent():
    """string[] fields are decoded once per content (joint names): each message gets its own list."""
    names = [f"joint_{k}" for k in range(40)]
    raw = serialize_message(JointState(name=names, position=[0.5] * 40))
    first, second = (
        wire.decode(raw, "sensor_msgs/msg/JointState"),
        wire.decode(raw, "sensor_msgs/msg/JointState"),
    )
    assert first.name == second.name == names
    first.name.append("mutated")
    assert second.name == names
    assert wire.decode(raw, "sensor_msgs/msg/JointState").name == names
    other = serialize_message(JointState(name=["a", "", "ü" * 3], position=[1.0, 2.0, 3.0]))
    decoded = wire.decode(other, "sensor_msgs/msg/JointState")
    assert decoded.name == ["a", "", "ü" * 3]
    np.testing.assert_array_equal(decoded.position, [1.0, 2.0, 3.0])
    for k in range(3 * wire._STRINGS_CACHE_SIZE):  # ever-new names: the cache stays bounded
        one = serialize_message(JointState(name=[f"n{k}"], position=[0.0]))
        assert wire.decode(one, "sensor_msgs/msg/JointState").name == [f"n{k}"]
    assert len(wire._STRINGS_CACHE) <= wire._STRINGS_CACHE_SIZE
