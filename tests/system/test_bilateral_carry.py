"""Dual-arm carry through bilateral_local (thesis 6.4, issue 8): grasp and lift the 7 kg pallet.

``teleop run --graph bilateral_local`` with the ``table_carry`` scene: the
virtual operator runs the ``carry`` intent (reach, hold, lift, hold it up),
humanoid_sim grasps the pallet at 5 s (fixed constraints), and a separate
process asks /teleop/set_mode for DUAL_ARM at 5.2 s of sim time
(``teleop mode DUAL_ARM --at-s``), so the task-oriented mode is
on from before the lift. The recording is read back with the benchmark's
:func:`carry_metrics`; asserted: the service accepted the request and the
recorded /teleop/mode has dual_arm on from before the lift to the end; no
fall; the hands carry the pallet's weight throughout (no drop) and lifted
it; the hand internal force's oscillation (std of its 0.1 s average) stays
below a tenth of the pallet's weight and does not grow (last third vs first
third, above a noise floor), from 2 s after the operator's lift to the
master's walk start 5 s after it (the orchestrator counts the duration from
readiness, so the run goes on a little into the walk: no fall is asserted
to its end). ``-s`` prints the numbers.
"""

from __future__ import annotations

import subprocess

import pytest
from system_helpers import TELEOP, assert_exact_lockstep, run_teleop, teleop_env

from tablis_teleop.benchmarks.bilateral_carry import (
    GRASP_AT_S,
    MODE_AT_S,
    carry_metrics,
    carry_sets,
    duration_for,
)

pytestmark = [pytest.mark.slow]


@pytest.mark.timeout(3600)  # ~2-3 min on an idle 2-core machine; lockstep stretches under load
def test_task_oriented_grasp_and_lift_of_the_pallet(tmp_path):
    # Both subprocesses on this test process' domain (tests/conftest.py).
    requester = subprocess.Popen(
        [str(TELEOP), "mode", "DUAL_ARM", "--at-s", str(MODE_AT_S), "--timeout-s", "3400"],
        env=teleop_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True, stdin=subprocess.DEVNULL,
    )  # fmt: skip
    bag = tmp_path / "bag"
    try:
        result = run_teleop(
            "run", "--graph", "bilateral_local", "--duration", f"{duration_for(0.0):g}",
            "--record", str(bag), "--readiness-timeout", "300",
            *carry_sets(), timeout_s=3400,
        )  # fmt: skip
        answer = requester.communicate(timeout=120)[0]
    finally:
        if requester.poll() is None:
            requester.kill()
    assert result.returncode == 0, result.stdout[-5000:] + result.stderr[-2000:]
    assert "grasped pallet at t = 5.0" in result.stdout, result.stdout[-3000:]
    assert_exact_lockstep(result.stdout)
    assert requester.returncode == 0 and "accepted=True dual_arm=True" in answer, answer

    m = carry_metrics(bag, until_walk=True)  # forces: lifted and held, before the walk
    print(m)
    check_task_oriented_carry(m)


def check_task_oriented_carry(m: dict) -> None:
    """The assertions on :func:`carry_metrics` of the run (see module docstring)."""
    # The mode service switched the task-oriented mode on before the lift, through the end.
    lift_start_s = m["operator_lift_s"][0]
    assert lift_start_s > GRASP_AT_S, m  # grasped before the operator lifts
    assert m["dual_arm_on_s"] is not None and GRASP_AT_S <= m["dual_arm_on_s"] < lift_start_s, m
    assert m["dual_arm_at_end"], m
    assert not m["fallen"], m
    # Standing while holding it: the pelvis stays over the feet (half a foot length; a
    # forward lean onto the table is no fall: the pallet on the table props the robot up).
    assert m["base_shift_m"] < 0.1, m
    # Carried: the hands hold the whole weight (no drop, nothing else holds it up) and lifted it.
    assert not m["dropped"], m
    assert abs(m["load_mean_n"] - m["weight_n"]) < 0.2 * m["weight_n"], m
    assert m["lift_m"] > 0.025, m  # the operator lifts 5 cm (scale 0.96, IK tracking)
    # Bounded, non-growing internal-force oscillation: the rigid pair does not fight itself.
    assert m["internal_std_n"] < 0.1 * m["weight_n"], m
    # (growth as a ratio explodes when the first third is perfectly still: a noise floor
    # of 1 % of the weight is allowed on top of doubling)
    assert m["std_last_third_n"] < 2.0 * m["std_first_third_n"] + 0.01 * m["weight_n"], m
