"""User-space Wi-Fi link emulator between two network namespaces.

Run as ``python -m tablis_teleop.orchestrator.link_emulator`` (as root, in the
root namespace) by :class:`tablis_teleop.orchestrator.netns.EmulatedHosts`;
it exists because this build machine's kernel has no ``netem`` and because
netem cannot express the profile's stalls, load periods, outages or FIFO
order.

What it does:
  1. opens two TAP devices (``/dev/net/tun``, ``IFF_TAP | IFF_NO_PI``, names
     picked by the kernel so parallel runs never collide), moves each into
     its host's namespace, renames it ``link0`` there, sets mtu 1500,
     multicast on, the caller's address, link up and a 224.0.0.0/4 route
     (Fast DDS discovery multicasts over it);
  2. forwards whole Ethernet frames (so ARP, IPv6 ND and multicast pass)
     from one TAP to the other, each delayed or dropped as
     :class:`~tablis_teleop.core.network.profiles.LinkModel` says. The TAPs
     are not persistent: they vanish when this process exits, however it
     exits.

The first TAP's host is side A: ``FORWARD`` in the profile is A -> B.

Control interface (lines on stdin/stdout; stderr carries diagnostics only):
  * startup: prints ``READY {json}`` (sides, TAP names, pid) once both links
    are up, or exits with status 2 and the reason on stderr;
  * stdin commands, each answered on stdout:
    ``cut`` -> ``OK cut`` (drops every frame, in flight or new, until restored),
    ``restore`` -> ``OK restore``, ``arm`` -> ``OK arm {json}`` (the
    profile's scheduled outages are counted from now on; the reply gives
    their windows in emulator time), ``stats`` -> ``STATS {json}``,
    ``quit`` -> ``STATS {json}`` then ``BYE`` and exit 0;
    an unknown command -> ``ERR <text>``;
  * end of stdin (the parent died) -> same as ``quit``; ``--no-control``
    ignores stdin (for manual runs);
  * signals: SIGTERM/SIGINT -> exit like ``quit``; SIGUSR1 -> cut;
    SIGUSR2 -> restore; SIGHUP -> arm;
  * ``--stats-file PATH`` -> the final counters are also written there as JSON.

Scheduled outages (profile ``outages``, see
:class:`~tablis_teleop.core.network.profiles.Outage`): their ``start_s`` is
counted from the emulator start (like stalls and load), or from the last
``arm`` when the caller arms the schedule once its nodes are ready. Each
outage beginning and ending is logged on stderr with its emulator time, and
``stats`` lists the windows (``outages``: start/end in emulator seconds,
``arms``: how often the schedule was re-armed). Frames dropped by an outage
count as ``dropped_outage``.

Counters per direction: frames and bytes in, forwarded, dropped by loss,
queue, outage, cut, write errors, frames in flight; plus the release lateness (time
between a frame's due time and its write, the emulator's own added delay on
top of the model; a ring of the last 4096 frames). When the emulator itself was
held up (a stall of the machine, not a delay of the profile) is kept as
wall-clock windows (``late_windows_wall_s``, Unix seconds, overlapping ones
merged, at most 256), so a wall-clock measurement across the link can tell the
two apart: a release at least 5 ms late, and a gap of more than 20 ms between
two wake-ups of the loop, which wakes at least every 5 ms (a frame that waited
in the TAP device while the emulator could not run is never late by its own
due time).
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import ctypes
import fcntl
import json
import os
import select
import signal
import struct
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tablis_teleop.core.errors import ConfigError, TeleopError
from tablis_teleop.core.network.profiles import (
    Direction,
    LinkModel,
    LinkProfile,
    load_profile,
    profile_from_mapping,
)

TUN_DEVICE = "/dev/net/tun"
TUNSETIFF = 0x400454CA
IFF_TAP = 0x0002
IFF_NO_PI = 0x1000
TAP_NAME_TEMPLATE = "ttap%d"  # %d: the kernel picks a free number
LINK_IFNAME = "link0"
LINK_MTU = 1500
MAX_FRAME_BYTES = 65535
# Frames read from one TAP per wake-up, so one busy direction cannot starve
# the other or the release of due frames.
READ_BURST = 64
LATENCY_RING = 4096
# A release this late means the emulator was held up (the machine stalled it):
# its window is kept, so measurements can set the machine's delay apart.
LATE_WINDOW_MIN_S = 5e-3
MAX_LATE_WINDOWS = 256
# The loop wakes at least this often, so a longer gap between wake-ups is a stall.
IDLE_WAKE_S = 5e-3
STALL_GAP_S = 20e-3
PR_SET_TIMERSLACK = 29
# Longest stretch spun before a due frame instead of sleeping: bounds the CPU
# spent per wake-up and the delay added to frames arriving meanwhile.
MAX_WAKE_MARGIN_S = 300e-6
INITIAL_WAKE_MARGIN_S = 50e-6
WAKE_MARGIN_EXTRA_S = 20e-6
IP_COMMAND_TIMEOUT_S = 10.0


class EmulatorSetupError(TeleopError):
    """Setting up a TAP side failed.

    Attributes:
        command: the command (or step) that failed.
        detail: its error output.

    """

    def __init__(self, command: list[str] | str, detail: str) -> None:
        self.command = command
        self.detail = detail
        shown = command if isinstance(command, str) else " ".join(command)
        super().__init__(f"{shown}: {detail.strip()}")


@dataclass
class Side:
    """One end of the link: a host label, its namespace and address."""

    label: str
    netns: str
    address: str  # address/prefix, e.g. 10.231.7.1/24
    fd: int = -1
    tap_name: str = ""


@dataclass
class DirectionCounters:
    """Counters of one direction of travel."""

    frames_in: int = 0
    bytes_in: int = 0
    forwarded: int = 0
    bytes_forwarded: int = 0
    dropped_loss: int = 0
    dropped_queue: int = 0
    dropped_outage: int = 0
    dropped_cut: int = 0
    write_errors: int = 0
    queue: collections.deque[tuple[float, bytes]] = field(default_factory=collections.deque)

    def as_dict(self) -> dict[str, int]:
        """Counters as plain values (frames in flight included)."""
        return {
            "frames_in": self.frames_in,
            "bytes_in": self.bytes_in,
            "forwarded": self.forwarded,
            "bytes_forwarded": self.bytes_forwarded,
            "dropped_loss": self.dropped_loss,
            "dropped_queue": self.dropped_queue,
            "dropped_outage": self.dropped_outage,
            "dropped_cut": self.dropped_cut,
            "dropped": self.dropped_loss
            + self.dropped_queue
            + self.dropped_outage
            + self.dropped_cut,
            "write_errors": self.write_errors,
            "in_flight": len(self.queue),
        }


def _run_ip(args: list[str]) -> None:
    """Run one ``ip`` command, raising EmulatorSetupError with its stderr on failure."""
    command = ["ip", *args]
    try:
        done = subprocess.run(
            command, capture_output=True, text=True, timeout=IP_COMMAND_TIMEOUT_S, check=False
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise EmulatorSetupError(command, str(exc)) from exc
    if done.returncode != 0:
        raise EmulatorSetupError(command, done.stderr or f"exit status {done.returncode}")


def open_tap() -> tuple[int, str]:
    """Open a new non-persistent TAP device; return (fd, kernel-chosen name)."""
    try:
        fd = os.open(TUN_DEVICE, os.O_RDWR | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as exc:
        raise EmulatorSetupError(f"open {TUN_DEVICE}", str(exc)) from exc
    request = struct.pack("16sH22x", TAP_NAME_TEMPLATE.encode(), IFF_TAP | IFF_NO_PI)
    try:
        reply = fcntl.ioctl(fd, TUNSETIFF, request)
    except OSError as exc:
        os.close(fd)
        raise EmulatorSetupError("ioctl TUNSETIFF", str(exc)) from exc
    name = reply[:16].split(b"\0", 1)[0].decode()
    return fd, name


def configure_side(side: Side) -> None:
    """Move the side's TAP into its namespace and bring it up with its address."""
    ns = side.netns
    _run_ip(["link", "set", "dev", side.tap_name, "netns", ns])
    _run_ip(["-n", ns, "link", "set", "dev", side.tap_name, "name", LINK_IFNAME])
    _run_ip(["-n", ns, "link", "set", "dev", LINK_IFNAME, "mtu", str(LINK_MTU), "multicast", "on"])
    _run_ip(["-n", ns, "addr", "add", side.address, "dev", LINK_IFNAME])
    _run_ip(["-n", ns, "link", "set", "dev", LINK_IFNAME, "up"])
    # Without a route, multicast sends without an explicit interface fail
    # with ENETUNREACH in a namespace that has no default route.
    _run_ip(["-n", ns, "route", "add", "224.0.0.0/4", "dev", LINK_IFNAME])


