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

The run goes on (18 s from readiness, ~21 s of sim time) through the whole
traversal: the left foot up onto the step, the left sole alone carrying the
robot while the right foot swings past the step's front edge, the left foot
down off the far side onto the floor, where its floor falls back to 0 on both
sides. Two settings make that hold, each from a run that failed without it:
(1) ``balance_assist.balance.step_reach_max_m=0.4``: with the 0.25 m reach the
left sole landed at x ≈ 0.35 m while the operator's foot, and the COM target
over it, went to ≈ 0.48-0.50 m. (2) ``swing_release_hysteresis_m=0.02``: land
a swing foot when the ZMP / extended DCM *leave* the stance foot (the thesis'
rule, as in the house-work test). And one fix, in the stabilizer: it took any
sole commanded 1 cm above the other for a swing foot, so the left sole on the
step was never a support foot, and in single support on it nothing balanced
the robot (it rolled over the sole's outer heel 1.7 s after the right foot
unloaded); it now reads the floor under each foot from /slave/floor_heights.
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
SIM_S = "18"
STEP_X_M = 0.48  # centre of the 0.5 m deep step: its front edge at x = 0.23 m
EDGE_X_M = STEP_X_M - 0.25
FAR_EDGE_X_M = STEP_X_M + 0.25
SOLE_BACK_M = 0.105  # Talos: sole frame to heel
SCENE = f'["step_x_m={STEP_X_M}", "step_y_m=0.3", "step_width_m=0.6"]'
SETS = (
    "humanoid_sim.scene=unknown_step", f"humanoid_sim.scene_parameters={SCENE}",
    "operator_tracker.tracker.countdown_s=1.5", "tablis_sim.intent_start_s=3.0",
    "tablis_sim.step_length_m=0.25", "tablis_sim.walk_lift_m=0.2",
    "tablis_sim.gait_period_s=6.4",
    "balance_assist.balance.step_reach_max_m=0.4",
    "balance_assist.balance.swing_release_hysteresis_m=0.02",
)  # fmt: skip
DETECTED_M = 0.03  # a latched floor above this is the step (the flat floor reads ~0)


def run_step(bag, *extra_sets: str) -> tuple[Recording, str]:
    """bilateral_local on the step, SIM_S s of sim time from readiness, recorded; with FK."""
    return run_local_recorded(bag, SIM_S, (*SETS, *extra_sets))


