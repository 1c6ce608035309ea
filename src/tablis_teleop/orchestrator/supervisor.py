"""Node processes: start, prefix their logs, restart per policy, stop the tree.

Every line a node prints goes to ``RUN/logs/NAME.log``. On the terminal
(:class:`LogSink`) a node's lines show only with ``verbose``; without it the
terminal shows the orchestrator's messages, the nodes' warnings and errors,
their ``summary:`` lines, and the last lines of the log of a node that exits
with an error.

Each node runs as ``[ip netns exec NS] python -m MODULE --ros-args ...`` in
its own session (so a signal reaches it and anything it spawned), with
``PR_SET_PDEATHSIG`` so it dies with the orchestrator even after a SIGKILL.
Stopping is SIGINT, then SIGTERM, then SIGKILL, each after a timeout.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from tablis_teleop.orchestrator.graph import RestartPolicy

_PR_SET_PDEATHSIG = 1
_COLOURS = (36, 32, 33, 35, 34, 31, 96, 92, 93, 95, 94)
# Node lines shown on the terminal without verbose (rclpy prints "[WARN] text").
_ALWAYS_SHOWN = ("[WARN]", "[ERROR]", "[FATAL]")
FAILED_TAIL_LINES = 15


def shown_without_verbose(text: str) -> bool:
    """A node line worth the terminal by default: a warning, an error or a summary."""
    return text.startswith(_ALWAYS_SHOWN) or "summary:" in text


def _die_with_parent() -> None:
    libc = ctypes.CDLL("libc.so.6", use_errno=True)
    libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


class LogSink:
    """Writes prefixed lines to the terminal (coloured only on a TTY) and per-node files."""

    def __init__(self, log_dir: Path, stream: IO[str] | None = None,
                 verbose: bool = True) -> None:  # fmt: skip
        self.log_dir = log_dir
        self.stream = stream or sys.stdout
        self.verbose = verbose
        self.colour = self.stream.isatty() and os.environ.get("NO_COLOR") is None
        self.progress: object | None = None  # a RunProgress while one is shown
        self._lock = threading.Lock()
        self._width = 12
        log_dir.mkdir(parents=True, exist_ok=True)

    def register(self, name: str) -> None:
        """Widen the prefix column for ``name``."""
        self._width = max(self._width, len(name))

    def node_line(self, name: str, text: str, index: int = 0) -> None:
        """A line of node ``name``'s output: on the terminal if verbose or important."""
        if self.verbose or shown_without_verbose(text):
            self.line(name, text, index)

    def line(self, name: str, text: str, index: int = 0) -> None:
        """Print one line of ``name``'s output."""
        prefix = f"[{name}]".ljust(self._width + 2)
        if self.colour:
            prefix = f"\033[{_COLOURS[index % len(_COLOURS)]}m{prefix}\033[0m"
        with self._lock:
            if self.progress is not None and self.progress.print(f"{prefix} {text}"):
                return
            self.stream.write(f"{prefix} {text}\n")
            self.stream.flush()

    def info(self, text: str) -> None:
        """Print an orchestrator message."""
        self.line("teleop", text, index=-1)

    def failed_tail(self, name: str, index: int = 0) -> None:
        """Without verbose: the last lines of a failed node's log, so the cause shows."""
        if self.verbose:
            return
        path = self.log_dir / f"{name}.log"
        try:
            lines = path.read_text(errors="replace").splitlines()[-FAILED_TAIL_LINES:]
        except OSError:
            return
        self.info(f"last {len(lines)} lines of {path}:")
        for text in lines:
            self.line(name, text, index)


