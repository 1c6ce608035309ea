"""Shared by the two-orchestrator bilateral tests: start, follow and stop one host's side."""

from __future__ import annotations

import re
import signal
import subprocess
import time

from system_helpers import TELEOP, OutputReader, shared_link_key, teleop_env

from tablis_teleop.orchestrator.netns import EmulatedHosts

HOSTS = {"master": "10.231.0.1/24", "slave": "10.231.0.2/24"}  # the graph's addresses
# pace_timeout_s (wall s): after that long without the slave clock the master runs on
# unpaced, so its controller sees the slave's wrenches go stale (tablis_sim doc).
SETS = ("--set", "operator_tracker.tracker.countdown_s=1.5",
        "--set", "tablis_sim.intent_start_s=3.0", "--set", "tablis_sim.pace_timeout_s=3.0")  # fmt: skip
_SIM_RE = re.compile(r"\[humanoid_sim\].*\bsim (\d+(?:\.\d+)?) s in ")


def start_host(net: EmulatedHosts, host: str, *args: str) -> OutputReader:
    """``teleop run --graph bilateral_two_host --only-host HOST`` inside HOST's namespace.

    The peer wait is 300 s, not the CLI's 30 s: on a loaded machine the other host's
    orchestrator took longer than 30 s to come up (an outage test failed so).
    """
    proc = subprocess.Popen(
        [*net.exec_prefix(host), str(TELEOP), "run", "--graph", "bilateral_two_host",
         "--only-host", host, "--duration", "0", "--readiness-timeout", "300",
         "--peer-timeout", "300", "--key", str(shared_link_key()), *SETS, *args],
        env=teleop_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        stdin=subprocess.DEVNULL,
    )  # fmt: skip
    return OutputReader(proc)


def slave_sim_s(slave: OutputReader) -> float:
    """The slave sim's newest reported time (its 5 s wall-time progress lines)."""
    times = [float(m.group(1)) for line in list(slave.lines) if (m := _SIM_RE.search(line))]
    return times[-1] if times else 0.0


def wait_sim(slave: OutputReader, t_s: float, timeout_s: float) -> None:
    """Block until the slave sim reports ``t_s``; fail with its log otherwise."""
    deadline = time.monotonic() + timeout_s
    while slave_sim_s(slave) < t_s:
        if time.monotonic() > deadline or slave.proc.poll() is not None:
            raise AssertionError(f"slave sim did not reach {t_s} s:\n" + slave.text()[-5000:])
        time.sleep(0.5)


def stop(reader: OutputReader, timeout_s: float = 120.0) -> int:
    """SIGINT one side's orchestrator and wait for its exit code."""
    reader.proc.send_signal(signal.SIGINT)
    return reader.proc.wait(timeout=timeout_s)