def step_numbers(rec: Recording) -> dict[str, float]:
    """Detection, master floor and traversal numbers of the left foot's step (sim s, m).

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
    # speed in the 0.2 s before it (FK); then the left sole alone on the step (right
    # Fz < 20 N, its floor latched on the step) and where the feet went after.
    t_s = rec.col("/slave/sensors", "t_s")
    fz_l = rec.col("/slave/sensors", "left_foot_force_n")[:, 2]
    fz_r = rec.col("/slave/sensors", "right_foot_force_n")[:, 2]
    swing = np.flatnonzero((fz_l < 20.0) & (t_s < t_detect_s))
    after = np.flatnonzero((fz_l >= 20.0) & (t_s > t_s[swing[-1]])) if swing.size else []
    t_touch_s = float(t_s[after[0]]) if len(after) else float("nan")
    tm, frames = rec.motion.t_s, rec.motion.frames_m
    z = frames["left_foot"][:, 2]
    window = (tm > t_touch_s - 0.2) & (tm <= t_touch_s)
    v = np.gradient(z, tm)
    landing_mps = float(-v[window].min()) if window.sum() > 2 else float("nan")
    floor_at_sensor = np.interp(t_s, t_fh, left_fh)
    alone = (t_s > t_detect_s) & (fz_l > 300.0) & (fz_r < 20.0) & (floor_at_sensor > DETECTED_M)
    t_alone = t_s[alone]
    mid = np.searchsorted(tm, float(np.median(t_alone))) if t_alone.size else 0
    t_end_alone = float(t_alone[-1]) if t_alone.size else float("inf")
    right_down = np.flatnonzero((t_s > t_end_alone) & (fz_r > 100.0))
    landed = np.searchsorted(tm, t_s[right_down[0]]) if right_down.size else 0
    # Master: the left pedal's last lift-off before its floor rose, the floor then, its
    # highest value after.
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
        "left_single_support_s": float(t_alone.size * np.median(np.diff(t_s))),
        "slave_left_x_on_step_m": float(frames["left_foot"][mid, 0]),
        "slave_left_z_on_step_m": float(z[mid]),
        "slave_right_landed": float(right_down.size > 0),
        "slave_right_x_landed_m": float(frames["right_foot"][min(landed, len(tm) - 1), 0]),
        "slave_left_x_end_m": float(frames["left_foot"][-1, 0]),
        "slave_left_z_end_m": float(z[-1]),
        "master_t_liftoff_s": float(t_m[liftoffs[-1]]) if liftoffs.size else float("nan"),
        "master_left_at_liftoff_m": float(master_left[liftoffs[-1]]) if liftoffs.size else float("nan"),
        "master_t_rise_s": t_rise_s,
        "master_left_max_m": float(master_left.max()),
        "master_left_end_m": float(master_left[-1]),
        "master_right_max_abs_m": float(np.abs(rec.col("/master/state", "right_floor_height_m")).max()),
        "left_foot_z_lag_s": float(lag.lag_s) if lag is not None else float("nan"),
    }  # fmt: skip


def _print(label: str, n: dict[str, float]) -> None:
    print(f"\n{label}: " + ", ".join(f"{k} {v:.4f}" for k, v in n.items()))


def assert_traversed(rec: Recording) -> dict[str, float]:
    """The test's checks on one recording (also usable on a kept bag); its numbers."""
    falls = falls_metrics(rec)
    assert falls["available"] and falls["fallen"] is False, falls
    # Upright, not merely "not fallen yet" (runs: 0.14 rad at most, in the step down).
    assert falls["max_torso_tilt_rad"] < 0.2, falls
    n = step_numbers(rec)
    _print("unknown step", {**n, "max_torso_tilt_rad": falls["max_torso_tilt_rad"]})
    # The detector latched the step's height under the left foot.
    assert abs(n["detected_m"] - STEP_HEIGHT_M) < 0.01, n
    # The left sole alone carried the robot on the step for a whole right swing, flat on
    # it (FK), its heel at most 4 cm over the front edge: >= 80 % of the 0.21 m sole on it.
    assert n["left_single_support_s"] > 1.0, n
    assert abs(n["slave_left_z_on_step_m"] - STEP_HEIGHT_M) < 0.01, n
    assert n["slave_left_x_on_step_m"] - SOLE_BACK_M > EDGE_X_M - 0.04, n
    # The right foot then landed (> 100 N) with its heel past the step's front edge.
    assert n["slave_right_landed"] == 1.0, n
    assert n["slave_right_x_landed_m"] - SOLE_BACK_M > EDGE_X_M, n
    # The left foot came down off the far side: heel past the far edge, on the floor,
    # whose height the detector and then the master's floor reset to 0.
    assert n["slave_left_x_end_m"] - SOLE_BACK_M > FAR_EDGE_X_M, n
    assert abs(n["slave_left_z_end_m"]) < 0.01, n
    assert abs(n["detected_last_m"]) < 0.01, n
    # The master: its left floor was flat when the operator lifted that pedal, rose to
    # the detected height, and is back at the floor at the end (its own clock).
    assert n["master_left_at_liftoff_m"] < 0.001, n
    assert abs(n["master_left_max_m"] - STEP_HEIGHT_M) < 0.01, n
    assert abs(n["master_left_end_m"]) < 0.01, n
    # The right foot walked on the flat floor: its floor stays at 0 on both sides.
    assert n["right_max_abs_m"] < 0.005, n
    assert n["master_right_max_abs_m"] < 0.005, n
    return n


@pytest.mark.timeout(1800)  # ~3 min on an idle 2-core machine; far longer when loaded
def test_the_robot_steps_up_onto_the_unknown_step_and_off_it(tmp_path):
    rec, _ = run_step(tmp_path / "bag")
    assert_traversed(rec)
