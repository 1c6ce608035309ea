"""TABLIS source: master states → operator samples (COM from the support feet, thesis 6.2)."""

from __future__ import annotations

import numpy as np
import pytest

from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.haptics.types import MasterState
from tablis_teleop.core.operator.sample import (
    HEAD,
    LEFT_FOOT,
    LEFT_HAND,
    RIGHT_FOOT,
    RIGHT_HAND,
    WAIST,
    quat_from_rpy,
)
from tablis_teleop.core.operator.source import make_source
from tablis_teleop.core.operator.tablis_source import (
    TablisSource,
    TablisSourceConfig,
    com_goal_xy,
    step_toward,
)
from tablis_teleop.core.operator.tracker import OperatorTracker, TrackerConfig
from tablis_teleop.core.types import ContactIntent, Pose

STEP_NS = 1_000_000  # the master's 1 kHz cycle
HALF_WIDTH_M = 0.1


def master_state(
    stamp_ns: int,
    *,
    odometry_x_m: float = 0.0,
    left_foot_m=(0.0, HALF_WIDTH_M, 0.0),
    right_foot_m=(0.0, -HALF_WIDTH_M, 0.0),
    contact=(True, True),
    force_n=(150.0, 150.0),
    yaw_rad: float = 0.0,
) -> MasterState:
    """A MasterState whose world poses are the master poses shifted by ``odometry_x_m``."""
    q = quat_from_rpy(0.0, 0.0, yaw_rad)
    master = (
        Pose.of((0.35, 0.25, 0.95), q),
        Pose.of((0.35, -0.25, 0.95), q),
        Pose.of(left_foot_m, q),
        Pose.of(right_foot_m, q),
    )
    shift = np.array([odometry_x_m, 0.0, 0.0])
    world = tuple(Pose.of(p.position_m + shift, p.quaternion_xyzw) for p in master)
    return MasterState(
        stamp_ns=stamp_ns,
        poses_master=master,
        twists_master=np.zeros((4, 6)),
        poses_world=world,
        odometry=Pose.of(shift, q),
        walked_distance_m=odometry_x_m,
        foot_contact=contact,
        floor_force_n=force_n,
        floor_height_m=(0.0, 0.0),
    )


def test_double_support_com_target_is_the_middle_of_the_feet():
    source = TablisSource()
    source.push(master_state(0, left_foot_m=(0.2, 0.1, 0.0), right_foot_m=(0.0, -0.1, 0.0)))
    s = source.sample(0.0)
    assert s is not None
    np.testing.assert_allclose(s.poses[WAIST, :2], [0.1, 0.0])
    assert s.poses[WAIST, 2] == pytest.approx(TablisSourceConfig().waist_height_m)
    np.testing.assert_allclose(s.poses[HEAD, :3], s.poses[WAIST, :3] + [0.0, 0.0, 0.62])
    np.testing.assert_allclose(s.poses[LEFT_FOOT, :3], [0.2, 0.1, 0.0])
    np.testing.assert_allclose(s.poses[RIGHT_HAND, :3], [0.35, -0.25, 0.95])
    assert (s.left_foot_force_n, s.right_foot_force_n) == (150.0, 150.0)
    s.validated()


def test_single_support_moves_over_the_stance_foot_at_the_speed_limit():
    config = TablisSourceConfig(com_max_speed_mps=0.5)
    source = TablisSource(config)
    source.push(master_state(0))
    start = source.sample(0.0)
    assert start is not None
    np.testing.assert_allclose(start.poses[WAIST, :2], [0.0, 0.0])
    # The right foot lifts: the goal is the left (stance) foot, 0.1 m away.
    waist_y = []
    for k in range(1, 401):
        state = master_state(k * STEP_NS, contact=(True, False), force_n=(300.0, 0.0))
        source.push(state)
        sample = source.sample(k * 0.001)
        assert sample is not None
        waist_y.append(sample.poses[WAIST, 1])
    steps = np.abs(np.diff([0.0, *waist_y]))
    assert steps.max() <= 0.5 * 0.001 + 1e-12  # never jumps more than the speed limit allows
    assert waist_y[149] == pytest.approx(0.075)  # after 0.15 s at 0.5 m/s
    assert waist_y[-1] == pytest.approx(HALF_WIDTH_M)  # over the stance foot
    # Both feet in the air: held where it was.
    source.push(master_state(401 * STEP_NS, contact=(False, False), force_n=(0.0, 0.0)))
    assert source.sample(0.401).poses[WAIST, 1] == pytest.approx(HALF_WIDTH_M)