@dataclass
class ManagedProcess:
    """One supervised node process (see module docstring)."""

    name: str
    argv: Sequence[str]
    env: dict[str, str]
    restart: RestartPolicy
    sink: LogSink
    index: int = 0
    on_line: Callable[[str, str], bool] | None = None  # returns True to hide the line
    popen: subprocess.Popen | None = None
    restarts: int = 0
    exit_codes: list[int] = field(default_factory=list)
    next_start_s: float | None = None
    failed: bool = False
    finished: bool = False
    _threads: list[threading.Thread] = field(default_factory=list)

    def start(self) -> None:
        """Start (or restart) the process and its log pump."""
        log_file = (self.sink.log_dir / f"{self.name}.log").open("a")
        self.popen = subprocess.Popen(
            list(self.argv), env=self.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL, start_new_session=True, preexec_fn=_die_with_parent,
            text=True, bufsize=1,
        )  # fmt: skip
        thread = threading.Thread(target=self._pump, args=(self.popen, log_file), daemon=True)
        thread.start()
        self._threads.append(thread)
        self.next_start_s = None

    def _pump(self, popen: subprocess.Popen, log_file: IO[str]) -> None:
        assert popen.stdout is not None
        with log_file:
            for raw in popen.stdout:
                text = raw.rstrip("\n")
                log_file.write(text + "\n")
                if self.on_line is not None and self.on_line(self.name, text):
                    continue
                self.sink.node_line(self.name, text, self.index)

    @property
    def running(self) -> bool:
        """True while the process is alive."""
        return self.popen is not None and self.popen.poll() is None

    @property
    def pid(self) -> int | None:
        """Process id of the current incarnation."""
        return self.popen.pid if self.popen is not None else None

    def poll(self, now_s: float) -> None:
        """Notice an exit and apply the restart policy; start a due restart."""
        if self.next_start_s is not None and now_s >= self.next_start_s:
            self.sink.info(
                f"restarting {self.name} (restart {self.restarts}/{self.restart.max_restarts})"
            )
            self.start()
            return
        if self.popen is None or self.next_start_s is not None or self.failed or self.finished:
            return
        code = self.popen.poll()
        if code is None:
            return
        self.exit_codes.append(code)
        if code > 0:  # an error exit (not a signal: a killed node's last lines say nothing)
            self.join_logs()  # the pump drains the dead process' last lines first
            self.sink.failed_tail(self.name, self.index)
        wants_restart = self.restart.policy == "always" or (
            self.restart.policy == "on-failure" and code != 0
        )
        # Exit code 2 is a configuration error: starting again cannot help.
        if wants_restart and code != 2 and self.restarts < self.restart.max_restarts:
            delay_s = self.restart.backoff_s * (2**self.restarts)
            self.restarts += 1
            self.next_start_s = now_s + delay_s
            self.sink.info(f"{self.name} exited with code {code}; restarting in {delay_s:.2f} s "
                           f"(restart {self.restarts}/{self.restart.max_restarts})")  # fmt: skip
        elif code == 0:
            self.finished = True
            self.sink.info(f"{self.name} finished (exit code 0)")
        else:
            self.failed = True
            why = "configuration error" if code == 2 else f"exit code {code}"
            extra = "" if not wants_restart or code == 2 else ", no restarts left"
            self.sink.info(f"{self.name} failed ({why}{extra})")

    def signal(self, sig: int) -> None:
        """Send ``sig`` to the process group, ignoring a group already gone."""
        if self.popen is not None and self.popen.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.popen.pid, sig)

    def join_logs(self, timeout_s: float = 1.0) -> None:
        """Wait for the log pumps to drain."""
        for thread in self._threads:
            thread.join(timeout_s)


def stop_all(processes: Sequence[ManagedProcess], sink: LogSink,
             timeouts_s: tuple[float, float] = (5.0, 3.0)) -> None:  # fmt: skip
    """Stop ``processes`` (in the given order): SIGINT, then SIGTERM, then SIGKILL."""
    for p in processes:
        p.next_start_s = None
    for sig, timeout_s in ((signal.SIGINT, timeouts_s[0]), (signal.SIGTERM, timeouts_s[1])):
        alive = [p for p in processes if p.running]
        if not alive:
            break
        for p in alive:
            p.signal(sig)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and any(p.running for p in alive):
            time.sleep(0.02)
        still = [p.name for p in alive if p.running]
        if still:
            sink.info(f"still running after {signal.Signals(sig).name}: {', '.join(still)}")
    for p in processes:
        if p.running:
            p.signal(signal.SIGKILL)
            assert p.popen is not None
            p.popen.wait(2.0)
        p.join_logs()