def _reduce_timer_slack() -> None:
    """Ask for 1 µs timer slack so select() wakes close to a frame's due time."""
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_TIMERSLACK, 1, 0, 0, 0)


class LinkEmulator:
    """Forwarding loop between two configured TAP sides (see module doc)."""

    def __init__(
        self,
        profile: LinkProfile,
        seed: int,
        sides: tuple[Side, Side],
        *,
        control_fd: int | None,
        out: Any,
    ) -> None:
        """Take two configured sides; ``control_fd`` is stdin or None."""
        self.profile = profile
        self.seed = seed
        self.sides = sides
        self.model = LinkModel(profile, seed)
        self.control_fd = control_fd
        self.out = out
        self.counters = (DirectionCounters(), DirectionCounters())
        self.cut = False
        self.stop = False
        self._control_buffer = b""
        self._lateness_s = np.zeros(LATENCY_RING)
        self._lateness_count = 0
        self._t0 = time.monotonic()
        self._wall_at_t0_s = time.time()
        self.late_windows_wall_s: list[list[float]] = []  # [start, end], merged
        self.late_windows_dropped = 0
        self._wake_r, self._wake_w = os.pipe2(os.O_NONBLOCK | os.O_CLOEXEC)
        self._pending_signals: list[int] = []
        self._wake_margin_s = INITIAL_WAKE_MARGIN_S
        self.arms = 0
        self._outage_logged: tuple[float, float] | None = None  # window being reported
        self.err = sys.stderr

    # -- time -----------------------------------------------------------------

    def now_s(self) -> float:
        """Model time: seconds since the emulator started (monotonic clock)."""
        return time.monotonic() - self._t0

    # -- signals --------------------------------------------------------------

    def install_signal_handlers(self) -> None:
        """Route SIGTERM/SIGINT/SIGUSR1/SIGUSR2 through the loop (wakes select)."""
        signal.set_wakeup_fd(self._wake_w, warn_on_full_buffer=False)
        for signum in (
            signal.SIGTERM,
            signal.SIGINT,
            signal.SIGUSR1,
            signal.SIGUSR2,
            signal.SIGHUP,
        ):
            signal.signal(signum, self._on_signal)

    def _on_signal(self, signum: int, _frame: object) -> None:
        self._pending_signals.append(signum)

    def _apply_signals(self) -> None:
        while self._pending_signals:
            signum = self._pending_signals.pop(0)
            if signum in (signal.SIGTERM, signal.SIGINT):
                self.stop = True
            elif signum == signal.SIGUSR1:
                self.set_cut(True)
            elif signum == signal.SIGUSR2:
                self.set_cut(False)
            elif signum == signal.SIGHUP:
                self.arm()

    # -- control --------------------------------------------------------------

    def set_cut(self, cut: bool) -> None:
        """Cut (drop everything, including frames in flight) or restore the link."""
        self.cut = cut
        if cut:
            for counters in self.counters:
                counters.dropped_cut += len(counters.queue)
                counters.queue.clear()

    def arm(self, now_s: float | None = None) -> list[tuple[float, float]]:
        """Count the profile's outages from ``now_s`` (default: now); return their windows."""
        self.model.schedule_origin_s = self.now_s() if now_s is None else now_s
        self.arms += 1
        self._outage_logged = None
        return self.model.outage_windows_s()

    def log(self, line: str) -> None:
        """One diagnostic line on stderr (ignored once it is gone)."""
        with contextlib.suppress(BrokenPipeError, ValueError, OSError):
            self.err.write(f"link_emulator: {line}\n")
            self.err.flush()

    def track_outage(self, now_s: float | None = None) -> None:
        """Log when a scheduled outage begins and ends (called each loop turn)."""
        if not self.profile.outages:
            return
        now_s = self.now_s() if now_s is None else now_s
        outage = self.model.outage_at(now_s)
        if outage is not None and self._outage_logged is None:
            origin = self.model.schedule_origin_s
            self._outage_logged = (origin + outage.start_s, origin + outage.end_s)
            self.log(
                f"outage begins at {now_s:.3f} s (scheduled {self._outage_logged[0]:.3f}"
                f"-{self._outage_logged[1]:.3f} s): dropping every frame"
            )
        elif outage is None and self._outage_logged is not None:
            self.log(f"outage ends at {now_s:.3f} s: forwarding again")
            self._outage_logged = None

    def say(self, line: str) -> None:
        """Write one control line to the parent (ignored once it is gone)."""
        try:
            self.out.write(line + "\n")
            self.out.flush()
        except (BrokenPipeError, ValueError, OSError):
            # The parent is gone; keep forwarding until stdin EOF stops us.
            pass

    def _handle_control(self) -> None:
        if self.control_fd is None:
            return
        try:
            chunk = os.read(self.control_fd, 4096)
        except BlockingIOError:
            return
        if not chunk:
            self.stop = True  # parent closed our stdin: it is gone or done
            self.control_fd = None
            return
        self._control_buffer += chunk
        while b"\n" in self._control_buffer:
            raw, self._control_buffer = self._control_buffer.split(b"\n", 1)
            command = raw.decode(errors="replace").strip()
            if not command:
                continue
            if command == "cut":
                self.set_cut(True)
                self.say("OK cut")
            elif command == "restore":
                self.set_cut(False)
                self.say("OK restore")
            elif command == "arm":
                windows = self.arm()
                self.say("OK arm " + json.dumps({"outages": windows}))
            elif command == "stats":
                self.say("STATS " + json.dumps(self.stats()))
            elif command == "quit":
                self.stop = True
            else:
                self.say(f"ERR unknown command {command!r}")

    # -- statistics -----------------------------------------------------------

    def stats(self) -> dict[str, Any]:
        """Counters and release-lateness statistics as plain values."""
        self._sync_model_counters()
        a, b = self.sides
        n = min(self._lateness_count, LATENCY_RING)
        lateness_us = self._lateness_s[:n] * 1e6
        if n:
            lateness = {
                "count": int(self._lateness_count),
                "mean": float(np.mean(lateness_us)),
                "p50": float(np.percentile(lateness_us, 50)),
                "p99": float(np.percentile(lateness_us, 99)),
                "max": float(np.max(lateness_us)),
            }
        else:
            lateness = {"count": 0}
        return {
            "backend": "tap-emulator",
            "profile": self.profile.name,
            "seed": self.seed,
            "cut": self.cut,
            "uptime_s": self.now_s(),
            "arms": self.arms,
            "outages": [
                {"start_s": start_s, "end_s": end_s}
                for start_s, end_s in self.model.outage_windows_s()
            ],
            "directions": {
                f"{a.label}->{b.label}": self.counters[Direction.FORWARD].as_dict(),
                f"{b.label}->{a.label}": self.counters[Direction.REVERSE].as_dict(),
            },
            "model": self.model.counters(),
            "release_lateness_us": lateness,
            "late_windows_wall_s": [list(w) for w in self.late_windows_wall_s],
            "late_windows_dropped": self.late_windows_dropped,
        }

    def _note_late_release(self, due_s: float, released_s: float) -> None:
        """Keep [due, release] (emulator s) in wall seconds, merged with an overlapping last one."""
        start, end = self._wall_at_t0_s + due_s, self._wall_at_t0_s + released_s
        windows = self.late_windows_wall_s
        if windows and start <= windows[-1][1]:
            windows[-1][1] = max(windows[-1][1], end)
        elif len(windows) < MAX_LATE_WINDOWS:
            windows.append([start, end])
        else:
            self.late_windows_dropped += 1

    # -- forwarding -----------------------------------------------------------

    def _read_frames(self, direction: Direction) -> None:
        src = self.sides[direction]
        counters = self.counters[direction]
        for _ in range(READ_BURST):
            try:
                frame = os.read(src.fd, MAX_FRAME_BYTES)
            except BlockingIOError:
                return
            except OSError:
                # EIO/EBADFD while the device is being torn down: nothing to read.
                return
            arrival_s = self.now_s()
            counters.frames_in += 1
            counters.bytes_in += len(frame)
            if self.cut:
                counters.dropped_cut += 1
                continue
            due_s = self.model.delivery_time_s(arrival_s, len(frame), direction)
            if due_s is None:
                continue  # the model counts loss and queue drops
            counters.queue.append((due_s, frame))

    def _release_due(self) -> None:
        for direction in (Direction.FORWARD, Direction.REVERSE):
            counters = self.counters[direction]
            queue = counters.queue
            if not queue:
                continue
            dst_fd = self.sides[1 - direction].fd
            now_s = self.now_s()
            while queue and queue[0][0] <= now_s:
                due_s, frame = queue.popleft()
                try:
                    os.write(dst_fd, frame)
                except OSError:
                    counters.write_errors += 1
                    continue
                counters.forwarded += 1
                counters.bytes_forwarded += len(frame)
                self._lateness_s[self._lateness_count % LATENCY_RING] = now_s - due_s
                self._lateness_count += 1
                if now_s - due_s >= LATE_WINDOW_MIN_S:
                    self._note_late_release(due_s, now_s)

    def _sync_model_counters(self) -> None:
        for direction, model_counts in zip(
            (Direction.FORWARD, Direction.REVERSE), self.model.counters().values(), strict=True
        ):
            self.counters[direction].dropped_loss = model_counts["dropped_loss"]
            self.counters[direction].dropped_queue = model_counts["dropped_queue"]
            self.counters[direction].dropped_outage = model_counts["dropped_outage"]

    def _next_due_s(self) -> float | None:
        heads = [c.queue[0][0] for c in self.counters if c.queue]
        return min(heads) if heads else None

    def _wait_until_due(self, due_s: float) -> None:
        """Spin the last stretch before ``due_s`` (at most MAX_WAKE_MARGIN_S)."""
        while self.now_s() < due_s:
            pass

    def run(self) -> None:
        """Forward frames until told to stop."""
        fds = {self.sides[0].fd: Direction.FORWARD, self.sides[1].fd: Direction.REVERSE}
        last_wake_s = self.now_s()
        while not self.stop:
            woke_s = self.now_s()
            if woke_s - last_wake_s > STALL_GAP_S:
                self._note_late_release(last_wake_s + IDLE_WAKE_S, woke_s)  # it could not run
            last_wake_s = woke_s
            self._apply_signals()
            if self.stop:
                break
            self.track_outage()
            self._release_due()
            rlist = [*fds, self._wake_r]
            if self.control_fd is not None:
                rlist.append(self.control_fd)
            due_s = self._next_due_s()
            timeout_s = IDLE_WAKE_S  # idle: a frame, a command, a signal or the stall check
            for_due = False  # this wait ends at a frame's due time (not at the stall check)
            if due_s is not None:
                # select() wakes late by the timer latency (~50-100 us here);
                # ask to wake that much early and spin the rest.
                wake_s = due_s - self._wake_margin_s
                until_due_s = max(0.0, wake_s - self.now_s())
                for_due = until_due_s <= IDLE_WAKE_S
                timeout_s = until_due_s if for_due else IDLE_WAKE_S
            ready, _, _ = select.select(rlist, [], [], timeout_s)
            if not ready and for_due and timeout_s:
                overshoot_s = self.now_s() - wake_s
                # Track the latency (plus a little, so most wake-ups are early).
                margin_s = 0.9 * self._wake_margin_s + 0.1 * (overshoot_s + WAKE_MARGIN_EXTRA_S)
                self._wake_margin_s = min(max(margin_s, 0.0), MAX_WAKE_MARGIN_S)
                self._wait_until_due(due_s)
            for fd in ready:
                if fd in fds:
                    self._read_frames(fds[fd])
                elif fd == self._wake_r:
                    with contextlib.suppress(BlockingIOError):
                        os.read(self._wake_r, 512)
                elif fd == self.control_fd:
                    self._handle_control()

    def close(self) -> None:
        """Close the TAP fds (which removes the devices) and the wake pipe."""
        for side in self.sides:
            if side.fd >= 0:
                with contextlib.suppress(OSError):
                    os.close(side.fd)
                side.fd = -1
        for fd in (self._wake_r, self._wake_w):
            with contextlib.suppress(OSError):
                os.close(fd)


