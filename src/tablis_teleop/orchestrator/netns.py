"""Emulated hosts: one network namespace per host, joined by an impaired link.

:class:`EmulatedHosts` creates a namespace per host (``<prefix><run_id>-<host>``,
e.g. ``tt42-master``, so parallel runs with different run ids never collide),
brings ``lo`` up in each and, for a pair of hosts, starts the user-space link
emulator (:mod:`tablis_teleop.orchestrator.link_emulator`) that joins them
with a TAP device ``link0`` in each namespace and applies a
:class:`~tablis_teleop.core.network.profiles.LinkProfile`. Nodes are started
inside a host with :meth:`EmulatedHosts.exec_prefix`.

Why always the user-space emulator and never ``tc netem``: this machine's
kernel has no netem, netem reorders frames when jitter is set and cannot
express interference stalls or load periods, and one back end keeps the
profile semantics, the counters and the link cut identical everywhere. The
cost is ~0.1-0.3 ms per frame of Python forwarding (measured by
``tests/system/test_link_emulation.py``).

Crash safety: before a namespace is created an owner record (pid and process
start time) is written to ``/run/tablis_teleop/netns/<name>.json``;
:func:`cleanup_stale` removes namespaces whose owner is dead. The emulator
exits when its stdin closes, so it does not outlive a crashed parent, and its
TAP devices vanish with it.

Everything needs root (CAP_NET_ADMIN and CAP_SYS_ADMIN for ``ip netns``);
without it :class:`NetnsPermissionError` is raised before anything is changed.
Traffic stays inside the namespaces: nothing here touches the root
namespace's interfaces or routes.
"""

from __future__ import annotations

import atexit
import contextlib
import ipaddress
import json
import os
import re
import select
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Mapping
from pathlib import Path
from types import TracebackType
from typing import Any

import tablis_teleop
from tablis_teleop.core.errors import TeleopError
from tablis_teleop.core.network.profiles import LinkProfile, ideal_profile

STATE_DIR = Path("/run/tablis_teleop/netns")
DEFAULT_PREFIX = "tt"
LINK_IFNAME = "link0"
_NAME_RE = re.compile(r"^[A-Za-z0-9_]{1,32}$")
_PREFIX_RE = re.compile(r"^[A-Za-z0-9_]{1,16}$")
_CAP_NET_ADMIN = 12
_CAP_SYS_ADMIN = 21
_IP_TIMEOUT_S = 10.0
_KILL_GRACE_S = 2.0


class NetnsError(TeleopError):
    """A namespace or link operation failed.

    Attributes:
        command: the command or operation that failed.
        returncode: its exit status (None when it did not run or timed out).
        detail: its error output or the reason.

    """

    def __init__(self, command: list[str] | str, returncode: int | None, detail: str) -> None:
        self.command = command
        self.returncode = returncode
        self.detail = detail
        shown = command if isinstance(command, str) else " ".join(command)
        status = "" if returncode is None else f" (exit {returncode})"
        super().__init__(f"{shown}{status}: {detail.strip()}")


class NetnsPermissionError(NetnsError):
    """The process lacks root (CAP_NET_ADMIN and CAP_SYS_ADMIN) for namespaces."""


class HostTopologyError(TeleopError, ValueError):
    """The hosts, their names or addresses cannot form the emulated network.

    Attributes:
        hosts: the host -> address mapping given.
        reason: what is wrong.

    """

    def __init__(self, hosts: Mapping[str, str], reason: str) -> None:
        self.hosts = dict(hosts)
        self.reason = reason
        super().__init__(f"hosts {self.hosts}: {reason}")


# --------------------------------------------------------------------------- helpers