def test_a_sideways_swing_does_not_drag_the_com_goal_off_the_stance_foot():
    # Double support, then the left foot lifts and swings 0.13 m outward (house work).
    source = TablisSource(TablisSourceConfig(com_max_speed_mps=1.0, support_lateral_ratio=0.5))
    source.push(master_state(0))
    source.sample(0.0)
    waist_y = []
    for k in range(1, 601):
        outward_m = 0.13 * min(k / 300, 1.0)
        state = master_state(k * STEP_NS, contact=(False, True), force_n=(0.0, 300.0),
                             left_foot_m=(0.0, HALF_WIDTH_M + outward_m, 0.05))  # fmt: skip
        source.push(state)
        waist_y.append(source.sample(k * 0.001).poses[WAIST, 1])
    # Half way from the double-support middle to the stance foot, as before the swing
    # (from the current middle, 0.065 m, it would be dragged to -0.0175 m).
    assert waist_y[-1] == pytest.approx(-0.5 * HALF_WIDTH_M)
    # The swing foot lands out there: the middle of the new stance is the goal.
    source.push(master_state(601 * STEP_NS, left_foot_m=(0.0, HALF_WIDTH_M + 0.13, 0.0)))
    for k in range(602, 800):
        source.push(master_state(k * STEP_NS, left_foot_m=(0.0, HALF_WIDTH_M + 0.13, 0.0)))
        last = source.sample(k * 0.001)
    assert last.poses[WAIST, 1] == pytest.approx(0.065)


def test_com_goal_and_step_helpers():
    left_only = master_state(0, contact=(True, False))
    np.testing.assert_allclose(com_goal_xy(left_only, None), [0.0, HALF_WIDTH_M])
    right_only = master_state(0, contact=(False, True))
    np.testing.assert_allclose(com_goal_xy(right_only, None), [0.0, -HALF_WIDTH_M])
    flight = master_state(0, contact=(False, False))
    np.testing.assert_allclose(com_goal_xy(flight, None), [0.0, 0.0])
    np.testing.assert_allclose(com_goal_xy(flight, np.array([0.3, 0.02])), [0.3, 0.02])
    # The lateral share is taken across the walking direction (odometry yaw 90°: along x).
    ahead = master_state(0, contact=(True, False), left_foot_m=(0.3, 0.1, 0.0))
    np.testing.assert_allclose(com_goal_xy(ahead, None, 0.5), [0.3, 0.05])  # all of x, half of y
    turned = master_state(0, contact=(True, False), yaw_rad=np.pi / 2,
                          left_foot_m=(-0.1, 0.0, 0.0), right_foot_m=(0.1, 0.0, 0.0))  # fmt: skip
    np.testing.assert_allclose(com_goal_xy(turned, None, 0.5), [-0.05, 0.0], atol=1e-12)
    # Single support measured from a given double-support middle, not the current one.
    wide = master_state(0, contact=(False, True), left_foot_m=(0.0, 0.3, 0.05))
    np.testing.assert_allclose(com_goal_xy(wide, None, 0.5), [0.0, 0.0], atol=1e-12)  # mid y 0.1
    np.testing.assert_allclose(com_goal_xy(wide, None, 0.5, np.zeros(2)), [0.0, -0.05])
    np.testing.assert_allclose(step_toward(np.zeros(2), np.array([3.0, 4.0]), 1.0), [0.6, 0.8])
    np.testing.assert_allclose(step_toward(np.zeros(2), np.array([0.3, 0.4]), 1.0), [0.3, 0.4])


def test_walking_odometry_advances_every_target():
    source = TablisSource(TablisSourceConfig(com_max_speed_mps=100.0))
    samples = []
    for k in range(5):
        source.push(master_state(k * STEP_NS, odometry_x_m=0.1 * k))
        samples.append(source.sample(k * 0.002))
    x0, x4 = samples[0].poses, samples[-1].poses
    for row in (WAIST, HEAD, LEFT_HAND, RIGHT_HAND, LEFT_FOOT, RIGHT_FOOT):
        assert x4[row, 0] - x0[row, 0] == pytest.approx(0.4), row
    # Turned odometry: the waist and head face its yaw.
    source.push(master_state(9 * STEP_NS, odometry_x_m=0.4, yaw_rad=0.3))
    turned = source.sample(0.02)
    np.testing.assert_allclose(turned.poses[WAIST, 3:], quat_from_rpy(0.0, 0.0, 0.3))
    np.testing.assert_allclose(turned.poses[HEAD, 3:], quat_from_rpy(0.0, 0.0, 0.3))


def test_no_new_master_state_means_no_new_sample_and_the_tracker_drops_out():
    source = make_source("tablis")
    assert isinstance(source, TablisSource)
    assert source.sample(0.0) is None  # nothing pushed yet
    source.push(master_state(5 * STEP_NS))
    first = source.sample(0.010)
    assert first is not None and first.t_s == 0.010 and source.sample_stamp_ns == 5 * STEP_NS
    # The same master state polled again (the master stream stopped): the same sample.
    assert source.sample(0.012) is first
    source.push(master_state(5 * STEP_NS))  # a duplicate of the same cycle
    assert source.sample(0.014) is first
    # Through the tracker: it drops out after input_timeout_s and holds with both feet landed.
    # (The tracker's clock goes on from the polls above: a sample is never from its future.)
    tracker = OperatorTracker(_robot_initial(), TrackerConfig(countdown_s=0.0))
    t0 = 0.014
    out = tracker.step(t0, source.sample(t0))
    assert out.accepted and not out.dropout
    for k in range(1, 100):
        out = tracker.step(t0 + k * 0.002, source.sample(t0 + k * 0.002))
    assert out.dropout and not out.accepted
    assert out.rejected == dict.fromkeys(("invalid", "teleport", "stale", "future"), 0)
    assert out.targets.left_contact_intent == ContactIntent.LANDED
    assert out.targets.right_contact_intent == ContactIntent.LANDED
    # The master comes back: new samples are accepted again.
    source.push(master_state(6 * STEP_NS))
    out = tracker.step(t0 + 0.2, source.sample(t0 + 0.2))
    assert out.accepted and not out.dropout


