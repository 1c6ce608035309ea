"""The main job: ``teleop demo`` — TABLIS walks, the humanoid follows (thesis 6.2).

The default demo runs ``bilateral_two_host`` under the ``nominal`` link,
records both hosts and analyses the bag: exit 0, report and metrics written,
``metrics.json`` says no fall. The same bag is then read back here: no fall, the slave's feet walk forward
after the master's odometry, the delay probers measured both segments, the
master received the slave's wrenches, and the tracker used master samples
of the sim-time age the link gives them. ``-s`` prints the lags (thesis: foot height
≈ 2 s, hands 0.2-0.3 s).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from system_helpers import assert_exact_lockstep, requires_root, run_teleop

from tablis_teleop.analysis.bags import read_topics
from tablis_teleop.analysis.metrics import attach_motion, delay_metrics, falls_metrics
from tablis_teleop.analysis.recording import load_recording
from tablis_teleop.analysis.signals import compare
from tablis_teleop.core.kinematics.robot_model import load_robot

pytestmark = [pytest.mark.slow, pytest.mark.netns, requires_root]

# Sim time: the tracker's 5 s countdown and 1 s blend, the virtual operator
# stands until 9 s, then walks (0.1 m per 1.6 s step): ~9 s of walking in 18 s.
SIM_S = "18"


def _status_values(bag, key: str) -> np.ndarray:
    """``key`` of every /operator/status message (slave bag), as floats."""
    values = []
    for _host, _topic, _t, msg in read_topics(bag, ("/operator/status",)):
        kv = {v.key: v.value for v in msg.status[0].values}
        if key in kv:
            values.append(float(kv[key]))
    return np.asarray(values)


def _lag(rec, master_col: str, slave_effector: str, axis: slice) -> float | None:
    t_m = rec.col("/master/state", "t_s")
    x_m = rec.col("/master/state", master_col)[:, axis]
    t_s, frames = rec.motion.t_s, rec.motion.frames_m[slave_effector][:, axis]
    c = compare(t_m, x_m, t_s, frames)
    return None if c is None else c.lag_s


@pytest.mark.timeout(1800)  # ~4 min on an idle 2-core machine; lockstep stretches under load
def test_demo_bilateral_walk_across_the_nominal_link(tmp_path):
    out = tmp_path / "demo"
    result = run_teleop("demo", "--duration", SIM_S, "--out", str(out), timeout_s=1700)
    assert result.returncode == 0, result.stdout[-5000:] + result.stderr
    assert "s of sim time reached" in result.stdout
    bag = out / "bag-bilateral_two_host"
    report = bag / "analysis" / "report.html"
    assert f"report: {report}" in result.stdout, result.stdout[-3000:]
    assert report.stat().st_size > 10_000
    metrics = json.loads((bag / "analysis" / "metrics.json").read_text())
    assert metrics["falls"]["available"] and metrics["falls"]["fallen"] is False
    assert (bag / "master" / "metadata.yaml").is_file()
    assert (bag / "slave" / "metadata.yaml").is_file()

    rec = load_recording(bag)
    attach_motion(rec, load_robot("talos"))
    falls = falls_metrics(rec)
    assert falls["available"] and falls["fallen"] is False, falls
    assert rec.motion is not None, rec.motion_reason
    assert_exact_lockstep(result.stdout, rec)

    # The master walked: its odometry carried the feet forward in the world.
    master_lf = rec.col("/master/state", "left_foot")
    master_advance_m = master_lf[-1, 0] - master_lf[0, 0]
    assert master_advance_m > 0.2, master_advance_m
    # The slave's feet followed (scale 0.96, trailing, the last step maybe not yet).
    advances = {}
    for foot in ("left_foot", "right_foot"):
        x = rec.motion.frames_m[foot][:, 0]
        advances[foot] = float(x[-1] - x[0])
        assert advances[foot] > 0.1, advances
    # And they were lifted: the slave stepped, it did not slide.
    lift_m = max(np.ptp(rec.motion.frames_m[f][:, 2]) for f in ("left_foot", "right_foot"))
    assert lift_m > 0.02, lift_m

    # Delay probers: both segments measured. The link is in sim time, so the round trips
    # the control loops felt are exact: the master segment is local (the probe is seen in
    # the controller's 1 ms cycle of its stamp: 0 ms), the slave one crosses the nominal
    # link twice (1 ms each way, jitter 0.2 ms) and waits for the stabilizer's 2 ms cycle.
    delay = delay_metrics(rec)
    assert delay["available"] and delay["time"] == "sim", delay
    master_seg, slave_seg = delay["segments"]["master"], delay["segments"]["slave"]
    assert master_seg["count"] > 100 and slave_seg["count"] > 100
    assert master_seg["max_ms"] == 0.0, master_seg
    assert 2.0 < slave_seg["mean_ms"] < 4.0 and slave_seg["max_ms"] < 6.0, slave_seg
    assert master_seg["loss"] == 0.0 and slave_seg["loss"] == 0.0
    wall_slave = delay["wall_segments"]["slave"]  # the real DDS crossing, beside it
    assert wall_slave["count"] > 100 and wall_slave["mean_ms"] > 0.0

    # Force feedback path: the master saw the slave's foot wrenches (its weight on the soles).
    haptic_fz = np.abs(rec.col("/master/haptic_state", "left_foot_f_slave_n")[:, 2])
    assert np.nanmax(haptic_fz) > 50.0, np.nanmax(haptic_fz)

    # Sim-time age of the master sample at the tracker (slave time - master stamp): the
    # newest /master/state (every 2 ms) the 1 ms link has delivered by the cycle, 2 ms;
    # 4 ms only if a jitter draw passed 1 ms (5 sigma). Never from the future.
    age_s = _status_values(bag, "master_sample_age_s")
    age_s = age_s[np.isfinite(age_s)]
    assert len(age_s) > 20
    settled = age_s[len(age_s) // 2 :]
    assert age_s.min() >= 0.0, age_s.min()
    assert np.median(settled) == pytest.approx(0.002, abs=1e-9), np.median(settled)
    assert settled.max() <= 0.004 + 1e-9, settled.max()

    foot_lag = _lag(rec, "left_foot", "left_foot", slice(2, 3))
    hand_lag = _lag(rec, "left_hand", "left_hand", slice(0, 3))
    print(
        f"\nbilateral nominal: master advance {master_advance_m:.3f} m, slave feet "
        f"{advances['left_foot']:.3f} / {advances['right_foot']:.3f} m, max foot lift "
        f"{lift_m:.3f} m; foot-height lag master->slave {foot_lag} s (thesis ~2 s), "
        f"hand lag {hand_lag} s (thesis 0.2-0.3 s); delay master {master_seg['mean_ms']:.2f} ms, "
        f"slave {slave_seg['mean_ms']:.2f} ms (p99 {slave_seg['p99_ms']:.2f}); master sample "
        f"sim-time age median {np.median(settled) * 1e3:.1f} ms, max {settled.max() * 1e3:.1f} ms"
    )