def _effective_caps() -> int:
    """The calling process' effective capability mask (0 when unknown)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("CapEff:"):
                return int(line.split()[1], 16)
    except (OSError, ValueError, IndexError):
        pass
    return 0


def require_net_admin() -> None:
    """Raise NetnsPermissionError unless namespaces and links can be managed."""
    caps = _effective_caps()
    needed = (1 << _CAP_NET_ADMIN) | (1 << _CAP_SYS_ADMIN)
    if caps & needed != needed:
        raise NetnsPermissionError(
            "ip netns",
            None,
            f"emulated hosts need root (CAP_NET_ADMIN and CAP_SYS_ADMIN); "
            f"euid={os.geteuid()}, CapEff={caps:#x}",
        )


def _run(command: list[str], *, check: bool = True) -> subprocess.CompletedProcess[str]:
    """Run a short command; raise NetnsError with its stderr when ``check`` and it fails."""
    try:
        done = subprocess.run(
            command, capture_output=True, text=True, timeout=_IP_TIMEOUT_S, check=False
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise NetnsError(command, None, str(exc)) from exc
    if check and done.returncode != 0:
        raise NetnsError(command, done.returncode, done.stderr or done.stdout)
    return done


def list_namespaces() -> list[str]:
    """Names of the named network namespaces (``ip netns list``)."""
    done = _run(["ip", "netns", "list"])
    # Lines look like "tt42-master (id: 3)" or just "tt42-master".
    return [line.split()[0] for line in done.stdout.splitlines() if line.strip()]


def netns_name(run_id: str, host: str, prefix: str = DEFAULT_PREFIX) -> str:
    """Namespace name of ``host`` in run ``run_id``: ``<prefix><run_id>-<host>``."""
    return f"{prefix}{run_id}-{host}"


def _process_start_ticks(pid: int) -> int | None:
    """Start time of ``pid`` in clock ticks since boot, None when it does not exist."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    # The command name (field 2) may hold spaces; fields after ")" are plain.
    fields = stat.rsplit(")", 1)[1].split()
    return int(fields[19])  # field 22 of proc(5), counted from field 3


def _owner_alive(record: Mapping[str, Any]) -> bool:
    """Whether the process that wrote ``record`` still runs (pid reuse checked)."""
    pid = record.get("pid")
    if not isinstance(pid, int):
        return False
    ticks = _process_start_ticks(pid)
    return ticks is not None and ticks == record.get("start_ticks")


def _record_path(state_dir: Path, name: str) -> Path:
    return state_dir / f"{name}.json"


def _write_owner_record(state_dir: Path, name: str, run_id: str, host: str) -> None:
    state_dir.mkdir(parents=True, exist_ok=True)
    record = {
        "netns": name,
        "run_id": run_id,
        "host": host,
        "pid": os.getpid(),
        "start_ticks": _process_start_ticks(os.getpid()),
    }
    tmp = _record_path(state_dir, name).with_suffix(".tmp")
    tmp.write_text(json.dumps(record) + "\n", encoding="utf-8")
    tmp.replace(_record_path(state_dir, name))


