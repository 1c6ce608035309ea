"""Unknown step through the bilateral graph (thesis 6.3, Fig 6.6-6.7).

``bilateral_local`` runs with the ``unknown_step`` scene: the virtual
operator walks forward on the master's flat virtual floor, not knowing that
a 0.07 m step lies under the slave's left foot lane. The left foot's first
step lands on it; the slave's floor-height detector sees only what the
robot measures (encoders, IMU, foot forces) and sends the height over
/slave/floor_heights; the master's controller raises its virtual floor under
that foot, and the virtual operator (tablis_sim, following /master/state's
floor heights) then rests its foot on that raised floor. Checked from the
bag: no fall and upright, the left floor detected at 0.07 m ± 1 cm (ours is
rigid; the thesis read ≈ 0.1 m on a deflecting step), the left sole flat on
the step, the master's floor under the left pedal flat at its lift-off and
at the detected height at the end, the right foot's floor at 0 on both
sides. ``-s`` prints the numbers.

Why these settings. The step is 0.6 m wide at y = 0.3 m, so only the left
lane has it (feet at y = ±0.085 m, soles 0.13 m wide): with a step under
both lanes the right foot, which steps first, stands in front of the step's
edge and the left sole cannot land fully on it. The walk's step is 0.25 m
(balance_assist's 0.25 m reach clips the slave's to ~0.18 m ahead of the
stance foot): the sole is 0.21 m long and must pass from behind the edge to
fully on top. The slave's swing is flatter and later than the operator's:
balance_assist keeps the foot down until the COM is over the other foot,
and with the graph's 3.2 s gait cycle it lifts only when the operator's
pedal is already coming down, so the sole met the step with its heel 12 cm
behind the edge (the robot then tipped). A 6.4 s cycle and 0.2 m clearance
(``tablis_sim.walk_lift_m``) put the heel at the edge (0.23 m).

The run stops (9.5 s from readiness, ~12 s of sim time) after the master's
floor has risen and before the right foot lifts. Standing on the step foot
alone is not reliable yet. (1) Fixed: the operator's stance target stayed
at z = 0, pressing the pedal ~4.6 cm into the raised virtual floor (pedal
z ≈ 0.024 m, 230 N); tablis_sim now follows the floor (pedal ≈ 0.049 m over
0.068 m, ~95 N, as on the flat floor: -0.016 m, ~78 N; slave left target
0.063 m). A 14 s run still fell 0.5 s after the right sole left the floor:
(2) balance_assist's 0.25 m ``step_reach_max_m`` put the slave's left sole
at x ≈ 0.35 m while the operator's foot and its COM target went to ≈ 0.48-0.50 m,
so the COM ran past the left toe (forward fall). With
``balance_assist.balance.step_reach_max_m=0.4`` the sole lands at ≈ 0.45 m;
of three such runs one stood through the right foot's swing and landing
(left alone 2.7 s, tilt 0.08 rad), one fell 1.5 s after the right foot
landed, one tilted to 0.23 rad sideways (COM drifting left off the sole)
in single support.
"""

from __future__ import annotations

import numpy as np
import pytest
from system_helpers import run_local_recorded

from tablis_teleop.analysis.metrics import falls_metrics
from tablis_teleop.analysis.recording import Recording
from tablis_teleop.analysis.signals import compare

pytestmark = [pytest.mark.slow]

STEP_HEIGHT_M = 0.07
SIM_S = "9.5"
STEP_X_M = 0.48  # centre of the 0.5 m deep step: its front edge at x = 0.23 m
EDGE_X_M = STEP_X_M - 0.25
SOLE_BACK_M = 0.105  # Talos: sole frame to heel
SCENE = f'["step_x_m={STEP_X_M}", "step_y_m=0.3", "step_width_m=0.6"]'
SETS = (
    "humanoid_sim.scene=unknown_step", f"humanoid_sim.scene_parameters={SCENE}",
    "operator_tracker.tracker.countdown_s=1.5", "tablis_sim.intent_start_s=3.0",
    "tablis_sim.step_length_m=0.25", "tablis_sim.walk_lift_m=0.2",
    "tablis_sim.gait_period_s=6.4",
)  # fmt: skip
DETECTED_M = 0.03  # a latched floor above this is the step (the flat floor reads ~0)


def run_step(bag, *extra_sets: str) -> tuple[Recording, str]:
    """bilateral_local on the step, SIM_S s of sim time from readiness, recorded; with FK."""
    return run_local_recorded(bag, SIM_S, (*SETS, *extra_sets))


