"""The delay demo's link seed puts an interference stall inside the run."""

from __future__ import annotations

import pytest

from tablis_teleop.demo import delay_demo_seed, scheduled_stalls


@pytest.mark.parametrize("duration_s", [8.0, 15.0, 30.0])
def test_interference_run_gets_a_stall_of_100_ms_inside_it(duration_s):
    seed = delay_demo_seed("interference", duration_s)
    stalls = scheduled_stalls("interference", seed, duration_s)
    inside = [ms for t, ms in stalls if t >= 1.0 and t + ms / 1e3 <= duration_s - 1.0]
    assert inside and max(inside) >= 100.0, (seed, stalls)


def test_profiles_without_stalls_use_seed_0():
    assert delay_demo_seed("nominal", 15.0) == 0
