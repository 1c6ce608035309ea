"""Issue 8 link outage at the controller: f_slave and its joint torque fade out and back in.

The slave's wrenches stop for 2 s (the link is down) and then arrive again.
Through :class:`HapticController` (feedback only), the fed-back force and
the torque it makes through Jᵀ go to zero along the fade (smoothstep over
``fade_s``) with a bounded change per 1 kHz cycle, are exactly zero during
the outage (not held), and come back to the same steady value without a
step or an overshoot.
"""

import dataclasses

import numpy as np
import pytest

from sim.tablis.model import load_tablis
from tablis_teleop.core.haptics.controller import HapticController, HapticControllerConfig
from tablis_teleop.core.types import LIMBS, LimbWrench, LimbWrenches

MASTER = load_tablis().master
DT = 1e-3
LEFT_FOOT = LIMBS.index("left_foot")
SLAVE_FOOT_N = (0.0, 0.0, 450.0)  # the slave standing on its left sole
OUTAGE_S = (1.0, 3.0)


def _feedback_only() -> HapticControllerConfig:
    c = HapticControllerConfig()
    off = ("gravity", "joint_limit", "refpos", "floor", "avoid", "horizon", "lock", "workspace")
    return dataclasses.replace(
        c, **{n: dataclasses.replace(getattr(c, n), enabled=False) for n in off}
    )


def _sample(t_s: float) -> LimbWrenches:
    limbs = {limb: LimbWrench(force_world_n=np.zeros(3)) for limb in LIMBS}
    limbs["left_foot"] = LimbWrench(force_world_n=np.asarray(SLAVE_FOOT_N))
    return LimbWrenches(stamp_ns=round(t_s * 1e9), **limbs)


def test_outage_fades_feedback_out_and_back_in_without_a_step():
    config = _feedback_only()
    ctl = HapticController(MASTER, config)
    q, v = MASTER.q_home_rad, np.zeros(MASTER.n_joints)
    n = 5000
    t = np.arange(n) * DT
    fz, tau, stale = np.zeros(n), np.zeros((n, MASTER.n_joints)), np.zeros(n, dtype=bool)
    for k in range(n):
        if not OUTAGE_S[0] <= t[k] < OUTAGE_S[1]:
            ctl.set_slave_wrenches(_sample(t[k]))
        out = ctl.step(t[k], DT, q, v)
        fz[k] = out.haptic.limbs[LEFT_FOOT].f_slave[2]
        tau[k] = out.haptic.tau_feedback_nm
        stale[k] = out.haptic.feedback_stale

    steady_n = fz[int(0.9 / DT)]
    steady_tau = np.linalg.norm(tau[int(0.9 / DT)])
    assert steady_n > 10.0 and steady_tau > 1.0
    fade = config.slave.fade_s
    # smoothstep's steepest slope is 1.5 / fade_s of the full value per second.
    bound = 1.5 * DT / fade * 1.05
    assert np.abs(np.diff(fz)).max() <= bound * steady_n, np.abs(np.diff(fz)).max()
    assert np.linalg.norm(np.diff(tau, axis=0), axis=1).max() <= bound * steady_tau

    # Stale from timeout_s after the last sample until the first new one.
    first, last = np.flatnonzero(stale)[[0, -1]]
    assert t[first] == pytest.approx(OUTAGE_S[0] + config.slave.timeout_s, abs=2 * DT)
    assert t[last] == pytest.approx(OUTAGE_S[1] - DT, abs=2 * DT)
    # Fully faded fade_s after going stale, and zero (not held) for the rest of the outage.
    gone = (t >= t[first] + fade + DT) & (t < OUTAGE_S[1])
    assert np.all(fz[gone] == 0.0) and np.all(tau[gone] == 0.0)
    # Mid-fade the force is partway: a ramp, not a step.
    mid = int((t[first] + fade / 2) / DT)
    assert 0.2 * steady_n < fz[mid] < 0.8 * steady_n
    # Back after the outage: same steady value, no overshoot.
    back = t >= OUTAGE_S[1]
    assert fz[back][0] < 0.05 * steady_n
    assert fz[back].max() <= steady_n * (1 + 1e-6)
    assert fz[-1] == pytest.approx(steady_n, rel=1e-3)


def _run(ctl, t, lag_s=lambda t_s: 0.0, gap=OUTAGE_S):
    """Step ``ctl`` over ``t``; samples stamped ``t - lag_s(t)``, none during ``gap``."""
    q, v = MASTER.q_home_rad, np.zeros(MASTER.n_joints)
    fz, stale = np.zeros(len(t)), np.zeros(len(t), dtype=bool)
    for k, t_s in enumerate(t):
        if not gap[0] <= t_s < gap[1]:
            ctl.set_slave_wrenches(_sample(t_s - lag_s(t_s)))
        out = ctl.step(t_s, DT, q, v)
        fz[k] = out.haptic.limbs[LEFT_FOOT].f_slave[2]
        stale[k] = out.haptic.feedback_stale
    return fz, stale


def test_a_steady_link_delay_is_fed_back_late_not_faded():
    # Over a link with a 150 ms delay every sample is 0.15 s old by its stamp, but
    # samples keep arriving: the feedback is on (late by the delay) and the age says so.
    ctl = HapticController(MASTER, _feedback_only())
    t = np.arange(2000) * DT
    fz, stale = _run(ctl, t, lag_s=lambda t_s: 0.15, gap=(np.inf, np.inf))
    assert not stale[5:].any()
    assert fz[-1] == pytest.approx(fz[int(0.9 / DT)], rel=1e-6) and fz[-1] > 10.0
    out = ctl.step(t[-1] + DT, DT, MASTER.q_home_rad, np.zeros(MASTER.n_joints))
    assert out.haptic.feedback_age_s == pytest.approx(0.15 + DT, abs=1e-9)


def test_samples_back_after_an_outage_with_a_new_lag_fade_back_in_smoothly():
    # After the 2 s outage the samples come back 0.35 s late (a slower link): they
    # arrive, so the feedback fades back in to the same steady value without a step.
    ctl = HapticController(MASTER, _feedback_only())
    t = np.arange(5000) * DT
    fz, stale = _run(ctl, t, lag_s=lambda t_s: 0.35 if t_s >= OUTAGE_S[1] else 0.0)
    assert stale[t >= OUTAGE_S[0] + 0.1].any()
    assert not stale[t >= OUTAGE_S[1]].any()
    steady_n = fz[int(0.9 / DT)]
    assert fz[-1] == pytest.approx(steady_n, rel=1e-3)
    bound = 1.5 * DT / ctl.config.slave.fade_s * 1.05
    assert np.abs(np.diff(fz)).max() <= bound * steady_n


def test_arrival_times_decide_staleness_not_stamps():
    # Samples pushed every 2 ms but for arrival times 80 ms apart (a link that
    # delivers in bursts): stale between bursts longer than timeout_s.
    ctl = HapticController(MASTER, _feedback_only())
    q, v = MASTER.q_home_rad, np.zeros(MASTER.n_joints)
    stale = []
    for k in range(1000):
        t_s = k * DT
        if k % 80 == 0:
            ctl.set_slave_wrenches(_sample(t_s), arrival_s=t_s)
        stale.append(ctl.step(t_s, DT, q, v).haptic.feedback_stale)
    timeout = ctl.config.slave.timeout_s
    expected = [k * DT - (k // 80 * 80) * DT > timeout for k in range(1000)]
    assert stale == expected
