"""Must-show scenarios in one process (PyBullet TABLIS + virtual operator + controller core).

Back-drivability (thesis Fig 4.16-4.17) and 10 steps of virtual-floor walking
(Fig 5.13-5.15). ``-s`` prints the numbers; the benchmarks
``teleop bench tablis_backdrive`` / ``tablis_walk`` print the full tables.
"""

import dataclasses

import numpy as np
import pytest

from sim.tablis import metrics
from sim.tablis.intents import ShakeLegIntent, WalkIntent
from sim.tablis.model import load_tablis
from sim.tablis.operator import SHAKING_HAND, OperatorConfig
from sim.tablis.scenario import home_pose, run_scenario
from tablis_teleop.core.haptics.controller import HapticControllerConfig
from tablis_teleop.core.types import LIMBS, LimbWrench, LimbWrenches

TABLIS = load_tablis()


def gravity_only() -> HapticControllerConfig:
    """Gravity compensation alone (plus the joint-limit guard), as in the Fig 4.16 test."""
    c = HapticControllerConfig()
    off = {n: dataclasses.replace(getattr(c, n), enabled=False)
           for n in ("refpos", "slave", "floor", "avoid", "horizon", "lock", "workspace")}  # fmt: skip
    return dataclasses.replace(c, **off)


@pytest.fixture(scope="module")
def walk():
    intent = WalkIntent(home_pose(TABLIS), steps=10, step_length_m=0.2)
    log = run_scenario(intent, tablis=TABLIS)
    return intent, log, metrics.walking(log, intent)


def test_back_drivability_per_axis():
    home = home_pose(TABLIS)
    shaking = OperatorConfig(foot=SHAKING_HAND)
    riding = ShakeLegIntent(home, amplitude_m=0.06, cycles=2, axes=("x", "y", "yaw"))
    stretched = ShakeLegIntent(home, base_offset_m=(0.0, 0.0, -0.24), amplitude_m=0.04, cycles=2,
                               axes=("z",))  # fmt: skip
    near = metrics.backdrivability(run_scenario(riding, gravity_only(), shaking, tablis=TABLIS),
                                   riding)  # fmt: skip
    far = metrics.backdrivability(
        run_scenario(stretched, gravity_only(), shaking, tablis=TABLIS), stretched
    )
    print({k: round(v.peak, 1) for k, v in {**near, **far}.items()})
    # Thesis: ±30 N in X/Y, ~100 N in Z near the stretched pose, ~15 N m in yaw.
    for axis in ("x", "y"):
        assert 5.0 < near[axis].peak < 45.0, near[axis]
    assert 50.0 < far["z"].peak < 250.0, far["z"]
    assert far["z"].peak > 2.5 * max(near["x"].peak, near["y"].peak)
    assert 2.0 < near["yaw"].peak < 30.0, near["yaw"]
    for r in (*near.values(), *far.values()):
        assert r.max_deviation_m < 0.01  # the stiff hand really imposed the motion


def test_walking_stance_height_and_floor_force(walk):
    _, _, m = walk
    print(m)
    assert m.stance_height_max_m <= 0.005  # within 5 mm of the floor in stance
    assert m.stance_force_mean_n > 5.0  # the floor carries the feet in stance ...
    assert m.swing_force_max_n == 0.0  # ... and nothing in swing
    assert m.swing_height_max_m > 0.06


def test_walking_lock_holds_the_feet_together_in_double_stance(walk):
    """Thesis 5.5 item 8: in double stance the lock keeps the pedals' relative position.

    Measured (10 steps of 0.2 m): the feet's horizontal offset drifts by 7.8 mm in the
    median double stance with the lock, 15.2 mm with it switched off (26 / 60 mm in the
    worst one, the walk's first and last). Equal and opposite lock forces hold by
    construction, so they are not what is checked here.
    """
    _, _, m = walk
    assert m.lock_force_peak_n > 5.0  # the lock does work in double stance
    assert m.lock_drift_median_m < 0.010, m.lock_drift_median_m
    assert m.lock_drift_max_m < 0.040, m.lock_drift_max_m


def test_walking_odometry_within_5_percent(walk):
    _intent, log, m = walk
    assert m.walked_truth_m > 1.5
    assert abs(m.odometry_error_ratio) < 0.05
    assert abs(m.walked_distance_m - m.walked_truth_m) < 0.05 * m.walked_truth_m
    assert m.feet_world_advance_m == pytest.approx(m.odometry_x_m, abs=0.05)
    # World X of the feet advances step by step (Fig 5.15 item 4).
    world_x = log.array("feet_world_m")[:, :, 0].mean(axis=1)
    assert world_x[-1] - world_x[0] > 1.5


def test_walking_hip_pitch_peak_within_the_peak_limit(walk):
    _, _, m = walk
    hip = TABLIS.joint_names.index("left_hip_pitch")
    assert m.hip_pitch_peak_nm <= TABLIS.master.tau_limit_nm[hip]
    assert m.hip_pitch_peak_nm > 30.0  # it works against gravity, the floor and the lock


def test_slave_feedback_reaches_the_operator_and_fades_when_the_slave_stops():
    """A slave hand pushed up by 100 N: the operator's hand feels it, then feels it fade."""
    empty = LimbWrench()

    def slave(t):
        if t > 1.0:
            return None  # the link drops out at 1 s
        return LimbWrenches(
            stamp_ns=round(t * 1e9), left_hand=LimbWrench(force_world_n=np.array([0, 0, 100.0])),
            right_hand=empty, left_foot=empty, right_foot=empty,
        )  # fmt: skip

    from sim.tablis.intents import StandIntent

    intent = StandIntent(home_pose(TABLIS), duration_s=1.6)
    log = run_scenario(intent, tablis=TABLIS, slave_wrenches=slave)
    alone = run_scenario(intent, tablis=TABLIS)  # no slave: the arm's own residual weight
    hand = LIMBS.index("left_hand")
    felt = log.array("felt_wrench")[:, hand, 2] - alone.array("felt_wrench")[:, hand, 2]
    t = log.array("t_s")
    stale = log.array("feedback_stale")
    # 0.2 (ratio) x 0.2 (low band) x 100 N = 4 N reaches the hand, upward.
    assert felt[(t > 0.8) & (t < 1.0)].mean() == pytest.approx(4.0, rel=0.1)
    assert not stale[t < 1.0].any() and stale[t > 1.06].all()
    assert abs(felt[t > 1.5]).max() < 0.4  # faded out (10 %): the hand feels only the device