def _parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="python -m tablis_teleop.orchestrator.link_emulator",
        description="Forward Ethernet frames between two namespaces through an impaired link.",
    )
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--profile", type=Path, help="profile YAML (config/netem/*.yaml)")
    source.add_argument("--profile-json", help="profile as a JSON mapping")
    parser.add_argument("--seed", type=int, default=0, help="random seed (>= 0)")
    parser.add_argument(
        "--side",
        nargs=3,
        action="append",
        metavar=("LABEL", "NETNS", "ADDRESS"),
        required=True,
        help="host label, its namespace, its address/prefix; given twice, A then B",
    )
    parser.add_argument("--stats-file", type=Path, help="write the final counters here")
    parser.add_argument(
        "--no-control", action="store_true", help="ignore stdin (signals still work)"
    )
    args = parser.parse_args(argv)
    if len(args.side) != 2:
        parser.error(f"--side must be given exactly twice, got {len(args.side)}")
    return args


def _load(args: argparse.Namespace) -> LinkProfile:
    if args.profile is not None:
        return load_profile(args.profile)
    try:
        mapping = json.loads(args.profile_json)
    except json.JSONDecodeError as exc:
        raise ConfigError("--profile-json", "<json>", None, str(exc)) from exc
    if not isinstance(mapping, dict):
        raise ConfigError("--profile-json", "<root>", mapping, "expected a JSON object")
    return profile_from_mapping(mapping, "--profile-json")


def main(argv: list[str] | None = None) -> int:
    """Set up both sides, signal readiness, forward until stopped; return the exit status."""
    args = _parse_args(argv)
    sides = (Side(*args.side[0]), Side(*args.side[1]))
    try:
        profile = _load(args)
        if args.seed < 0:
            raise ConfigError("--seed", "seed", args.seed, "must be >= 0")
        for side in sides:
            side.fd, side.tap_name = open_tap()
        for side in sides:
            configure_side(side)
    except TeleopError as exc:
        print(f"link_emulator: {exc}", file=sys.stderr, flush=True)
        for side in sides:
            if side.fd >= 0:
                os.close(side.fd)
        return 2
    _reduce_timer_slack()
    control_fd = None if args.no_control else sys.stdin.fileno()
    emulator = LinkEmulator(profile, args.seed, sides, control_fd=control_fd, out=sys.stdout)
    emulator.install_signal_handlers()
    ready = {
        "pid": os.getpid(),
        "profile": profile.name,
        "interface": LINK_IFNAME,
        "sides": [
            {"label": s.label, "netns": s.netns, "address": s.address, "tap": s.tap_name}
            for s in sides
        ],
    }
    emulator.say("READY " + json.dumps(ready))
    try:
        emulator.run()
    finally:
        stats = emulator.stats()
        emulator.close()
        if args.stats_file is not None:
            with contextlib.suppress(OSError):
                args.stats_file.write_text(json.dumps(stats, indent=2) + "\n", encoding="utf-8")
        emulator.say("STATS " + json.dumps(stats))
        emulator.say("BYE")
    return 0


if __name__ == "__main__":
    sys.exit(main())
