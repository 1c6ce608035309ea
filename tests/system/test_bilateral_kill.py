"""Two orchestrators (--only-host) run the bilateral graph; one side is stopped and restarted.

Issue 10's "killing one side's orchestrator makes the other side go to its
safe behaviour, and restarting it resumes", on the bilateral graph: the
master side stops → the slave's tracker drops out and holds with both feet
landed, without falling; the master side starts again → the tracker resumes
(the TABLIS source re-anchors the restarted master's odometry where the walk
left off); the slave side stops → the master runs on unpaced and its force
feedback fades to zero (the slave's wrenches went stale).
"""

from __future__ import annotations

import re
import signal
import subprocess
import time

import numpy as np
import pytest
from system_helpers import TELEOP, OutputReader, requires_root, teleop_env

from tablis_teleop.analysis.bags import read_topics
from tablis_teleop.analysis.metrics import falls_metrics
from tablis_teleop.analysis.recording import load_recording
from tablis_teleop.core.network.profiles import load_profile
from tablis_teleop.orchestrator.graph import CONFIG_DIR
from tablis_teleop.orchestrator.netns import EmulatedHosts

pytestmark = [pytest.mark.slow, pytest.mark.netns, requires_root]

HOSTS = {"master": "10.231.0.1/24", "slave": "10.231.0.2/24"}
SETS = ("--set", "operator_tracker.tracker.countdown_s=1.5",
        "--set", "tablis_sim.intent_start_s=3.0", "--set", "tablis_sim.pace_timeout_s=3.0")  # fmt: skip
_SIM_RE = re.compile(r"\[humanoid_sim\].*\bsim (\d+(?:\.\d+)?) s in ")


def _start(net: EmulatedHosts, host: str, *args: str) -> OutputReader:
    proc = subprocess.Popen(
        [*net.exec_prefix(host), str(TELEOP), "run", "--graph", "bilateral_two_host",
         "--only-host", host, "--duration", "0", "--readiness-timeout", "300", *SETS, *args],
        env=teleop_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        stdin=subprocess.DEVNULL,
    )  # fmt: skip
    return OutputReader(proc)


def _slave_sim_s(slave: OutputReader) -> float:
    """The slave sim's newest reported time (its 5 s wall-time progress lines)."""
    times = [float(m.group(1)) for line in list(slave.lines) if (m := _SIM_RE.search(line))]
    return times[-1] if times else 0.0


def _wait_sim(slave: OutputReader, t_s: float, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while _slave_sim_s(slave) < t_s:
        if time.monotonic() > deadline or slave.proc.poll() is not None:
            raise AssertionError(f"slave sim did not reach {t_s} s:\n" + slave.text()[-5000:])
        time.sleep(0.5)


def _stop(reader: OutputReader, timeout_s: float = 120.0) -> int:
    reader.proc.send_signal(signal.SIGINT)
    return reader.proc.wait(timeout=timeout_s)


@pytest.mark.timeout(3000)  # ~8 min on an idle machine: three phases of lockstep sim
def test_a_stopped_side_leaves_the_other_safe_and_a_restart_resumes(tmp_path):
    profile = load_profile(CONFIG_DIR / "netem" / "nominal.yaml")
    master2 = None
    with EmulatedHosts("bk1", HOSTS, profile, seed=0) as net:
        slave = _start(net, "slave", "--record", str(tmp_path / "slave_bag"))
        master = _start(net, "master", "--record", str(tmp_path / "master_bag1"))
        try:
            slave.wait_for("phase sync", 900)
            _wait_sim(slave, _slave_sim_s(slave) + 5.0, 900)  # the master walks
            # 1. The master side stops: the slave holds.
            assert _stop(master) == 0, master.text()[-4000:]
            slave.wait_for("operator input lost: holding", 300)
            held_at_s = _slave_sim_s(slave)
            _wait_sim(slave, held_at_s + 3.0, 600)
            # 2. The master side starts again: the slave resumes.
            master2 = _start(net, "master", "--record", str(tmp_path / "master_bag2"))
            slave.wait_for("operator input back: resuming", 900)
            _wait_sim(slave, _slave_sim_s(slave) + 4.0, 900)
            # 3. The slave side stops: the master's feedback fades out (it runs on unpaced).
            assert _stop(slave) == 0, slave.text()[-4000:]
            time.sleep(15.0)
            assert master2.proc.poll() is None, master2.text()[-4000:]
            assert _stop(master2) == 0, master2.text()[-4000:]
        finally:
            for reader in (slave, master, master2):
                if reader is not None and reader.proc.poll() is None:
                    reader.proc.kill()
                    reader.proc.wait(timeout=30)
    assert "pace clock /slave/clock silent" in master2.text(), master2.text()[-4000:]

    slave_rec = load_recording(tmp_path / "slave_bag")
    falls = falls_metrics(slave_rec)
    assert falls["available"] and falls["fallen"] is False, falls
    # While held (status dropout), both feet's contact intent was LANDED.
    dropout_stamps, dropout = set(), []
    for _h, _topic, _t, msg in read_topics(tmp_path / "slave_bag", ("/operator/status",)):
        kv = {v.key: v.value for v in msg.status[0].values}
        dropout.append(kv["dropout"] == "true")
        if dropout[-1]:
            dropout_stamps.add((msg.header.stamp.sec, msg.header.stamp.nanosec))
    assert any(dropout) and not any(dropout[-20:])  # held once, following again at the end
    held = [
        (m.left_contact_intent, m.right_contact_intent)
        for _h, _topic, _t, m in read_topics(tmp_path / "slave_bag", ("/operator/targets",))
        if (m.header.stamp.sec, m.header.stamp.nanosec) in dropout_stamps
    ]
    assert len(held) > 10 and set(held) == {(1, 1)}, set(held)  # ContactIntent.LANDED

    master_rec = load_recording(tmp_path / "master_bag2")
    stale = master_rec.col("/master/haptic_state", "feedback_stale").astype(bool)
    assert not stale.all() and stale[-50:].all()  # fresh feedback first, stale at the end
    for limb in ("left_foot", "right_foot", "left_hand", "right_hand"):
        f = master_rec.col("/master/haptic_state", f"{limb}_f_slave_n")
        assert np.all(np.nan_to_num(f[-20:]) == 0.0), (limb, f[-20:])
