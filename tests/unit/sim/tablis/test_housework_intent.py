"""The housework intent (thesis Fig 6.5): push a box aside with one hand, then step with one foot.

Checked on the intent alone (no physics): its targets are finite and
continuous; the pushing grip reaches the pre-push point, then moves only
sideways by the push offset, then goes home; the other grip is raised and
stays up; the feet do not move before the hands are done, the stepping pedal
is unloaded before it lifts, lands at its offset and is loaded again; the
other pedal never moves.
"""

import numpy as np
import pytest

from sim.tablis.intents import (
    INTENTS,
    LEFT_FOOT,
    LEFT_HAND,
    RIGHT_FOOT,
    RIGHT_HAND,
    HomePose,
    HouseworkIntent,
    make_intent,
)

# TABLIS' home grips and pedals (sim.tablis.model.home_pose of the shipped model).
HOME = HomePose.of([[0.3, 0.28, 1.05], [0.3, -0.28, 1.05], [0.05, 0.17, 0.0], [0.05, -0.17, 0.0]])
DT_S = 1e-3


@pytest.fixture(scope="module")
def intent():
    out = make_intent("housework", HOME)
    assert isinstance(out, HouseworkIntent)
    return out


@pytest.fixture(scope="module")
def samples(intent):
    t = np.arange(0.0, intent.duration_s + DT_S, DT_S)
    targets = [intent.targets(ti) for ti in t]
    return (
        t,
        np.array([x.position_m for x in targets]),
        np.array([x.feedforward_wrench for x in targets]),
        np.array([x.stance for x in targets]),
        np.array([x.rotation for x in targets]),
    )


def test_registered_and_finite(intent, samples):
    assert "housework" in INTENTS
    _, position, ff, _, rotation = samples
    assert np.isfinite(position).all() and np.isfinite(ff).all()
    np.testing.assert_allclose(rotation, np.broadcast_to(np.eye(3), rotation.shape))
    # Smooth like a human: no target jumps more than 1 mm per ms (minimum jerk, sin² lift).
    assert np.abs(np.diff(position, axis=0)).max() < 1e-3
    # Start and end: at home, except the raised other grip and the stepped pedal.
    np.testing.assert_allclose(position[0], HOME.position_m, atol=1e-12)
    end = HOME.position_m.copy()
    end[RIGHT_HAND, 2] += intent.clear_lift_m
    end[LEFT_FOOT] += intent.step_offset_m
    np.testing.assert_allclose(position[-1], end, atol=1e-9)


def test_hand_reaches_the_push_point_then_moves_sideways(intent, samples):
    t, position, _, _, _ = samples
    hand = position[:, LEFT_HAND] - HOME.position_m[LEFT_HAND]
    pre_push = intent.approach_offset_m
    np.testing.assert_allclose(hand[t <= intent.push_start_s][-1], pre_push, atol=1e-9)
    push = (t >= intent.push_start_s) & (t <= intent.push_end_s)
    # During the push only y changes (the default push is sideways, to the right).
    np.testing.assert_allclose(hand[push][:, [0, 2]], np.broadcast_to(pre_push[[0, 2]], (push.sum(), 2)),
                               atol=1e-9)  # fmt: skip
    assert np.all(np.diff(hand[push][:, 1]) <= 1e-12)
    np.testing.assert_allclose(hand[push][-1], pre_push + intent.push_offset_m, atol=1e-9)
    # Withdrawn home before the step starts, and stays there.
    assert np.abs(hand[t >= intent.step_start_s]).max() < 1e-9
    # The other grip is up from the approach on and never comes down.
    other = position[:, RIGHT_HAND, 2] - HOME.position_m[RIGHT_HAND, 2]
    assert np.allclose(other[t >= intent.approach_s], intent.clear_lift_m)


def test_feet_move_only_after_the_push(intent, samples):
    t, position, ff, stance, _ = samples
    assert intent.step_start_s >= intent.return_start_s + intent.return_s
    feet = position[:, [LEFT_FOOT, RIGHT_FOOT]] - HOME.position_m[[LEFT_FOOT, RIGHT_FOOT]]
    assert np.abs(feet[t <= intent.swing_start_s]).max() < 1e-12
    assert np.abs(feet[:, 1]).max() == 0.0  # the right pedal never moves
    swing = (t > intent.swing_start_s) & (t < intent.swing_end_s)
    # Sideways first, then forward: no forward motion before lateral_share of the swing,
    # the sideways part done by then (the leg is beside the box before the knee comes
    # forward).
    u = (t - intent.swing_start_s) / intent.swing_s
    sideways = swing & (u <= intent.lateral_share)
    assert np.abs(feet[sideways, 0, 0]).max() < 1e-12
    first_forward = np.flatnonzero(swing & (u > intent.lateral_share))[0]
    assert feet[first_forward, 0, 1] == pytest.approx(intent.step_offset_m[1], abs=1e-6)
    # Lifted during the swing (up to step_lift_m), lands at its offset and stays.
    assert feet[swing, 0, 2].max() == pytest.approx(intent.step_lift_m, abs=1e-4)
    assert feet[swing, 0, 2].min() > 0.0
    np.testing.assert_allclose(feet[t >= intent.swing_end_s, 0], np.broadcast_to(
        intent.step_offset_m, ((t >= intent.swing_end_s).sum(), 3)), atol=1e-9)  # fmt: skip
    # Stance flags: only the left pedal leaves, only during its swing.
    assert not stance[swing, 0].any() and stance[~swing, 0].all() and stance[:, 1].all()
    # Loads: full on both before the step; the left pedal unloaded before it lifts and
    # through the swing; back to full after landing; the right one always full.
    load = -ff[:, [LEFT_FOOT, RIGHT_FOOT], 2] / intent.foot_load_n
    assert np.allclose(load[t <= intent.step_start_s], 1.0)
    assert np.allclose(load[swing, 0], 0.0)
    assert np.allclose(load[-1], 1.0) and np.allclose(load[:, 1], 1.0)


def test_right_hand_and_right_foot_variant():
    intent = HouseworkIntent(HOME, push_limb="right_hand", push_offset_m=(0.0, 0.3, 0.0),
                             step_limb="right_foot")  # fmt: skip
    end = intent.targets(intent.duration_s)
    assert end.position_m[LEFT_HAND, 2] == pytest.approx(HOME.position_m[LEFT_HAND, 2] + 0.2)
    mid_push = intent.targets(intent.push_end_s)
    assert mid_push.position_m[RIGHT_HAND, 1] == pytest.approx(HOME.position_m[RIGHT_HAND, 1] + 0.3)
    swing = intent.targets(0.5 * (intent.swing_start_s + intent.swing_end_s))
    assert swing.stance == (True, False)
    with pytest.raises(ValueError, match="push_limb"):
        HouseworkIntent(HOME, push_limb="left_foot")
    with pytest.raises(ValueError, match="step_limb"):
        HouseworkIntent(HOME, step_limb="right_hand")
