"""Helpers for system tests: run ``bringup_scripts/teleop`` as a real subprocess."""

from __future__ import annotations

import atexit
import os
import subprocess
import threading
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
TELEOP = REPO / "bringup_scripts" / "teleop"
FIXTURES = Path(__file__).parent / "fixtures"


def teleop_env(**extra: str) -> dict[str, str]:
    """Environment of a teleop subprocess: loopback DDS, this test process' domain."""
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(FIXTURES), env.get("PYTHONPATH")]))
    env["NO_COLOR"] = "1"
    # Every node line in the output: the tests assert on what the nodes say.
    env["TABLIS_VERBOSE"] = "1"
    env.update(extra)
    return env


def shared_link_key() -> Path:
    """One link key file for this test process: both hosts of a per-host run must share it."""
    from tablis_teleop.link_key import write_new_key

    path = Path(os.environ.get("TMPDIR", "/tmp")) / f"tablis-test-link-{os.getpid()}.key"
    if not path.exists():
        write_new_key(path)
        atexit.register(path.unlink, missing_ok=True)  # a key does not outlive its tests
    return path


def run_teleop(*args: str, timeout_s: float = 120.0, **env: str) -> subprocess.CompletedProcess:
    """Run teleop to completion, capturing its output."""
    return subprocess.run(
        [str(TELEOP), *args], env=teleop_env(**env), capture_output=True, text=True,
        timeout=timeout_s, stdin=subprocess.DEVNULL,
    )  # fmt: skip


def processes_matching(text: str) -> list[str]:
    """Command lines of live processes containing ``text`` (our own run dirs are unique)."""
    out = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            cmdline = (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        if text in cmdline and str(os.getpid()) != proc.name:
            out.append(cmdline)
    return out


class OutputReader:
    """Collects a subprocess' stdout lines in a background thread."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.proc = proc
        self.lines: list[str] = []
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))

    def wait_for(self, needle: str, timeout_s: float) -> None:
        """Block until a line contains ``needle``; fail with the output so far."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if any(needle in line for line in list(self.lines)):
                return
            if self.proc.poll() is not None and not self._thread.is_alive():
                break
            time.sleep(0.05)
        raise AssertionError(f"{needle!r} not seen within {timeout_s} s; output:\n" + self.text())

    def text(self) -> str:
        """Everything read so far."""
        return "\n".join(self.lines)


requires_root = pytest.mark.skipif(
    os.geteuid() != 0, reason="needs root (CAP_NET_ADMIN) for network namespaces"
)


def run_local_recorded(bag, sim_s: str, sets) -> tuple:
    """Run bilateral_local for ``sim_s`` s of sim time from readiness, recorded to ``bag``.

    ``sets``: ``--set`` overrides. Returns the recording with the slave's FK attached and
    the run's stdout; fails with the run's output if it did not finish.
    """
    from tablis_teleop.analysis.metrics import attach_motion
    from tablis_teleop.analysis.recording import load_recording
    from tablis_teleop.core.kinematics.robot_model import load_robot

    args = [a for s in sets for a in ("--set", s)]
    result = run_teleop("run", "--graph", "bilateral_local", "--duration", sim_s,
                        "--record", str(bag), "--readiness-timeout", "300", *args,
                        timeout_s=1700)  # fmt: skip
    assert result.returncode == 0, result.stdout[-5000:] + result.stderr
    assert "s of sim time reached" in result.stdout, result.stdout[-3000:]
    rec = load_recording(bag)
    attach_motion(rec, load_robot("talos"))
    assert rec.motion is not None, rec.motion_reason
    assert_exact_lockstep(result.stdout, rec)
    return rec, result.stdout


def assert_exact_lockstep(stdout: str, rec=None) -> None:
    """Every stage of a lockstep run consumed exactly its inputs of each stamp.

    The humanoid sim's end-of-run summary says 0 stale commands and 0 overruns,
    and (when the run's recording ``rec`` is given) the nodes' own counters
    read 0: the sim's command timeouts, the stabilizer's command misses and
    stale holds.
    """
    import re

    from tablis_teleop.analysis.metrics import deadline_metrics

    summaries = re.findall(r"summary: .*?(\d+) stale commands, (\d+) overruns", stdout)
    assert summaries, "no humanoid_sim summary in the run's output"
    assert all(s == ("0", "0") for s in summaries), summaries
    if rec is None:
        return
    nodes = deadline_metrics(rec)["nodes"]
    zero = {"humanoid_sim": ("command_timeouts",),
            "slave_stabilizer": ("command_misses", "stale_holds")}  # fmt: skip
    for node, keys in zero.items():
        for key in keys:
            assert nodes[node][key] == 0, (node, key, nodes[node])


def link_part_ms(master: dict, slave: dict) -> float:
    """What the link adds to the slave segment's median round trip (ms).

    Summaries of the delay prober's two segments. The master segment is two
    local hops (boundary -> reflector -> boundary). The slave segment has the
    same two local hops on each host (boundary -> master gateway, slave gateway
    -> reflector, and back) plus two link crossings, each the profile's one-way
    delay and a gateway on either end. So slave - 2 x master is the link and
    its gateways, whatever one local hop costs on this machine.
    """
    return slave["p50_ms"] - 2.0 * master["p50_ms"]
