"""The recorder's sim-clock parse of a serialized rosgraph_msgs/Clock."""

import struct

from builtin_interfaces.msg import Time
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock

from tablis_teleop.orchestrator.recorder import clock_ns_from_cdr


def test_a_serialized_clock_gives_its_time_in_ns():
    data = serialize_message(Clock(clock=Time(sec=12, nanosec=345_000_000)))
    assert clock_ns_from_cdr(data) == 12_345_000_000


def test_big_endian_cdr_is_read_too():
    data = b"\x00\x00\x00\x00" + struct.pack(">iI", 7, 2_000_000)
    assert clock_ns_from_cdr(data) == 7_002_000_000


def test_what_is_not_a_sim_time_is_none():
    assert clock_ns_from_cdr(b"\x00\x01\x00") is None  # too short
    assert clock_ns_from_cdr(b"\x00\x05\x00\x00" + bytes(8)) is None  # unknown encoding
    assert clock_ns_from_cdr(b"\x00\x01\x00\x00" + struct.pack("<iI", -1, 0)) is None
    assert clock_ns_from_cdr(b"\x00\x01\x00\x00" + struct.pack("<iI", 1, 10**9)) is None
