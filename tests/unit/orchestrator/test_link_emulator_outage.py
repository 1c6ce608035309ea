"""The link emulator's outage handling and late-release windows, on socket pairs (no root).

The forwarding loop's drop decision (``_read_frames`` -> model -> queue ->
``_release_due``) runs on real file descriptors: a SEQPACKET socket pair
stands for each TAP, so a written frame is read back whole. Also: ``arm`` moves the outage
schedule, the control line protocol answers it, the stats list the windows,
and tc netem refuses a profile with outages.
"""

from __future__ import annotations

import io
import json
import os
import socket
from pathlib import Path

import pytest

from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.network.profiles import (
    Direction,
    LinkProfile,
    Outage,
    PerDirection,
    load_profile,
)
from tablis_teleop.orchestrator.link_emulator import LinkEmulator, Side
from tablis_teleop.orchestrator.tc_netem import netem_args

REPO = Path(__file__).resolve().parents[3]
PROFILE = LinkProfile(
    name="cut",
    delay_ms=PerDirection(0.0, 0.0),
    distribution="none",
    outages=(Outage(start_s=5.0, duration_s=2.0),),
)


class _Clock:
    def __init__(self) -> None:
        self.t_s = 0.0

    def __call__(self) -> float:
        return self.t_s


@pytest.fixture
def emulator():
    """An emulator whose 'TAPs' are SEQPACKET socket pairs: (emulator, clock, host ends).

    A socket pair is bidirectional and keeps frame boundaries, like a TAP fd:
    the emulator reads and writes its end, the test plays the host on the other.
    """
    pairs = [socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET) for _ in range(2)]
    for pair in pairs:
        for sock in pair:
            sock.setblocking(False)
    sides = (Side("master", "ns_a", "10.0.0.1/24"), Side("slave", "ns_b", "10.0.0.2/24"))
    for side, (tap_end, _host_end) in zip(sides, pairs, strict=True):
        side.fd = tap_end.fileno()
    emu = LinkEmulator(PROFILE, 0, sides, control_fd=None, out=io.StringIO())
    emu.err = io.StringIO()
    clock = _Clock()
    emu.now_s = clock  # type: ignore[method-assign]
    yield emu, clock, {"a": pairs[0][1], "b": pairs[1][1]}
    for side in sides:
        side.fd = -1  # the sockets close their own fds
    emu.close()
    for pair in pairs:
        for sock in pair:
            sock.close()


def _exchange(emu, clock, hosts, t_s: float) -> tuple[bool, bool]:
    """Send one frame each way at ``t_s``; return whether each one arrived."""
    clock.t_s = t_s
    hosts["a"].send(b"frame-a-" + str(t_s).encode())
    hosts["b"].send(b"frame-b-" + str(t_s).encode())
    emu._read_frames(Direction.FORWARD)
    emu._read_frames(Direction.REVERSE)
    emu.track_outage()
    clock.t_s = t_s + 1e-3
    emu._release_due()
    arrived = []
    for name in ("b", "a"):  # forward lands at b, reverse at a
        try:
            arrived.append(bool(hosts[name].recv(65535)))
        except BlockingIOError:
            arrived.append(False)
    return arrived[0], arrived[1]


def test_frames_are_dropped_both_ways_during_the_outage_only(emulator):
    emu, clock, hosts = emulator
    seen = {t: _exchange(emu, clock, hosts, t) for t in (1.0, 5.0, 6.9, 7.5)}
    assert seen == {1.0: (True, True), 5.0: (False, False), 6.9: (False, False), 7.5: (True, True)}
    stats = emu.stats()
    forward, reverse = stats["directions"]["master->slave"], stats["directions"]["slave->master"]
    for counters in (forward, reverse):
        assert counters["frames_in"] == 4
        assert counters["forwarded"] == 2
        assert counters["dropped_outage"] == 2
        assert counters["dropped"] == 2
    assert stats["outages"] == [{"start_s": 5.0, "end_s": 7.0}]
    log = emu.err.getvalue()
    assert "outage begins at 5.000 s" in log and "outage ends at 7.500 s" in log, log


def test_arm_moves_the_schedule_to_now(emulator):
    emu, clock, hosts = emulator
    clock.t_s = 100.0
    assert emu.arm() == [(105.0, 107.0)]
    assert _exchange(emu, clock, hosts, 101.0) == (True, True)
    assert _exchange(emu, clock, hosts, 105.5) == (False, False)
    assert _exchange(emu, clock, hosts, 107.2) == (True, True)
    assert emu.stats()["arms"] == 1


def test_arm_command_answers_with_the_windows():
    read_fd, write_fd = os.pipe2(os.O_NONBLOCK)
    out = io.StringIO()
    sides = (Side("master", "a", "10.0.0.1/24"), Side("slave", "b", "10.0.0.2/24"))
    emu = LinkEmulator(PROFILE, 0, sides, control_fd=read_fd, out=out)
    emu.now_s = lambda: 3.0  # type: ignore[method-assign]
    try:
        os.write(write_fd, b"arm\nbogus\n")
        emu._handle_control()
    finally:
        emu.close()
        os.close(read_fd)
        os.close(write_fd)
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("OK arm ")
    assert json.loads(lines[0][len("OK arm ") :]) == {"outages": [[8.0, 10.0]]}
    assert lines[1].startswith("ERR unknown command")


def test_tc_netem_refuses_an_outage_even_when_partial_is_allowed():
    profile = load_profile(REPO / "config" / "netem" / "outage_2s.yaml")
    for allow_partial in (False, True):
        with pytest.raises(ConfigError) as info:
            netem_args(profile, allow_partial=allow_partial)
        assert info.value.key == "outages"
        assert "cannot schedule link outages" in info.value.reason
    args, dropped = netem_args(load_profile(REPO / "config" / "netem" / "nominal.yaml"))
    assert args[:3] == ["netem", "delay", "1ms"] and dropped == []


def _send_and_release(emu, clock, hosts, sent_s: float, released_s: float) -> None:
    clock.t_s = sent_s
    hosts["a"].send(b"frame")
    emu._read_frames(Direction.FORWARD)
    clock.t_s = released_s
    emu._release_due()
    assert hosts["b"].recv(65535) == b"frame"


def test_releases_held_up_by_the_machine_are_kept_as_wall_windows(emulator):
    emu, clock, hosts = emulator
    wall0 = emu._wall_at_t0_s
    _send_and_release(emu, clock, hosts, 1.0, 1.001)  # 1 ms late: ordinary timer noise
    _send_and_release(emu, clock, hosts, 2.0, 2.3)  # the emulator stalled 0.3 s
    _send_and_release(emu, clock, hosts, 2.25, 2.4)  # overlaps the stall: one window
    _send_and_release(emu, clock, hosts, 3.0, 3.01)
    windows = emu.stats()["late_windows_wall_s"]
    assert windows == [pytest.approx([wall0 + 2.0, wall0 + 2.4]),
                       pytest.approx([wall0 + 3.0, wall0 + 3.01])]  # fmt: skip
    assert emu.stats()["late_windows_dropped"] == 0
