"""The virtual operator walks on the floor it feels (sim/tablis/operator.py follow_floor).

The master's virtual floor under a pedal jumps (0 → 0.07 m) when the slave
detects a step; the operator's foot target z (stance and swing) follows that
foot's floor height, rate-limited, so it rests the foot on the raised floor
instead of pressing it ~7 cm into it.
"""

import numpy as np

from sim.tablis.intents import LEFT_FOOT, RIGHT_FOOT, HomePose, StandIntent, WalkIntent
from sim.tablis.operator import VirtualOperator
from sim.tablis.world import EndEffectorState

HOME = HomePose.of([[0.3, 0.2, 1.0], [0.3, -0.2, 1.0], [0.0, 0.1, 0.0], [0.0, -0.1, 0.0]])
STEP_M = 0.07


def _at(position_m) -> EndEffectorState:
    """A grip or pedal at rest, level, at ``position_m``."""
    p = np.asarray(position_m, dtype=np.float64)
    return EndEffectorState(p, np.array([0.0, 0.0, 0.0, 1.0]), np.eye(3), np.zeros(3), np.zeros(3))


def test_the_floor_offset_is_rate_limited_and_settles_on_the_floor():
    op = VirtualOperator(StandIntent(HOME))
    floor = np.array([STEP_M, 0.0])
    op.follow_floor(floor, 0.001)
    np.testing.assert_allclose(op.floor_offset_m, [0.001, 0.0])  # no jump
    offsets = []
    for _ in range(100):
        op.follow_floor(floor, 0.001)
        offsets.append(op.floor_offset_m[0])
    assert np.all(np.diff(offsets) >= 0.0) and np.max(np.diff(offsets)) <= 0.001 + 1e-12
    np.testing.assert_allclose(op.floor_offset_m, [STEP_M, 0.0])  # there, no overshoot
    op.follow_floor(np.zeros(2), 0.05)  # and back down, also rate-limited
    np.testing.assert_allclose(op.floor_offset_m, [STEP_M - 0.05, 0.0])


def test_stance_foot_rests_on_the_raised_floor_instead_of_pressing_into_it():
    intent = StandIntent(HOME, foot_load_n=10.0)
    ee = [_at(p) for p in HOME.position_m]
    ee[LEFT_FOOT] = _at(HOME.position_m[LEFT_FOOT] + [0.0, 0.0, STEP_M])  # pedal on the step
    flat = VirtualOperator(intent).wrenches(0.0, tuple(ee))
    op = VirtualOperator(intent)
    op.follow_floor(np.array([STEP_M, 0.0]), 1.0)
    raised = op.wrenches(0.0, tuple(ee))
    # Target at z = 0: the foot pushes down the 0.07 m with its stiffness (3 kN/m).
    assert flat[LEFT_FOOT, 2] < -200.0
    # Following the floor: only its own load; the right foot and the hands unchanged.
    np.testing.assert_allclose(raised[LEFT_FOOT, 2], -10.0, atol=1e-6)
    np.testing.assert_allclose(np.delete(raised, LEFT_FOOT, 0), np.delete(flat, LEFT_FOOT, 0))
    z = op.state(0, tuple(ee)).intent_poses[LEFT_FOOT].position_m[2]
    assert z == HOME.position_m[LEFT_FOOT, 2] + STEP_M


def test_the_swing_clearance_is_over_the_raised_floor():
    intent = WalkIntent(HOME, steps=4, step_length_m=0.2, lift_m=0.1, start_s=0.5)
    op = VirtualOperator(intent)
    op.follow_floor(np.array([STEP_M, 0.0]), 1.0)
    ee = tuple(_at(p) for p in HOME.position_m)
    left_z = []
    for t_s in np.arange(0.0, intent.duration_s, 0.05):
        op.wrenches(float(t_s), ee)
        want = intent.targets(float(t_s)).position_m
        np.testing.assert_allclose(
            op.targets.position_m[LEFT_FOOT], want[LEFT_FOOT] + [0, 0, STEP_M]
        )
        np.testing.assert_allclose(op.targets.position_m[RIGHT_FOOT], want[RIGHT_FOOT])
        left_z.append(op.targets.position_m[LEFT_FOOT, 2])
    # Stance on the step's top, swing peaks ~lift_m above it.
    assert min(left_z) == HOME.position_m[LEFT_FOOT, 2] + STEP_M
    assert max(left_z) > HOME.position_m[LEFT_FOOT, 2] + STEP_M + 0.09
