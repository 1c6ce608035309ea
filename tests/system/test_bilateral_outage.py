"""Issue 8 "Bad input": the link between master and slave goes down, then comes back.

``bilateral_two_host`` (two emulated hosts, one orchestrator) with the shipped
``outage_2s`` profile: in a lockstep run the link lives in sim time, so the
outage is 2 s of the robot's time starting 12 s after sim t = 0, whatever
the machine's speed; during it no sample crosses either way. From the bag:

* the slave does not fall; while the tracker is in dropout both feet's
  contact intent is LANDED, and by the end of the hold the commanded
  (balance-assisted) and the actual feet are on the floor, both soles loaded
  (a foot in the air when the link went down is put down: the tracker holds
  its last target, the swing-foot logic lands it);
* the master's fed-back force fades to zero (stale feedback) with a bounded
  change per 1 kHz control cycle, and fades back in the same way;
* after the link returns the slave targets resume without a jump.

``-s`` prints the numbers.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from system_helpers import assert_exact_lockstep, requires_root, run_teleop

from tablis_teleop.analysis.bags import read_topics
from tablis_teleop.analysis.metrics import attach_motion, falls_metrics
from tablis_teleop.analysis.recording import load_recording
from tablis_teleop.core.kinematics.robot_model import load_robot
from tablis_teleop.core.network.profiles import Outage, load_profile
from tablis_teleop.orchestrator.graph import CONFIG_DIR

pytestmark = [pytest.mark.slow, pytest.mark.netns, requires_root]

RUN_S = 17.0  # sim s: the walk from ~6 s, the outage 12-14 s, 3 s after it

# Bounds. The master feeds back the shaped slave foot forces (~30-60 N for both feet
# while walking, spikes to ~500 N at impacts); the fade is a smoothstep over 0.1 s, at
# most 1.5 % of the force per 1 ms cycle (< 1 N). A step to zero would be the whole
# force in one cycle.
MAX_FEEDBACK_STEP_N = 10.0
FADE_WINDOW = 15  # haptic_state samples (100 Hz): 0.15 s
# The tracker blends back into following after a dropout; a jump would be the walk's
# progress during the outage (several cm) in one target sample.
MAX_TARGET_STEP_M = 0.02
FLOOR_TOL_M = 0.01
MIN_SOLE_FZ_N = 10.0
FEET = ("left_foot", "right_foot")


def _max_step_per_cycle(t_s: np.ndarray, x: np.ndarray, cycle_s: float) -> float:
    """Largest |x[k+1] - x[k]| divided by the control cycles between the samples."""
    dx = np.linalg.norm(np.diff(x, axis=0), axis=1)
    cycles = np.maximum(np.round(np.diff(t_s) / cycle_s), 1.0)
    return float(np.max(dx / cycles)) if len(dx) else 0.0


@pytest.mark.timeout(3000)
def test_link_outage_slave_holds_feedback_fades_both_resume_smoothly(tmp_path):
    shipped = load_profile(CONFIG_DIR / "netem" / "outage_2s.yaml")
    assert shipped.outages == (Outage(12.0, 2.0),)
    bag = tmp_path / "bag"
    result = run_teleop(
        "run",
        "--graph",
        "bilateral_two_host",
        "--link",
        "outage_2s",
        "--duration",
        f"{RUN_S:g}",
        "--record",
        str(bag),
        "--readiness-timeout",
        "300",
        timeout_s=2400,
    )
    output = result.stdout + result.stderr
    assert result.returncode == 0, output[-4000:]
    run = yaml.safe_load((bag / "run.yaml").read_text())
    assert run["link"]["time"] == "sim", run["link"]
    assert "operator input lost: holding" in output, output[-4000:]
    assert "operator input back: resuming" in output, output[-4000:]
    assert_exact_lockstep(output, load_recording(bag))
    check_bags(bag, bag)


def _interior_runs(flags: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) index of each run of True that touches neither end of ``flags``."""
    padded = np.concatenate(([False], flags, [False])).astype(int)
    starts = np.flatnonzero(np.diff(padded) == 1)
    ends = np.flatnonzero(np.diff(padded) == -1) - 1
    return [(a, b) for a, b in zip(starts, ends, strict=True) if a > 0 and b < len(flags) - 1]


