"""Issue 18: only the operator moves the robot, and ESTOP stops both sides.

One ``bilateral_two_host`` run (two emulated hosts, nominal link, the walk
from 3 s of sim time), recorded, with two things done to it from outside:

* a **rogue** without the key (``rogue_publisher.py``) runs inside the master's
  namespace (the emulated link has no third host) with discovery on the
  link, from readiness to the end: it publishes a MasterState with the left
  hand 8.7 m up and unsigned, forged and replayed frames on the master
  gateway's link topics. None of it may reach the robot: the slave gateway
  counts each kind, accepts no more frames than the master gateway sent, and
  no tracker target goes near 8.7 m. (Being in the master's namespace, the
  rogue also reaches the master host's own DDS — the master bag records its
  MasterStates; a process on a host is inside that host's trust boundary.);
* **ESTOP** at 5 s of sim time (``teleop mode ESTOP --at-s 5`` on the master
  host: its gateway signs the request across the link), released by an
  explicit HOLD at 7 s asked on the slave host: from within two control cycles
  of the request the stabilizer holds (mode HOLDING) and the master's
  feedback torque is zero, until the release; the robot does not fall.

``-s`` prints the numbers.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from system_helpers import TELEOP, OutputReader, assert_exact_lockstep, requires_root, teleop_env

from tablis_teleop.analysis.bags import read_topics
from tablis_teleop.analysis.metrics import falls_metrics
from tablis_teleop.analysis.recording import load_recording
from tablis_teleop.conversions import ns_from_time
from tablis_teleop.core.stabilizer.types import StabilizerMode

pytestmark = [pytest.mark.slow, pytest.mark.netns, requires_root]

RUN_S = 9.0
ESTOP_AT_S, RELEASE_AT_S = 5.0, 7.0
ROGUE = Path(__file__).with_name("rogue_publisher.py")
SETS = (
    "--set",
    "operator_tracker.tracker.countdown_s=1.5",
    "--set",
    "tablis_sim.intent_start_s=3.0",
)
# The request reaches the stages in wall time (a service call, then /teleop/mode across the
# link); two 2 ms slave cycles (and two 1 ms master cycles) of sim time, with slack for the
# sims stepping while the message travels.
REACTION_S = 0.01
_HOSTS_RE = re.compile(r"hosts up: master \((\S+), [^)]*\), slave \((\S+), ")


def _ns_env(domain: str, discovery: str) -> dict[str, str]:
    return teleop_env(
        ROS_DOMAIN_ID=domain,
        ROS_AUTOMATIC_DISCOVERY_RANGE=discovery,
        FASTDDS_BUILTIN_TRANSPORTS="UDPv4",
    )


def _mode(ns: str, domain: str, mode: str, at_s: float) -> subprocess.Popen:
    return subprocess.Popen(
        [
            "ip",
            "netns",
            "exec",
            ns,
            str(TELEOP),
            "mode",
            mode,
            "--at-s",
            str(at_s),
            "--clock-topic",
            "/slave/clock",
            "--timeout-s",
            "1500",
        ],
        env=_ns_env(domain, "LOCALHOST"),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        stdin=subprocess.DEVNULL,
    )


@pytest.mark.timeout(2400)
def test_a_rogue_without_the_key_reaches_nothing_and_estop_stops_both_sides(tmp_path):
    bag = tmp_path / "bag"
    domain = os.environ["ROS_DOMAIN_ID"]
    run = OutputReader(
        subprocess.Popen(
            [
                str(TELEOP),
                "run",
                "--graph",
                "bilateral_two_host",
                "--duration",
                f"{RUN_S:g}",
                "--record",
                str(bag),
                "--readiness-timeout",
                "300",
                "--domain-id",
                domain,
                *SETS,
            ],
            env=teleop_env(),
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            stdin=subprocess.DEVNULL,
        )
    )
    run.wait_for("hosts up:", 120)
    master_ns, slave_ns = _HOSTS_RE.search(run.text()).groups()
    requests = [
        _mode(master_ns, domain, "ESTOP", ESTOP_AT_S),  # the operator's host: signed across
        _mode(slave_ns, domain, "HOLD", RELEASE_AT_S),
    ]
    run.wait_for("ready", 900)
    rogue = subprocess.Popen(
        ["ip", "netns", "exec", master_ns, sys.executable, str(ROGUE), "1200", "50"],
        env=_ns_env(domain, "SUBNET"),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        stdin=subprocess.DEVNULL,
    )
    assert run.proc.wait(timeout=2000) == 0, run.text()[-5000:]
    rogue.terminate()
    rogue.communicate(timeout=30)
    answers = [r.communicate(timeout=60)[0].strip() for r in requests]
    assert all(r.returncode == 0 for r in requests), answers
    stdout = run.text()
    rec = load_recording(bag)
    assert_exact_lockstep(stdout, rec)

    # --- the rogue reached nothing ---------------------------------------------------
    final = {m.host: m for _, _, _, m in read_topics(bag, ("/link/status",))}
    slave_gw, master_gw = final["slave"], final["master"]
    fields = ("accepted", "rejected_unsigned", "rejected_forged", "rejected_replayed")
    counts = {k: getattr(slave_gw, k) for k in (*fields, "rejected_too_old")}
    print("\nslave gateway:", counts, "master gateway sent:", master_gw.sent)
    assert slave_gw.rejected_unsigned > 100 and slave_gw.rejected_forged > 100, counts
    assert slave_gw.rejected_replayed > 100, counts
    # Every frame the slave accepted is one the master gateway sent (its last report can
    # be up to a status period old: ~1 s of the master's frames); the rogue sent ~10^5.
    assert 1000 < slave_gw.accepted <= master_gw.sent + 1000, counts
    # The rogue's 8.7 m hand never reached the slave's tracker output.
    hands_z = rec.col("/operator/targets", "left_hand")[:, 2]
    assert hands_z.size and np.max(hands_z) < 2.5

    # --- ESTOP on both sides ---------------------------------------------------------
    modes = [
        (ns_from_time(m.header.stamp) / 1e9, m.state)
        for _, _, _, m in read_topics(bag, ("/teleop/mode",))
    ]
    t_stop = next(t for t, s in modes if s == 5)
    t_release = next(t for t, s in modes if s == 4 and t > t_stop)
    assert ESTOP_AT_S <= t_stop < ESTOP_AT_S + 0.5 and t_release >= RELEASE_AT_S
    t_stab = rec.col("/slave/stabilizer_state", "t_s")
    mode = rec.col("/slave/stabilizer_state", "mode")
    during = (t_stab >= t_stop + REACTION_S) & (t_stab < t_release)
    assert during.sum() > 100 and np.all(mode[during] == StabilizerMode.HOLDING)
    assert np.any(mode[t_stab < t_stop] != StabilizerMode.HOLDING)
    t_hap = rec.col("/master/haptic_state", "t_s")
    feedback = rec.col("/master/haptic_state", "tau_feedback_nm")  # norm over the joints
    quiet = (t_hap >= t_stop + REACTION_S) & (t_hap < t_release)
    assert quiet.sum() > 50 and np.all(feedback[quiet] == 0.0)
    assert np.max(feedback[t_hap < t_stop]) > 1.0  # it was feeding back before
    falls = falls_metrics(rec)
    print("estop at", t_stop, "release", t_release, "falls", falls)
    assert falls["available"] and not falls["fallen"]
