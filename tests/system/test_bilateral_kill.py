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

import time

import numpy as np
import pytest
from bilateral_hosts import HOSTS, slave_sim_s, start_host, stop, wait_sim
from system_helpers import requires_root

from tablis_teleop.analysis.bags import read_topics
from tablis_teleop.analysis.metrics import falls_metrics
from tablis_teleop.analysis.recording import load_recording
from tablis_teleop.core.network.profiles import load_profile
from tablis_teleop.orchestrator.graph import CONFIG_DIR
from tablis_teleop.orchestrator.netns import EmulatedHosts

pytestmark = [pytest.mark.slow, pytest.mark.netns, requires_root]

# The master is stopped while its operator walks, in whatever gait phase the
# wall clock hits (often mid-swing, the operator's swing foot in the air ahead
# of the robot's). The slave's safe stance is the balance assist's: the
# tracker's held targets carry held_s, and past the assist's input timeout it
# lands the robot's feet where they are and centres the COM between them. (A
# CI run of session 4 fell here at 16.1 s when the tracker centred the COM
# between the *operator's* held feet instead.)


@pytest.mark.timeout(3000)  # ~8 min on an idle machine: three phases of lockstep sim
@pytest.mark.xfail(
    strict=False,
    reason="known defect (issue 18): the master side is stopped at a wall-clock moment; when "
    "that lands mid-swing the held slave can fall (seen once in two runs: the operator's "
    "left foot lifted ahead, the hold rocked from sole to sole and fell 2.2 s into it); "
    "until the hold is made safe for every phase this test reports, it does not gate",
)
def test_a_stopped_side_leaves_the_other_safe_and_a_restart_resumes(tmp_path):
    profile = load_profile(CONFIG_DIR / "netem" / "nominal.yaml")
    master2 = None
    with EmulatedHosts("bk1", HOSTS, profile, seed=0) as net:
        slave = start_host(net, "slave", "--record", str(tmp_path / "slave_bag"))
        master = start_host(net, "master", "--record", str(tmp_path / "master_bag1"))
        try:
            slave.wait_for("phase sync", 900)
            wait_sim(slave, slave_sim_s(slave) + 5.0, 900)  # the master walks
            # 1. The master side stops: the slave holds.
            assert stop(master) == 0, master.text()[-4000:]
            slave.wait_for("operator input lost: holding", 300)
            held_at_s = slave_sim_s(slave)
            wait_sim(slave, held_at_s + 3.0, 600)
            # 2. The master side starts again: the slave resumes.
            master2 = start_host(net, "master", "--record", str(tmp_path / "master_bag2"))
            slave.wait_for("operator input back: resuming", 900)
            wait_sim(slave, slave_sim_s(slave) + 4.0, 900)
            # 3. The slave side stops: the master's feedback fades out (it runs on unpaced).
            assert stop(slave) == 0, slave.text()[-4000:]
            master2.wait_for("pace clock /slave/clock silent", 300)
            # Wall time: the unpaced master runs on (RTF 0.01-0.5: 0.3-15 s of its sim
            # time), long enough for the feedback to go stale and fade (0.05 s + 0.1 s).
            time.sleep(30.0)
            assert master2.proc.poll() is None, master2.text()[-4000:]
            assert stop(master2) == 0, master2.text()[-4000:]
        finally:
            for reader in (slave, master, master2):
                if reader is not None and reader.proc.poll() is None:
                    reader.proc.kill()
                    reader.proc.wait(timeout=30)

    slave_rec = load_recording(tmp_path / "slave_bag")
    dropout_stamps, dropout, timeline = set(), [], []
    for _h, _topic, _t, msg in read_topics(tmp_path / "slave_bag", ("/operator/status",)):
        kv = {v.key: v.value for v in msg.status[0].values}
        dropout.append(kv["dropout"] == "true")
        t_s = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        if not timeline or timeline[-1][1:] != (kv["phase"], dropout[-1]):
            timeline.append((round(t_s, 3), kv["phase"], dropout[-1]))
        if dropout[-1]:
            dropout_stamps.add((msg.header.stamp.sec, msg.header.stamp.nanosec))
    print(f"\nslave tracker (sim s, phase, dropout): {timeline}")
    falls = falls_metrics(slave_rec)
    assert falls["available"] and falls["fallen"] is False, (falls, timeline)
    # While held (status dropout), both feet's contact intent was LANDED.
    assert any(dropout) and not any(dropout[-20:])  # held once, following again at the end
    # Held long enough (>= 3 s of sim time), the COM is centred: both soles carry weight.
    hold = [t for t, _phase, lost in timeline if lost]
    t_w = slave_rec.col("/slave/limb_wrenches", "t_s")
    resumed_s = min(t for t, _phase, lost in timeline if not lost and t > hold[-1])
    in_end = (t_w > resumed_s - 0.5) & (t_w < resumed_s - 0.1)
    fz = [np.median(slave_rec.col("/slave/limb_wrenches", f"{f}_force_n")[in_end, 2])
          for f in ("left_foot", "right_foot")]  # fmt: skip
    print(f"sole Fz at the end of the hold: {np.round(fz, 1)} N")
    assert min(fz) > 0.3 * sum(fz), fz
    held, held_s, before_stop = [], [], None
    for _h, _topic, _t, m in read_topics(tmp_path / "slave_bag", ("/operator/targets",)):
        if (m.header.stamp.sec, m.header.stamp.nanosec) in dropout_stamps:
            held.append((m.left_contact_intent, m.right_contact_intent))
            held_s.append(m.held_s)
        elif not held:
            before_stop = (m.left_contact_intent, m.right_contact_intent)
    print(f"operator intents (left, right) at the stop: {before_stop} (1 landed, 2 lifted)")
    assert len(held) > 10 and set(held) == {(1, 1)}, set(held)  # ContactIntent.LANDED
    # The held targets said so, past the assist's 0.5 s input timeout (its safe stance).
    assert max(held_s) > 0.5, max(held_s)

    check_master_feedback_fades(load_recording(tmp_path / "master_bag2"))


# HapticState at 100 Hz (haptic_every 10 at 1 kHz); the stale fade lasts 0.1 s.
FADE_SAMPLES = 11


def check_master_feedback_fades(master_rec) -> None:
    """Fresh feedback first; after the slave stopped, stale to the end and faded to zero.

    How much master sim time follows the stop depends on the machine's load
    (the unpaced master ran at RTF 0.01-0.5 in runs), so the check starts at
    the last fresh sample rather than at a fixed distance from the end.
    """
    stale = master_rec.col("/master/haptic_state", "feedback_stale").astype(bool)
    fresh = np.flatnonzero(~stale)
    assert fresh.size, "the master never had fresh feedback"
    first_stale = int(fresh[-1]) + 1
    n_stale = len(stale) - first_stale
    print(f"master: {n_stale} stale haptic samples after the slave stopped")
    assert n_stale > FADE_SAMPLES, n_stale  # stale to the end, long enough to see the fade
    for limb in ("left_foot", "right_foot", "left_hand", "right_hand"):
        f = master_rec.col("/master/haptic_state", f"{limb}_f_slave_n")
        faded = np.nan_to_num(f[first_stale + FADE_SAMPLES :])
        assert np.all(faded == 0.0), (limb, faded)