def step_numbers(rec: Recording) -> dict[str, float]:
    """Detection, master floor and landing numbers of the left foot's step up (sim s, m).

    Slave and master numbers are each taken on their own clock: the master
    trails the slave by a load-dependent amount, so their stamps are not
    compared with each other.
    """
    t_fh = rec.col("/slave/floor_heights", "t_s")
    left_fh = rec.col("/slave/floor_heights", "left_floor_height_m")
    on_step = np.flatnonzero(left_fh > DETECTED_M)
    assert on_step.size, f"left floor never above {DETECTED_M} m: max {left_fh.max():.4f}"
    i = on_step[0]
    t_detect_s = float(t_fh[i])
    # Slave: touch-down (left Fz back above 20 N after the swing), the sole's descent
    # speed in the 0.2 s before it (FK), and how long the left sole alone carried the
    # robot (right Fz < 20 N) on the step.
    t_s = rec.col("/slave/sensors", "t_s")
    fz_l = rec.col("/slave/sensors", "left_foot_force_n")[:, 2]
    fz_r = rec.col("/slave/sensors", "right_foot_force_n")[:, 2]
    swing = np.flatnonzero((fz_l < 20.0) & (t_s < t_detect_s))
    after = np.flatnonzero((fz_l >= 20.0) & (t_s > t_s[swing[-1]])) if swing.size else []
    t_touch_s = float(t_s[after[0]]) if len(after) else float("nan")
    tm, z = rec.motion.t_s, rec.motion.frames_m["left_foot"][:, 2]
    window = (tm > t_touch_s - 0.2) & (tm <= t_touch_s)
    v = np.gradient(z, tm)
    landing_mps = float(-v[window].min()) if window.sum() > 2 else float("nan")
    alone = (t_s > t_detect_s) & (fz_l > 300.0) & (fz_r < 20.0)
    # Master: the left pedal's last lift-off before its floor rose, and the floor then.
    t_m = rec.col("/master/state", "t_s")
    master_left = rec.col("/master/state", "left_floor_height_m")
    contact = rec.col("/master/state", "left_foot_contact").astype(bool)
    rose = np.flatnonzero(master_left > 0.001)
    t_rise_s = float(t_m[rose[0]]) if rose.size else float("inf")
    liftoffs = np.flatnonzero(contact[:-1] & ~contact[1:]) + 1
    liftoffs = liftoffs[t_m[liftoffs] < t_rise_s]
    lag = compare(t_m, rec.col("/master/state", "left_foot")[:, 2], tm, z)
    return {
        "t_detect_s": t_detect_s,
        "detected_m": float(left_fh[i]),
        "detected_last_m": float(left_fh[-1]),
        "right_max_abs_m": float(np.abs(rec.col("/slave/floor_heights", "right_floor_height_m")).max()),
        "t_touch_s": t_touch_s,
        "landing_mps": landing_mps,
        "left_single_support_s": float(np.count_nonzero(alone) * np.median(np.diff(t_s))),
        "slave_left_x_end_m": float(rec.motion.frames_m["left_foot"][-1, 0]),
        "slave_left_z_end_m": float(z[-1]),
        "master_t_liftoff_s": float(t_m[liftoffs[-1]]) if liftoffs.size else float("nan"),
        "master_left_at_liftoff_m": float(master_left[liftoffs[-1]]) if liftoffs.size else float("nan"),
        "master_t_rise_s": t_rise_s,
        "master_left_end_m": float(master_left[-1]),
        "master_right_max_abs_m": float(np.abs(rec.col("/master/state", "right_floor_height_m")).max()),
        "left_foot_z_lag_s": float(lag.lag_s) if lag is not None else float("nan"),
    }  # fmt: skip


def _print(label: str, n: dict[str, float]) -> None:
    print(f"\n{label}: " + ", ".join(f"{k} {v:.4f}" for k, v in n.items()))


def assert_stepped_up(rec: Recording) -> dict[str, float]:
    """The test's checks on one recording (also usable on a kept bag); its numbers."""
    falls = falls_metrics(rec)
    assert falls["available"] and falls["fallen"] is False, falls
    # Upright, not merely "not fallen yet" (a sole half over the edge tips the robot).
    assert falls["max_torso_tilt_rad"] < 0.1, falls
    n = step_numbers(rec)
    _print("unknown step", {**n, "max_torso_tilt_rad": falls["max_torso_tilt_rad"]})
    # The detector latched the step's height under the left foot, and kept it.
    assert abs(n["detected_m"] - STEP_HEIGHT_M) < 0.01, n
    assert abs(n["detected_last_m"] - STEP_HEIGHT_M) < 0.01, n
    # The left sole is flat on the step at the end (FK), its heel at most 4 cm over the
    # edge: >= 80 % of the 0.21 m sole on the step (runs: heel 0.2 to 2.7 cm over it).
    assert abs(n["slave_left_z_end_m"] - STEP_HEIGHT_M) < 0.01, n
    assert n["slave_left_x_end_m"] - SOLE_BACK_M > EDGE_X_M - 0.04, n
    # The master: its left floor was flat when the operator lifted that pedal, and
    # rose to the detected height afterwards (both on the master's clock).
    assert n["master_left_at_liftoff_m"] < 0.001, n
    assert abs(n["master_left_end_m"] - STEP_HEIGHT_M) < 0.01, n
    # The right foot walked on the flat floor: its floor stays at 0 on both sides.
    assert n["right_max_abs_m"] < 0.005, n
    assert n["master_right_max_abs_m"] < 0.005, n
    return n


@pytest.mark.timeout(1800)  # ~3 min on an idle 2-core machine; far longer when loaded
def test_left_foot_lands_on_the_step_and_the_master_floor_follows(tmp_path):
    rec, _ = run_step(tmp_path / "bag")
    assert_stepped_up(rec)