def check_bags(slave_bag, master_bag) -> None:
    """The assertions on the two bags (see the module doc); prints the numbers."""
    # Slave: no fall; while in dropout the feet are held landed on the floor. Dropouts at
    # the ends are start-up (no master yet) and the stop (the master side stops first).
    slave_rec = load_recording(slave_bag)
    falls = falls_metrics(slave_rec)
    assert falls["available"] and falls["fallen"] is False, falls
    status_t, dropout = [], []
    for _h, _topic, _t, msg in read_topics(slave_bag, ("/operator/status",)):
        kv = {v.key: v.value for v in msg.status[0].values}
        status_t.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
        dropout.append(kv["dropout"] == "true")
    status_t, dropout = np.asarray(status_t), np.asarray(dropout)
    runs = _interior_runs(dropout)
    assert len(runs) == 1, (runs, dropout)  # exactly one dropout: the outage
    # Dropout from the first to the last dropout status (10 Hz); following again by the next.
    lost_s, held_until_s = status_t[runs[0][0]], status_t[runs[0][1]]
    back_s = status_t[runs[0][1] + 1]
    targets = [
        (m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m.left_contact_intent,
         m.right_contact_intent)
        for _h, _topic, _t, m in read_topics(slave_bag, ("/operator/targets",))
    ]  # fmt: skip
    held = [row for row in targets if lost_s <= row[0] <= held_until_s]
    assert len(held) > 10 and {(r[1], r[2]) for r in held} == {(1, 1)}  # LANDED, LANDED
    # Double support at the end of the hold: the commanded (assisted) feet and the
    # actual ones (FK) are on the floor, and both soles carry weight.
    attach_motion(slave_rec, load_robot("talos"))
    assert slave_rec.motion is not None, slave_rec.motion_reason
    end_of_hold = (held_until_s - 0.2, held_until_s)
    heights = {}
    for name, t_s, frames in (
        ("commanded", slave_rec.col("/slave/assisted_targets", "t_s"),
         {f: slave_rec.col("/slave/assisted_targets", f) for f in FEET}),
        ("actual", slave_rec.motion.t_s, slave_rec.motion.frames_m),
    ):  # fmt: skip
        before = t_s < lost_s
        in_end = (t_s >= end_of_hold[0]) & (t_s <= end_of_hold[1])
        assert in_end.any(), name
        floor_z = min(float(frames[f][before, 2].min()) for f in FEET)
        heights[name] = max(float(frames[f][in_end, 2].max()) - floor_z for f in FEET)
        assert heights[name] < FLOOR_TOL_M, (name, heights)
    t_w = slave_rec.col("/slave/limb_wrenches", "t_s")
    in_end = (t_w >= end_of_hold[0]) & (t_w <= end_of_hold[1])
    sole_fz_n = {f: float(np.median(slave_rec.col("/slave/limb_wrenches", f"{f}_force_n")
                                    [in_end, 2])) for f in FEET}  # fmt: skip
    assert min(sole_fz_n.values()) > MIN_SOLE_FZ_N, sole_fz_n

    # Slave targets after the link returns: bounded change per target sample.
    t_targets = slave_rec.col("/operator/targets", "t_s")
    window = (t_targets >= back_s - 0.1) & (t_targets <= back_s + 2.0)
    target_steps = {}
    for effector in ("left_foot", "right_foot", "left_hand", "right_hand"):
        x = slave_rec.col("/operator/targets", effector)[window]
        target_steps[effector] = float(np.max(np.linalg.norm(np.diff(x, axis=0), axis=1)))
    assert max(target_steps.values()) < MAX_TARGET_STEP_M, target_steps

    # Master: the fed-back force fades to zero while stale, and back in, without a step.
    master_rec = load_recording(master_bag)
    t_m = master_rec.col("/master/haptic_state", "t_s")
    stale = master_rec.col("/master/haptic_state", "feedback_stale").astype(bool)
    stale_runs = _interior_runs(stale)
    assert len(stale_runs) == 1, (stale_runs, stale[-50:])  # stale once, fresh again after
    first, last = stale_runs[0]
    forces = {limb: np.nan_to_num(master_rec.col("/master/haptic_state", f"{limb}_f_slave_n"))
              for limb in ("left_foot", "right_foot", "left_hand", "right_hand")}  # fmt: skip
    feet_n = forces["left_foot"] + forces["right_foot"]
    # Medians over ~1-2 s (haptic_state at 100 Hz): the shaped force has impact spikes.
    pre_n = float(np.median(np.linalg.norm(feet_n[max(first - 100, 0) : first], axis=1)))
    assert pre_n > 10.0, pre_n  # there was a force to fade
    mid = (first + last) // 2
    assert np.all(np.linalg.norm(feet_n[mid - 5 : mid + 5], axis=1) == 0.0)  # faded to zero
    after_n = float(np.median(np.linalg.norm(feet_n[last + 20 : last + 220], axis=1)))
    assert after_n > 0.5 * pre_n, (after_n, pre_n)  # and back
    steps = {}
    # The fades: from the last fresh sample through the outage, and from the outage
    # through FADE_WINDOW samples after the first fresh one (the fade lasts 0.1 s).
    for name, part in (("fade out", slice(first - 1, mid)),
                       ("fade in", slice(mid, min(last + 1 + FADE_WINDOW, len(t_m))))):  # fmt: skip
        steps[name] = max(_max_step_per_cycle(t_m[part], f[part], 1e-3) for f in forces.values())
        assert steps[name] < MAX_FEEDBACK_STEP_N, (name, steps)

    print(
        f"\nlink outage: slave dropout "
        f"{back_s - lost_s:.2f} s sim ({lost_s:.2f}-{back_s:.2f} s), feet at the end of the "
        f"hold: commanded {heights['commanded'] * 1e3:.1f} mm, actual "
        f"{heights['actual'] * 1e3:.1f} mm above the floor, sole Fz "
        + ", ".join(f"{f} {v:.0f} N" for f, v in sole_fz_n.items())
        + "; no fall; target max step after return "
        + ", ".join(f"{e} {v * 1e3:.1f} mm" for e, v in target_steps.items())
        + f"; master feet feedback before {pre_n:.1f} N, after {after_n:.1f} N, stale "
        f"{t_m[last] - t_m[first]:.2f} s sim, "
        f"max step per 1 ms cycle: fade out {steps['fade out']:.2f} N, "
        f"fade in {steps['fade in']:.2f} N"
    )
