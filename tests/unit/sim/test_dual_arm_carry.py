"""Dual-arm carry (thesis 6.4): plain vs task-oriented hand targets on a rigidly held pallet.

What is measured: the pallet's internal force (the hands pulling it apart or
squeezing it). Its swing in these runs is made by the carry's operator model:
each hand's target arrives through its own drifting delay (plus 1 mm of white
noise per hand), so the two targets disagree about where the pallet is and the
plain mode fights that out through the rigid object. The task-oriented mode
commands a rigid pair that follows the mean of the two targets. So the tests
check the mechanism, not only the contrast: with one shared delay for both
hands (noise unchanged) the two modes do the same; with independent delays the
plain mode's internal force grows and the task mode's stays at the shared-delay
level.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sim.carry import CarryConfig, CarryResult, run_carry

# Two 5 s and two 3 s lockstep carries (~10-15 s wall each when idle); CI under load
# stretches them.
pytestmark = pytest.mark.timeout(900)
# Why the contrast needs the hands' targets to be delayed differently, and why those delays
# are not the link's: the task-oriented mode removes the hands' disagreement, so targets that
# agree give it nothing to remove (the shared-delay runs below show the modes then do the
# same). The link (core/network, config/netem) cannot make the hands disagree: both grips
# cross it in one message (MasterState has left_hand and right_hand), delayed alike. What
# delays them differently is the carry's operator model (sim/carry.py: the operator-to-robot
# hand lag drifting per hand within CarryConfig's delay range); the default runs use it as it
# is, and the shared delay is the middle of that range, not a number of the test's own.
_DEFAULT = CarryConfig()
SHARED_DELAY_S = 0.5 * (_DEFAULT.delay_min_s + _DEFAULT.delay_max_s)
SHORT_CARRY_S = 2.0  # the shared-delay runs: a short window is enough for their std


@pytest.fixture(scope="module")
def runs():
    return {mode: run_carry(CarryConfig(mode=mode, carry_s=4.0)) for mode in ("plain", "task")}


@pytest.fixture(scope="module")
def shared_delay():
    """Both hands' targets through the same constant delay: they agree up to the noise."""
    config = CarryConfig(
        carry_s=SHORT_CARRY_S, delay_min_s=SHARED_DELAY_S, delay_max_s=SHARED_DELAY_S
    )
    return {mode: run_carry(dataclasses.replace(config, mode=mode)) for mode in ("plain", "task")}


def _first(result: CarryResult, n: int) -> CarryResult:
    """The first ``n`` samples of a run (the same window as a shorter run of the same seed)."""
    series = ("t_s", "internal_force_n", "internal_vector_n", "hand_load_n", "touching")
    return dataclasses.replace(result, **{name: getattr(result, name)[:n] for name in series})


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


def test_the_contrast_comes_from_the_hands_disagreeing_and_the_mode_removing_it(runs, shared_delay):
    agree = shared_delay
    for result in agree.values():
        assert not result.fallen and not result.dropped and not result.touching.any()
    n = len(agree["plain"].t_s)
    assert n == round(SHORT_CARRY_S / 0.002)
    # The independent-delay runs over the same first seconds (same seed, same noise).
    disagree = {mode: _first(result, n) for mode, result in runs.items()}
    cases = (("agree", agree), ("disagree", disagree))
    std = {(case, mode): r.internal_std_n for case, d in cases for mode, r in d.items()}
    print({k: round(v, 2) for k, v in std.items()})
    # Targets that agree: the task mode has nothing to remove, the modes do the same.
    assert abs(std["agree", "task"] - std["agree", "plain"]) < 0.15 * std["agree", "plain"]
    # Independent delays: the plain mode's internal force swings far more ...
    assert std["disagree", "plain"] > 2.0 * std["agree", "plain"]
    # ... and the task mode's does not: it stays at the level of agreeing targets.
    assert std["disagree", "task"] < 1.3 * std["agree", "task"]


def test_bad_mode_is_refused():
    with pytest.raises(ValueError, match="mode"):
        CarryConfig(mode="both")
