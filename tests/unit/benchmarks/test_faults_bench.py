"""bench faults: the fault times, the deviation from the reference and the table (no runs)."""

from __future__ import annotations

import numpy as np
import pytest

from tablis_teleop.benchmarks.faults import deviation, fault_times, format_table

MS = 1_000_000


def _stream(values, start_ns=0, period_ns=2 * MS):
    return {start_ns + k * period_ns: np.array([v, -v]) for k, v in enumerate(values)}


def test_fault_times_are_seeded_inside_the_walk():
    a, b = fault_times(3, 12, 4.5, 7.0), fault_times(3, 12, 4.5, 7.0)
    assert a == b and a != fault_times(4, 12, 4.5, 7.0)
    assert all(4.5 <= t < 7.0 for t in a)
    assert all(round(t, 3) == t for t in a)


def test_an_identical_run_deviates_by_nothing():
    ref = _stream(np.linspace(0.0, 1.0, 500))
    dev = deviation(ref, dict(ref), 100 * 2 * MS)
    assert dev["max_difference"] == 0.0 and dev["first_difference_s"] is None
    assert dev["jump_ratio"] == pytest.approx(1.0) and dev["holes"] == 0


def test_a_jump_after_the_fault_is_measured_against_the_reference_steps():
    values = np.linspace(0.0, 1.0, 501)  # steps of 0.002
    ref = _stream(values)
    run = dict(ref)
    fault_ns = 200 * 2 * MS
    for stamp in list(run):
        if stamp >= fault_ns + 10 * 2 * MS:  # 10 steps after the fault: +0.05 and stays
            run[stamp] = run[stamp] + 0.05
    dev = deviation(ref, run, fault_ns)
    assert dev["max_difference"] == pytest.approx(0.05)
    assert dev["first_difference_s"] == pytest.approx((fault_ns + 20 * MS) / 1e9)
    assert dev["max_step_after"] == pytest.approx(0.052)
    assert dev["jump_ratio"] == pytest.approx(0.052 / 0.002)
    # Before the fault nothing counts: the same shift there is not seen.
    assert deviation(ref, run, fault_ns + 500 * 2 * MS)["common_after"] == 0


def test_holes_are_counted_in_periods():
    run = _stream(np.zeros(20))
    for k in (5, 6, 11):
        del run[k * 2 * MS]
    assert deviation(run, run, 0)["holes"] == 3


def test_the_table_has_a_row_per_run_and_names_failures():
    topics = ("/slave/joint_command", "/master/joint_torque_command")
    dev = {"max_difference": 0.0123, "jump_ratio": 1.5, "last_s": 9.0, "conflicting_repeats": 2}
    row = {
        "exit_code": 0,
        "fault_at_s": 5.25,
        "restarts": 1,
        "fallen": False,
        "readable_until_s": 9.0,
        **{t: dict(dev) for t in topics},
    }
    table = format_table({"kill ik_smoother": row, "kill x": {"error": "fault not injected"}})
    lines = table.splitlines()
    assert len(lines) == 4
    assert "kill ik_smoother @ 5.250 s | 0 | 1 | False | 3.75 | 0.0123 (1.50)" in lines[2]
    assert "| 4 | 9.00 |" in lines[2]
    assert "fault not injected" in lines[3]
