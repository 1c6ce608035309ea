"""A swing step checked while the COM anchors are outside the PSR (after a limit-mode switch).

Switching the COM limit on after raw mode leaves the last COM outside the
predicted support region. The swing-foot hold then allows such an anchor
to stay as far out as it already is (not farther); the cycle must go on and
the COM must come back.
"""

from __future__ import annotations

import numpy as np

from tablis_teleop.benchmarks.balance import make_targets
from tablis_teleop.core.balance.assist import BalanceAssist, BalanceConfig
from tablis_teleop.core.types import FootMode

DT = 0.002


def test_limit_switched_on_mid_swing_with_the_com_outside() -> None:
    assist = BalanceAssist(BalanceConfig(limit_mode="none"))
    t = 0.0

    def run(targets, n: int):  # type: ignore[no-untyped-def]
        nonlocal t
        state = None
        for _ in range(n):
            t += DT
            _, state = assist.step(t, DT, targets, (0.0, 0.1), (0.0, 0.1))
        return state

    run(make_targets((0.0, 0.1, 0.9), (0.0, -0.1, 0.0), (0.0, 0.1, 0.0)), 1500)
    lift = make_targets((0.0, 0.1, 0.9), (0.0, -0.1, 0.1), (0.0, 0.1, 0.0), right_force_n=0.0)
    state = run(lift, 100)
    assert state.foot_modes[0] == FootMode.SWING
    # Raw mode: the COM follows the operator 0.15 m beyond the left foot.
    far = make_targets((0.0, 0.25, 0.9), (0.0, -0.3, 0.1), (0.0, 0.1, 0.0), right_force_n=0.0)
    before = run(far, 20)
    assist.set_limit_mode("dcm_ccm_lpf")
    after = run(far, 200)
    assert np.all(np.isfinite(after.com_m))
    assert after.com_m[1] < before.com_m[1]
    assert after.foot_modes[0] == FootMode.SWING  # the outward step is not held
