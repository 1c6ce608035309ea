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


def test_master_ahead_after_the_outage_reanchors_and_feedback_returns_smoothly():
    # A lockstep master that ran on unpaced during the outage comes back 0.35 s ahead of
    # the slave's time line: every new sample is 0.35 s old by the stamps.
    ctl = HapticController(MASTER, _feedback_only())
    t = np.arange(5000) * DT
    fz, stale = _run(ctl, t, lag_s=lambda t_s: 0.35 if t_s >= OUTAGE_S[1] else 0.0)
    assert ctl.feedback_reanchors == 1
    assert ctl.stamp_offset_s == pytest.approx(0.35, abs=2 * DT)
    assert not stale[-1500:].any()
    steady_n = fz[int(0.9 / DT)]
    assert fz[-1] == pytest.approx(steady_n, rel=1e-3)
    bound = 1.5 * DT / ctl.config.slave.fade_s * 1.05
    assert np.abs(np.diff(fz)).max() <= bound * steady_n


def test_no_reanchor_while_fresh_or_before_any_fresh_sample():
    # Samples that age gradually over a working link (the delay grows 0.2 s per s
    # from 1 s on) read as old: stale and faded out, no re-anchor.
    ctl = HapticController(MASTER, _feedback_only())
    t = np.arange(2000) * DT
    fz, stale = _run(ctl, t, lag_s=lambda t_s: max(t_s - 1.0, 0.0) * 0.2, gap=(np.inf, np.inf))
    assert not stale[1000] and stale[-500:].all() and np.all(fz[-500:] == 0.0)
    assert ctl.feedback_reanchors == 0 and ctl.stamp_offset_s == 0.0
    # Old from the very first sample (no fresh sample ever seen): never re-anchored.
    ctl = HapticController(MASTER, _feedback_only())
    fz, stale = _run(ctl, t, lag_s=lambda t_s: 0.2, gap=(0.5, 0.7))
    assert stale.all() and np.all(fz == 0.0) and ctl.feedback_reanchors == 0


def test_lag_still_growing_after_the_reanchor_is_taken_up_while_settling():
    # The first samples back arrive before the master's pacing has resumed: the lag is
    # 0.30 s at the re-anchor and grows to 0.35 s over the next 0.15 s (the master still
    # unpaced), then stays. Seen in the outage system test: without the settle window the
    # age ends 0.05 s over the first fresh one, past timeout_s, and stays stale.
    def lag_s(t_s: float) -> float:
        return 0.0 if t_s < OUTAGE_S[1] else 0.30 + 0.05 * min((t_s - OUTAGE_S[1]) / 0.15, 1.0)

    ctl = HapticController(MASTER, _feedback_only())
    t = np.arange(5000) * DT
    fz, stale = _run(ctl, t, lag_s=lag_s)
    assert ctl.feedback_reanchors == 1
    assert ctl.stamp_offset_s == pytest.approx(0.35, abs=2 * DT)
    assert not stale[t >= OUTAGE_S[1]].any()
    assert fz[-1] == pytest.approx(fz[int(0.9 / DT)], rel=1e-3)
    # Growth after the window is a slow link again: it reads as old (stale, faded).
    ctl = HapticController(MASTER, _feedback_only())
    late = OUTAGE_S[1] + ctl.config.slave.reanchor_settle_s + 0.2
    fz, stale = _run(ctl, t, lag_s=lambda t_s: lag_s(min(t_s, OUTAGE_S[1])) + (
        0.0 if t_s < late else 0.2 * (t_s - late)))  # fmt: skip
    assert ctl.feedback_reanchors == 1 and stale[-300:].all() and np.all(fz[-300:] == 0.0)
