"""Adversarial operator streams through tracker + assist + IK + stabilizer + sim (one process).

The source's own behaviour is checked on its samples (fast); the property
test draws fault mixes with hypothesis (derandomized: the same examples on
every run) and runs each through the whole chain in sim time.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sim.adversarial import (
    FAULT_KINDS,
    FAULTS_FROM_S,
    SCENARIO,
    AdversarialSource,
    Fault,
    random_faults,
    run_adversarial,
)
from tablis_teleop.core.operator.sample import LEFT_HAND, RIGHT_HAND
from tablis_teleop.core.operator.scenarios import make_scenario
from tablis_teleop.core.operator.tracker import REJECTION_KINDS

DT_S = 0.002
HAND_REACH_MAX_M = 1.2  # balance.hand_reach_max_m (config/params/robots/talos.yaml)


def _source(*faults: Fault) -> AdversarialSource:
    return AdversarialSource(make_scenario(*SCENARIO), tuple(faults))


def _samples(source, t0_s, t1_s):
    return [source.sample(t0_s + k * DT_S) for k in range(round((t1_s - t0_s) / DT_S))]


def test_each_fault_does_what_it_says_and_is_classified():
    clean = make_scenario(*SCENARIO)
    nan = _source(Fault("nan", 1.0, 0.01, tracker=2))
    bad = _samples(nan, 1.0, 1.01)
    assert all(np.isnan(s.poses[2]).all() and np.isfinite(s.poses[3]).all() for s in bad)
    assert nan.must_reject == {"invalid": 5, "stale": 0, "future": 0}

    swap = _source(Fault("swap", 0.0, 1.0, tracker=0)).sample(0.5)
    np.testing.assert_array_equal(swap.poses[LEFT_HAND], clean.sample(0.5).poses[RIGHT_HAND])

    teleport = _source(Fault("teleport", 0.0, 1.0, tracker=3, offset_m=(0.0, 2.0, 0.0)))
    moved = teleport.sample(0.5).poses[3, :3] - clean.sample(0.5).poses[3, :3]
    np.testing.assert_allclose(moved, [0.0, 2.0, 0.0])
    assert teleport.teleport_candidates == 1

    ahead = _source(Fault("stamp_jump", 1.0, 0.004, jump_s=20.0))
    jumped = _samples(ahead, 0.99, 1.02)
    assert [round(s.t_s - t, 6) for s, t in zip(jumped, np.arange(0.99, 1.02, DT_S), strict=False)][
        5:7
    ] == [20.0, 20.0]
    assert ahead.must_reject["future"] == 2

    reorder = _source(Fault("reorder", 1.0, 0.01, reorder_lag=2))
    times = [s.t_s for s in _samples(reorder, 0.99, 1.01)]
    # Handed 4 ms late from then on: the first two are older than what was seen
    # (stale), the rest a delayed but ordered stream (new data).
    assert times[5] < times[4] and reorder.must_reject["stale"] == 2

    for kind in ("duplicate", "dropout"):
        repeat = _source(Fault(kind, 1.0, 0.01))
        samples = _samples(repeat, 0.99, 1.01)
        assert all(s is samples[4] for s in samples[5:]) and repeat.must_reject["stale"] == 0


def test_random_faults_are_seeded_and_cover_every_kind():
    assert random_faults(3, 6.0, 9.5) == random_faults(3, 6.0, 9.5)
    kinds = {f.kind for seed in range(20) for f in random_faults(seed, 6.0, 9.5)}
    assert kinds == set(FAULT_KINDS)
    assert all(6.0 <= f.start_s < 9.5 for f in random_faults(4, 6.0, 9.5))


def _check(result) -> None:
    assert not result.fallen, f"fell at {result.fall_time_s} s with {result.faults}"
    assert result.non_finite_targets == 0 and result.non_finite_commands == 0
    assert result.max_hand_distance_m <= HAND_REACH_MAX_M + 1e-9
    assert set(result.rejected) == set(REJECTION_KINDS)
    for kind, count in result.must_reject.items():  # every rejection counted, no more
        assert result.rejected[kind] == count, (kind, result.rejected, result.must_reject)
    assert result.rejected["teleport"] <= result.teleport_candidates


@pytest.mark.slow
def test_a_clock_that_jumps_ahead_does_not_hide_the_bad_samples_after_it():
    """A clock 20 s ahead once, then a NaN burst: both rejected and counted.

    Found with these streams: the sample stamped 20 s ahead was accepted, every
    real sample after it was "old" for 20 s, so the NaN burst was never seen.
    """
    faults = (Fault("stamp_jump", 6.0, 0.002, jump_s=20.0), Fault("nan", 6.2, 0.1, tracker=1))
    result = run_adversarial(faults, duration_s=7.0)
    _check(result)
    assert result.rejected["future"] == 1 and result.rejected["invalid"] == 50


FAULT = st.builds(
    Fault,
    kind=st.sampled_from(FAULT_KINDS),
    start_s=st.floats(FAULTS_FROM_S, 9.0),
    duration_s=st.floats(0.002, 0.8),
    tracker=st.integers(0, 5),
    offset_m=st.tuples(*[st.floats(-3.0, 3.0)] * 3),
    jump_s=st.floats(-30.0, 30.0),
    reorder_lag=st.integers(1, 6),
).filter(lambda f: f.kind != "swap" or f.tracker < 2)


@pytest.mark.slow
@settings(
    max_examples=3,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(faults=st.lists(FAULT, min_size=1, max_size=8).map(tuple))
def test_any_mix_of_faults_never_fells_the_robot_and_every_rejection_is_counted(faults):
    _check(run_adversarial(faults, duration_s=10.0))