def _read_owner_record(state_dir: Path, name: str) -> dict[str, Any] | None:
    try:
        data = json.loads(_record_path(state_dir, name).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None
    return data if isinstance(data, dict) else None


def _kill_processes_in(name: str) -> None:
    """Terminate processes still running in namespace ``name`` (they would keep it alive)."""
    done = _run(["ip", "netns", "pids", name], check=False)
    pids = [int(p) for p in done.stdout.split() if p.isdigit() and int(p) != os.getpid()]
    for sig in (signal.SIGTERM, signal.SIGKILL):
        alive = []
        for pid in pids:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.kill(pid, sig)
                alive.append(pid)
        if not alive:
            return
        deadline = time.monotonic() + _KILL_GRACE_S
        while time.monotonic() < deadline:
            alive = [pid for pid in alive if _process_start_ticks(pid) is not None]
            if not alive:
                return
            time.sleep(0.05)
        pids = alive


def create_namespace(name: str, *, run_id: str, host: str, state_dir: Path = STATE_DIR) -> None:
    """Create namespace ``name`` with ``lo`` up, recording this process as its owner."""
    # The record goes first so a crash between the two steps still leaves a
    # namespace that cleanup_stale() recognises as ours.
    _write_owner_record(state_dir, name, run_id, host)
    try:
        _run(["ip", "netns", "add", name])
    except NetnsError:
        # Not created (e.g. the name was taken meanwhile): not ours to keep.
        with contextlib.suppress(FileNotFoundError):
            _record_path(state_dir, name).unlink()
        raise
    try:
        _run(["ip", "-n", name, "link", "set", "dev", "lo", "up"])
    except NetnsError:
        with contextlib.suppress(NetnsError):
            delete_namespace(name, state_dir=state_dir, kill_processes=False)
        raise


def delete_namespace(
    name: str, *, state_dir: Path = STATE_DIR, kill_processes: bool = True
) -> None:
    """Delete namespace ``name`` and its owner record; a missing one is not an error."""
    if name in list_namespaces():
        if kill_processes:
            _kill_processes_in(name)
        done = _run(["ip", "netns", "delete", name], check=False)
        if done.returncode != 0 and name in list_namespaces():
            raise NetnsError(["ip", "netns", "delete", name], done.returncode, done.stderr)
    with contextlib.suppress(FileNotFoundError):
        _record_path(state_dir, name).unlink()


def cleanup_stale(prefix: str = DEFAULT_PREFIX, *, state_dir: Path = STATE_DIR) -> list[str]:
    """Remove namespaces named ``prefix...`` whose recorded owner process is dead.

    Namespaces without an owner record are left alone (they are not ours);
    records whose namespace is already gone and whose owner is dead are
    removed. Processes still inside a stale namespace are terminated.

    Returns:
        The names of the namespaces removed.

    Raises:
        NetnsPermissionError: without root.

    """
    require_net_admin()
    removed = []
    existing = set(list_namespaces())
    for name in sorted(existing):
        if not name.startswith(prefix):
            continue
        record = _read_owner_record(state_dir, name)
        if record is None or _owner_alive(record):
            continue
        delete_namespace(name, state_dir=state_dir)
        removed.append(name)
    if state_dir.is_dir():
        for path in state_dir.glob(f"{prefix}*.json"):
            name = path.stem
            record = _read_owner_record(state_dir, name)
            if name not in existing and (record is None or not _owner_alive(record)):
                with contextlib.suppress(FileNotFoundError):
                    path.unlink()
    return removed


# --------------------------------------------------------------------------- emulator client


class _EmulatorClient:
    """The parent's end of the emulator's line protocol (see link_emulator doc)."""

    def __init__(self, command: list[str], env: Mapping[str, str]) -> None:
        # Lives as long as the client; closed in stop().
        self._stderr = tempfile.TemporaryFile()  # noqa: SIM115
        self.process = subprocess.Popen(
            command,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self._stderr,
            env=dict(env),
            # Own session: a Ctrl-C meant for the orchestrator must not kill the
            # link before the orchestrator has stopped its nodes.
            start_new_session=True,
        )
        self._buffer = b""
        self._lock = threading.Lock()

    def stderr_text(self) -> str:
        self._stderr.seek(0)
        return self._stderr.read().decode(errors="replace")

    def read_line(self, timeout_s: float) -> str | None:
        """Next stdout line, or None on timeout or EOF."""
        stdout = self.process.stdout
        if stdout is None:
            return None
        fd = stdout.fileno()
        deadline = time.monotonic() + timeout_s
        while b"\n" not in self._buffer:
            remaining_s = deadline - time.monotonic()
            if remaining_s <= 0:
                return None
            ready, _, _ = select.select([fd], [], [], remaining_s)
            if not ready:
                return None
            chunk = os.read(fd, 65536)
            if not chunk:
                return None
            self._buffer += chunk
        line, self._buffer = self._buffer.split(b"\n", 1)
        return line.decode(errors="replace")

    def request(self, command: str, expect: str, timeout_s: float) -> str:
        """Send ``command`` and return the first reply line starting with ``expect``."""
        with self._lock:
            stdin = self.process.stdin
            try:
                if stdin is None:
                    raise BrokenPipeError("stdin of the emulator is closed")
                stdin.write(command.encode() + b"\n")
                stdin.flush()
            except (BrokenPipeError, OSError) as exc:
                raise NetnsError(
                    f"link emulator {command!r}", self.process.poll(), str(exc)
                ) from exc
            deadline = time.monotonic() + timeout_s
            while True:
                line = self.read_line(max(0.0, deadline - time.monotonic()))
                if line is None:
                    raise NetnsError(
                        f"link emulator {command!r}",
                        self.process.poll(),
                        f"no {expect!r} reply within {timeout_s} s; stderr: {self.stderr_text()}",
                    )
                if line.startswith(expect):
                    return line
                if line.startswith("ERR"):
                    raise NetnsError(f"link emulator {command!r}", None, line)

    def stop(self, timeout_s: float) -> dict[str, Any] | None:
        """Ask the emulator to quit; return its final counters (None if unavailable)."""
        stats = None
        if self.process.poll() is None:
            with contextlib.suppress(NetnsError):
                line = self.request("quit", "STATS ", timeout_s)
                stats = json.loads(line[len("STATS ") :])
        try:
            self.process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.process.terminate()
            try:
                self.process.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        for stream in (self.process.stdin, self.process.stdout):
            if stream is not None:
                with contextlib.suppress(OSError):
                    stream.close()
        self._stderr.close()
        return stats


# --------------------------------------------------------------------------- hosts


def _check_hosts(hosts: Mapping[str, str]) -> dict[str, ipaddress.IPv4Interface]:
    """Validate host names and addresses; return the parsed interfaces."""
    if not 1 <= len(hosts) <= 2:
        raise HostTopologyError(
            hosts, f"{len(hosts)} hosts given: the emulated link joins exactly two hosts"
        )
    parsed: dict[str, ipaddress.IPv4Interface] = {}
    for host, address in hosts.items():
        if not _NAME_RE.match(host):
            raise HostTopologyError(hosts, f"host name {host!r} must match {_NAME_RE.pattern}")
        if "/" not in address:
            raise HostTopologyError(hosts, f"address {address!r} of {host!r} needs a /prefix")
        try:
            interface = ipaddress.IPv4Interface(address)
        except ValueError as exc:
            raise HostTopologyError(hosts, f"address {address!r} of {host!r}: {exc}") from exc
        network = interface.network
        if network.prefixlen > 30 or interface.ip in (
            network.network_address,
            network.broadcast_address,
        ):
            raise HostTopologyError(
                hosts, f"address {address!r} of {host!r} is not a usable host address"
            )
        if not interface.ip.is_private or interface.ip.is_loopback or interface.ip.is_multicast:
            raise HostTopologyError(
                hosts, f"address {address!r} of {host!r} must be a private unicast address"
            )
        parsed[host] = interface
    if len(parsed) == 2:
        a, b = parsed.values()
        if a.network != b.network:
            raise HostTopologyError(hosts, "both hosts need addresses in the same subnet")
        if a.ip == b.ip:
            raise HostTopologyError(hosts, "the two hosts need different addresses")
    return parsed


def default_addresses(hosts: tuple[str, ...] | list[str], subnet: int) -> dict[str, str]:
    """Addresses ``10.231.<subnet>.<i+1>/24`` for ``hosts``, for callers that have none."""
    if not 0 <= subnet <= 255:
        raise ValueError(f"subnet must be in [0, 255], got {subnet}")
    return {host: f"10.231.{subnet}.{i + 1}/24" for i, host in enumerate(hosts)}


class EmulatedHosts:
    """Network namespaces for one or two hosts, linked through the user-space emulator.

    Use as a context manager: entering creates the namespaces and the link
    (everything created so far is removed again if a step fails), leaving
    removes them, also on exceptions; :meth:`close` is idempotent.

    Args:
        run_id: distinguishes parallel runs (``[A-Za-z0-9_]{1,32}``).
        hosts: host name -> ``address/prefix``, e.g.
            ``{"master": "10.231.7.1/24", "slave": "10.231.7.2/24"}``; the
            first host is side A (``FORWARD`` in the profile is A -> B).
        profile: the link profile; None = an ideal link. Must be None for
            one host (no link).
        seed: seed of the link model's random choices (>= 0).
        prefix: namespace name prefix (``[A-Za-z0-9_]{1,16}``).
        state_dir: where owner records are kept.
        startup_timeout_s: how long the emulator may take to report ready.
        control_timeout_s: how long a control request may take.
        kill_processes: on exit, terminate processes still left in the
            namespaces (they would keep a deleted namespace alive).

    """

    def __init__(
        self,
        run_id: str,
        hosts: Mapping[str, str],
        profile: LinkProfile | None = None,
        seed: int = 0,
        *,
        prefix: str = DEFAULT_PREFIX,
        state_dir: Path = STATE_DIR,
        startup_timeout_s: float = 10.0,
        control_timeout_s: float = 5.0,
        kill_processes: bool = True,
    ) -> None:
        if not _NAME_RE.match(run_id):
            raise HostTopologyError(hosts, f"run_id {run_id!r} must match {_NAME_RE.pattern}")
        if not _PREFIX_RE.match(prefix):
            raise HostTopologyError(hosts, f"prefix {prefix!r} must match {_PREFIX_RE.pattern}")
        self._interfaces = _check_hosts(hosts)
        if len(hosts) == 1 and profile is not None:
            raise HostTopologyError(hosts, "a link profile needs two hosts")
        if seed < 0:
            raise ValueError(f"seed must be >= 0, got {seed}")
        self.run_id = run_id
        self.prefix = prefix
        self.hosts: dict[str, str] = dict(hosts)
        self.profile = profile if profile is not None or len(hosts) == 1 else ideal_profile()
        self.seed = seed
        self.state_dir = state_dir
        self.startup_timeout_s = startup_timeout_s
        self.control_timeout_s = control_timeout_s
        self.kill_processes = kill_processes
        self._created: list[str] = []
        self._emulator: _EmulatorClient | None = None
        self._final_stats: dict[str, Any] | None = None
        self._ready: dict[str, Any] | None = None
        self._entered = False
        self._closed = False

    # -- naming ---------------------------------------------------------------

    def _check_host(self, host: str) -> None:
        if host not in self.hosts:
            raise HostTopologyError(self.hosts, f"unknown host {host!r}")

    def netns_name(self, host: str) -> str:
        """Namespace name of ``host``."""
        self._check_host(host)
        return netns_name(self.run_id, host, self.prefix)

    def exec_prefix(self, host: str) -> list[str]:
        """Command prefix that runs a program inside ``host``'s namespace."""
        return ["ip", "netns", "exec", self.netns_name(host)]

    def address(self, host: str) -> str:
        """IPv4 address of ``host`` on the link (without the prefix length)."""
        self._check_host(host)
        return str(self._interfaces[host].ip)

    @property
    def emulator_pid(self) -> int | None:
        """Pid of the link emulator (for SIGUSR1/SIGUSR2), None without a running link."""
        return self._emulator.process.pid if self._emulator is not None else None

    @property
    def interface(self) -> str:
        """Name of the link interface inside each namespace."""
        return LINK_IFNAME

    # -- lifecycle ------------------------------------------------------------

    def __enter__(self) -> EmulatedHosts:
        if self._entered:
            raise NetnsError("EmulatedHosts.__enter__", None, "already entered once")
        require_net_admin()
        self._entered = True
        atexit.register(self.close)
        try:
            existing = set(list_namespaces())
            for host in self.hosts:
                name = self.netns_name(host)
                if name in existing:
                    raise NetnsError(
                        ["ip", "netns", "add", name],
                        None,
                        "namespace exists already (run id in use? see cleanup_stale())",
                    )
                create_namespace(name, run_id=self.run_id, host=host, state_dir=self.state_dir)
                self._created.append(name)
            if len(self.hosts) == 2:
                self._start_emulator()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        try:
            self.close()
        except TeleopError as cleanup_error:
            if exc is None:
                raise
            # Keep the original error; mention the failed clean-up on it.
            exc.add_note(f"EmulatedHosts clean-up also failed: {cleanup_error}")

    def close(self) -> None:
        """Stop the emulator and delete the namespaces; safe to call repeatedly."""
        if self._closed:
            return
        self._closed = True
        atexit.unregister(self.close)
        errors: list[TeleopError] = []
        if self._emulator is not None:
            self._final_stats = self._emulator.stop(self.control_timeout_s)
            self._emulator = None
        for name in reversed(self._created):
            try:
                delete_namespace(name, state_dir=self.state_dir, kill_processes=self.kill_processes)
            except TeleopError as exc:
                errors.append(exc)
        self._created.clear()
        if errors:
            raise errors[0]

    def _start_emulator(self) -> None:
        profile = self.profile if self.profile is not None else ideal_profile()
        command = [
            sys.executable,
            "-m",
            "tablis_teleop.orchestrator.link_emulator",
            "--profile-json",
            json.dumps(profile.to_mapping()),
            "--seed",
            str(self.seed),
        ]
        for host, address in self.hosts.items():
            command += ["--side", host, self.netns_name(host), address]
        env = dict(os.environ)
        # The child must import this very package, installed or not.
        package_root = str(Path(tablis_teleop.__file__).resolve().parent.parent)
        env["PYTHONPATH"] = os.pathsep.join(
            p for p in (package_root, env.get("PYTHONPATH", "")) if p
        )
        try:
            self._emulator = _EmulatorClient(command, env)
        except OSError as exc:
            raise NetnsError(command[:3], None, str(exc)) from exc
        line = self._emulator.read_line(self.startup_timeout_s)
        if line is None or not line.startswith("READY "):
            process = self._emulator.process
            with contextlib.suppress(subprocess.TimeoutExpired):
                process.wait(timeout=1.0)
            raise NetnsError(
                "link emulator start-up",
                process.poll(),
                f"no READY line within {self.startup_timeout_s} s (got {line!r}); "
                f"stderr: {self._emulator.stderr_text()}",
            )
        self._ready = json.loads(line[len("READY ") :])

    # -- link control ---------------------------------------------------------

    def _client(self, operation: str) -> _EmulatorClient:
        if self._emulator is None:
            raise NetnsError(operation, None, "no running link (one host, or not entered/closed)")
        return self._emulator

    def link_stats(self) -> dict[str, Any]:
        """Counters of the link: per direction ``"<a>-><b>"`` frames forwarded/dropped etc.

        After the context has exited, the final counters (or {} when there
        was no link).
        """
        if self._emulator is None:
            return dict(self._final_stats or {})
        line = self._client("link_stats").request("stats", "STATS ", self.control_timeout_s)
        return json.loads(line[len("STATS ") :])

    def arm_link_schedule(self) -> dict[str, Any]:
        """Restart the profile's outage schedule now (its ``start_s`` count from this call).

        Returns the emulator's answer: ``{"outages": [[start, end], ...]}`` in
        emulator seconds.
        """
        line = self._client("arm_link_schedule").request("arm", "OK arm ", self.control_timeout_s)
        return json.loads(line[len("OK arm ") :])

    def cut_link(self) -> None:
        """Drop every frame, including those in flight, until :meth:`restore_link`.

        Returns once the emulator has applied the cut.
        """
        self._client("cut_link").request("cut", "OK cut", self.control_timeout_s)

    def restore_link(self) -> None:
        """End a cut: frames pass again with the profile's impairment."""
        self._client("restore_link").request("restore", "OK restore", self.control_timeout_s)
