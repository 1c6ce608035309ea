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

The run's settings and ``step_numbers`` live in
:mod:`tablis_teleop.benchmarks.unknown_step`, whose bench runs the same
traversal with the unknown-terrain mode off and on.
"""

from __future__ import annotations

import pytest
from system_helpers import run_local_recorded

from tablis_teleop.analysis.metrics import falls_metrics
from tablis_teleop.analysis.recording import Recording
from tablis_teleop.benchmarks.unknown_step import (
    EDGE_X_M,
    FAR_EDGE_X_M,
    SETS,
    SIM_S,
    STEP_HEIGHT_M,
    step_numbers,
)
from tablis_teleop.core.kinematics.robot_model import (
    load_robot_config,
    resolve_robot_yaml,
    sole_box_m,
)

pytestmark = [pytest.mark.slow]

FLAT_FLOOR_M = 0.002  # the detector's flat-floor latch (exact lockstep run: 1.01 mm)


def run_step(bag, *extra_sets: str) -> tuple[Recording, str]:
    """bilateral_local on the step, SIM_S s of sim time from readiness, recorded; with FK."""
    return run_local_recorded(bag, SIM_S, (*SETS, *extra_sets))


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
    # it (FK), its heel at most 2 cm over the front edge: >= 90 % of the 0.21 m sole on it
    # (exact lockstep run: the heel 0.12 m past the edge, the whole sole on the step).
    assert n["left_single_support_s"] > 1.0, n
    assert abs(n["slave_left_z_on_step_m"] - STEP_HEIGHT_M) < 0.01, n
    sole_back_m = -sole_box_m(load_robot_config(resolve_robot_yaml(rec.robot)))[0]  # to the heel
    assert n["slave_left_x_on_step_m"] - sole_back_m > EDGE_X_M - 0.02, n
    # The right foot then landed (> 100 N) with its heel past the step's front edge.
    assert n["slave_right_landed"] == 1.0, n
    assert n["slave_right_x_landed_m"] - sole_back_m > EDGE_X_M, n
    # The left foot came down off the far side: heel past the far edge, on the floor,
    # whose height the detector and then the master's floor reset to 0.
    assert n["slave_left_x_end_m"] - sole_back_m > FAR_EDGE_X_M, n
    assert abs(n["slave_left_z_end_m"]) < 0.01, n
    assert abs(n["detected_last_m"]) < 0.01, n
    # The master: its left floor was flat when the operator lifted that pedal (within the
    # detector's few mm on the flat floor), rose to the detected height, and is back at the
    # floor at the end (its own clock).
    assert abs(n["master_left_at_liftoff_m"]) < FLAT_FLOOR_M, n
    assert abs(n["master_left_max_m"] - STEP_HEIGHT_M) < 0.01, n
    assert abs(n["master_left_end_m"]) < 0.01, n
    # The right foot walked on the flat floor: its floor stays at 0 on both sides.
    assert n["right_max_abs_m"] < FLAT_FLOOR_M, n
    assert n["master_right_max_abs_m"] < FLAT_FLOOR_M, n
    return n


@pytest.mark.timeout(1800)  # ~3 min on an idle 2-core machine; far longer when loaded
def test_the_robot_steps_up_onto_the_unknown_step_and_off_it(tmp_path):
    rec, _ = run_step(tmp_path / "bag")
    assert_traversed(rec)