def test_master_restart_is_new_data_re_anchored_where_the_walk_left_off():
    source = TablisSource(TablisSourceConfig(com_max_speed_mps=100.0))
    source.push(master_state(10 * STEP_NS, odometry_x_m=0.8))
    before = source.sample(0.0)
    assert before is not None and source.restarts == 0
    # The master restarted: its clock and odometry start over at the origin.
    source.push(master_state(0, odometry_x_m=0.0))
    after = source.sample(0.5)
    assert after is not None and after.t_s == 0.5 and source.restarts == 1
    # The targets continue where the walk left off instead of jumping 0.8 m back.
    np.testing.assert_allclose(after.poses[:, :3], before.poses[:, :3], atol=1e-12)
    # Walking on after the restart advances from there.
    source.push(master_state(STEP_NS, odometry_x_m=0.1))
    later = source.sample(0.502)
    np.testing.assert_allclose(
        later.poses[LEFT_FOOT, :3], before.poses[LEFT_FOOT, :3] + [0.1, 0, 0]
    )
    # A restart whose clock runs on (paced on the slave) but whose odometry started over.
    source.push(master_state(50 * STEP_NS, odometry_x_m=0.0, yaw_rad=0.5))
    turned = source.sample(0.6)
    assert source.restarts == 2
    np.testing.assert_allclose(turned.poses[WAIST, 3:], later.poses[WAIST, 3:], atol=1e-9)
    mid = 0.5 * (turned.poses[LEFT_FOOT, :2] + turned.poses[RIGHT_FOOT, :2])
    mid_before = 0.5 * (later.poses[LEFT_FOOT, :2] + later.poses[RIGHT_FOOT, :2])
    np.testing.assert_allclose(mid, mid_before, atol=1e-9)


def test_non_finite_master_pose_is_rejected_by_the_tracker_and_does_not_stick():
    source = TablisSource()
    source.push(master_state(0))
    good = source.sample(0.0)
    bad_state = master_state(STEP_NS, left_foot_m=(np.nan, 0.1, 0.0))
    source.push(bad_state)
    bad = source.sample(0.002)
    with pytest.raises(InputRejected) as err:
        bad.validated()
    assert err.value.field == "left_foot.position"
    np.testing.assert_allclose(bad.poses[WAIST, :2], good.poses[WAIST, :2])
    source.push(master_state(2 * STEP_NS))
    assert np.isfinite(source.sample(0.004).poses).all()
    tracker = OperatorTracker(_robot_initial(), TrackerConfig(countdown_s=0.0))
    tracker.step(0.0, good)
    out = tracker.step(0.002, bad)
    assert out.rejection is not None and out.rejected["invalid"] == 1


def test_negative_floor_force_is_clipped_to_zero():
    source = TablisSource()
    source.push(master_state(0, force_n=(-3.0, 40.0)))
    sample = source.sample(0.0)
    assert (sample.left_foot_force_n, sample.right_foot_force_n) == (0.0, 40.0)


def _robot_initial():
    from tablis_teleop.core.kinematics.robot_model import load_robot
    from tablis_teleop.core.kinematics.whole_body_ik import targets_from_posture

    robot = load_robot("talos")
    return targets_from_posture(robot, robot.q_initial)


def test_resume_after_a_link_outage_continues_where_the_robot_held():
    # The operator walked on 0.6 m while the link was down (2 s of master time): the first
    # state after the outage must not make the targets leap 0.6 m ahead.
    source = TablisSource(TablisSourceConfig(com_max_speed_mps=100.0))
    source.push(master_state(10 * STEP_NS, odometry_x_m=0.2))
    before = source.sample(0.0)
    source.push(master_state(10 * STEP_NS + 2 * 10**9, odometry_x_m=0.8))
    after = source.sample(2.0)
    assert source.resumes == 1 and source.restarts == 0
    np.testing.assert_allclose(after.poses[LEFT_FOOT, :3], before.poses[LEFT_FOOT, :3], atol=1e-12)
    # A short gap (a late packet) is ordinary walking: the targets follow the odometry.
    source.push(master_state(10 * STEP_NS + 2 * 10**9 + 50 * STEP_NS, odometry_x_m=0.85))
    later = source.sample(2.05)
    assert source.resumes == 1
    np.testing.assert_allclose(
        later.poses[LEFT_FOOT, :3], before.poses[LEFT_FOOT, :3] + [0.05, 0, 0], atol=1e-12
    )
