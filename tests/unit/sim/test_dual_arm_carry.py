"""Dual-arm carry (thesis 6.4): the task-oriented mode halves the pallet's internal-force swing."""

from __future__ import annotations

import numpy as np
import pytest

from sim.carry import CarryConfig, run_carry

# Two 5 s lockstep carries (~30 s wall each when idle); CI under load stretches them.
pytestmark = pytest.mark.timeout(900)


@pytest.fixture(scope="module")
def runs():
    return {mode: run_carry(CarryConfig(mode=mode, carry_s=4.0)) for mode in ("plain", "task")}


def test_the_pallet_is_carried_in_both_modes(runs):
    for result in runs.values():
        assert not result.fallen and not result.dropped
        assert len(result.t_s) == 2000  # the whole 4 s carry
        # The hands hold the whole 7 kg (the pallet is clear of the table).
        assert abs(float(np.mean(result.hand_load_n)) - 7.0 * 9.81) < 5.0
        assert not result.touching.any()


def test_task_oriented_mode_reduces_the_internal_force_oscillation(runs):
    plain, task = runs["plain"], runs["task"]
    print(f"internal force std plain {plain.internal_std_n:.1f} N, task {task.internal_std_n:.1f} N;"
          f" peak {plain.internal_peak_n:.1f} / {task.internal_peak_n:.1f} N")  # fmt: skip
    assert task.internal_std_n < 0.75 * plain.internal_std_n
    assert task.internal_peak_n < plain.internal_peak_n
    assert task.growth < 1.5  # bounded: no growing oscillation


def test_bad_mode_is_refused():
    with pytest.raises(ValueError, match="mode"):
        CarryConfig(mode="both")
