"""f_slave: NaN and absurd wrenches rejected, stale feedback fades smoothly to zero (never frozen)."""

import math

import numpy as np
import pytest

from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.haptics.feedback import SlaveFeedback, SlaveFeedbackConfig
from tablis_teleop.core.types import LimbWrench, LimbWrenches

DT = 1e-3


def sample(stamp_s, left_hand_force=(0.0, 0.0, 0.0), right_foot_force=(0.0, 0.0, 0.0)):
    empty = LimbWrench()
    return LimbWrenches(
        stamp_ns=round(stamp_s * 1e9),
        left_hand=LimbWrench(force_world_n=np.array(left_hand_force, dtype=float)),
        right_hand=empty, left_foot=empty,
        right_foot=LimbWrench(force_world_n=np.array(right_foot_force, dtype=float)),
    )  # fmt: skip


def test_nan_and_absurd_wrenches_are_rejected_and_not_used():
    fb = SlaveFeedback(SlaveFeedbackConfig())
    fb.update(sample(0.0, (0.0, 0.0, -50.0)))
    with pytest.raises(InputRejected) as info:
        fb.update(sample(0.001, (math.nan, 0.0, 0.0)))
    assert info.value.field == "left_hand.world"
    with pytest.raises(InputRejected) as info:
        fb.update(sample(0.002, right_foot_force=(0.0, 0.0, 1e6)))
    assert info.value.field == "right_foot.world.force"
    with pytest.raises(InputRejected, match="not newer"):
        fb.update(sample(0.0, (0.0, 0.0, 10.0)))
    f, age, stale = fb.step(0.002, DT, 0.0)
    assert np.all(np.isfinite(f)) and not stale and age == pytest.approx(0.002)
    assert f[0, 2] < 0.0  # still the last good sample (-50 N), shaped


def test_static_load_fed_back_at_ratio_times_low_gain():
    fb = SlaveFeedback(SlaveFeedbackConfig())
    for k in range(3000):
        t = k * DT
        fb.update(sample(t, (0.0, 0.0, -100.0)))
        f, _, _ = fb.step(t, DT, 0.0)
    # Fade-in done (0.1 s), static band: 0.2 (ratio) x 0.2 (low gain) x -100 N.
    assert f[0, 2] == pytest.approx(-4.0, rel=1e-3)


def test_stale_feedback_fades_smoothly_to_zero_and_is_never_frozen():
    config = SlaveFeedbackConfig(timeout_s=0.05, fade_s=0.1)
    fb = SlaveFeedback(config)
    out, stale_flags = [], []
    for k in range(600):
        t = k * DT
        if t < 0.3:  # samples stop arriving at 0.3 s
            fb.update(sample(t, (0.0, 0.0, -100.0)))
        f, _, stale = fb.step(t, DT, 0.0)
        out.append(f[0, 2])
        stale_flags.append(stale)
    out = np.array(out)
    steady = out[290]
    assert steady < -3.0
    first_stale = stale_flags.index(True)
    assert first_stale * DT == pytest.approx(0.35, abs=2e-3)  # 50 ms after the last sample
    fading = out[first_stale : first_stale + 100]
    assert np.all(np.diff(fading) >= -1e-12)  # monotone towards zero ...
    assert np.abs(np.diff(fading)).max() < 0.02 * abs(steady)  # ... in small steps (smooth)
    assert np.all(out[first_stale + 100 :] == 0.0)  # zero after fade_s, not the held value
    assert len(set(np.round(fading[1:90], 9))) > 80  # changing every cycle: never frozen


def test_feedback_fades_back_in_without_a_kick():
    fb = SlaveFeedback(SlaveFeedbackConfig())
    for k in range(200):
        fb.update(sample(k * DT, (0.0, 0.0, -100.0)))
        fb.step(k * DT, DT, 0.0)
    for k in range(200, 500):  # gap: stale, faded out
        fb.step(k * DT, DT, 0.0)
    out = []
    for k in range(500, 800):
        fb.update(sample(k * DT, (0.0, 0.0, -100.0)))
        out.append(fb.step(k * DT, DT, 0.0)[0][0, 2])
    out = np.array(out)
    assert out[0] > -0.01 and out[-1] == pytest.approx(-4.0, rel=1e-3)
    assert np.all(np.diff(out) <= 1e-12)  # rises monotonically: no high-pass kick


def test_slave_world_axes_are_rotated_into_master_axes():
    fb = SlaveFeedback(SlaveFeedbackConfig(shaping=SlaveFeedbackConfig().shaping))
    for k in range(300):
        fb.update(sample(k * DT, (10.0, 0.0, 0.0)))
        f, _, _ = fb.step(k * DT, DT, math.pi / 2)  # master x points along world y
    assert f[0, 0] == pytest.approx(0.0, abs=1e-9) and f[0, 1] < 0.0


def test_feedback_can_be_limited_to_some_limbs():
    fb = SlaveFeedback(SlaveFeedbackConfig(limbs=("left_hand", "right_hand")))
    for k in range(300):
        fb.update(sample(k * DT, (0.0, 0.0, -100.0), right_foot_force=(0.0, 0.0, 400.0)))
        f, _, _ = fb.step(k * DT, DT, 0.0)
    assert f[0, 2] < -3.0 and np.all(f[3] == 0.0)
    with pytest.raises(Exception, match="limbs"):
        SlaveFeedbackConfig(limbs=("tail",))
