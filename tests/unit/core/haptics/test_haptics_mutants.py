"""Behaviour the mutation run of ``core/haptics`` showed the other tests leave unchecked.

Each test pins one documented behaviour that a surviving mutant changed
(mutmut 3.10, sample of 150, seed 0); the mapping and the equivalent
mutants are in the mutation notes, not here. Scenarios reuse the models and
helpers of the neighbouring haptics tests and run a few dozen cycles at most.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from test_haptic_controller import DT, MASTER, TABLIS, _only
from test_slave_feedback import sample

from sim.tablis.scenario import joint_thermal
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.haptics import terms
from tablis_teleop.core.haptics.controller import HapticController, WorkspaceConfig
from tablis_teleop.core.haptics.feedback import SlaveFeedback, SlaveFeedbackConfig
from tablis_teleop.core.haptics.floor import FootContacts, VirtualFloorConfig
from tablis_teleop.core.types import LIMBS

LEFT_FOOT = LIMBS.index("left_foot")
JOINT = TABLIS.joint_names.index


def _yaw(pose) -> float:
    """Yaw (rad) of a Pose's quaternion (x, y, z, w)."""
    x, y, z, w = pose.quaternion_xyzw
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


# ------------------------------------------------------------------ master state and odometry
def test_world_poses_are_the_master_poses_placed_by_the_odometry():
    """MasterState.poses_world is documented as odometry ∘ pose, and odometry as world_T_master."""
    ctl = HapticController(MASTER, _only())  # no floor: no stance, the odometry holds
    x, y, yaw = 0.4, -0.3, 0.7
    ctl.odometry.reset((x, y, yaw))
    state = ctl.step(0.0, DT, MASTER.q_home_rad, np.zeros(MASTER.n_joints)).master
    np.testing.assert_allclose(state.odometry.position_m, [x, y, 0.0], atol=1e-12)
    assert _yaw(state.odometry) == pytest.approx(yaw, abs=1e-12)
    c, s = math.cos(yaw), math.sin(yaw)
    for master, world in zip(state.poses_master, state.poses_world, strict=True):
        p = master.position_m
        expected = [x + c * p[0] - s * p[1], y + s * p[0] + c * p[1], p[2]]
        np.testing.assert_allclose(world.position_m, expected, atol=1e-12)
        assert _yaw(world) == pytest.approx(math.remainder(_yaw(master) + yaw, math.tau), abs=1e-9)


def test_a_lone_stance_foot_stays_put_in_the_world_while_it_slides_and_turns():
    """Odometry premise: a stance foot stands still in the world, whatever it does on the master."""
    ctl = HapticController(MASTER)
    start = None
    for k in range(40):
        q = MASTER.q_home_rad.copy()
        q[JOINT("left_knee_pitch")] -= 0.05  # the left pedal sinks into the floor: stance
        q[JOINT("right_knee_pitch")] += 0.05  # the right pedal is lifted
        q[JOINT("left_hip_yaw")] += 0.004 * k  # the stance foot turns ...
        q[JOINT("left_hip_pitch")] += 0.003 * k  # ... and slides back
        state = ctl.step(k * DT, DT, q, np.zeros(MASTER.n_joints)).master
        assert state.foot_contact == (True, False)
        foot = state.poses_world[LEFT_FOOT]
        if start is None:
            start = (foot.position_m[:2].copy(), _yaw(foot))
        np.testing.assert_allclose(foot.position_m[:2], start[0], atol=1e-9)
        assert _yaw(foot) == pytest.approx(start[1], abs=1e-9)
    # The foot did move in the master frame; the master frame moved the other way.
    assert np.linalg.norm(state.poses_master[LEFT_FOOT].position_m[:2] - start[0]) > 0.05
    assert abs(_yaw(state.odometry)) > 0.1


def test_thermal_state_is_stamped_with_the_cycle_time():
    """MotorThermalState carries the cycle's stamp like the haptic and master states."""
    ctl = HapticController(MASTER, thermal=joint_thermal(TABLIS))
    out = ctl.step(1.25, DT, MASTER.q_home_rad, np.zeros(MASTER.n_joints))
    assert out.thermal is not None
    assert out.thermal.stamp_ns == 1_250_000_000 == out.haptic.stamp_ns


def test_a_missing_velocity_is_rejected_as_bad_input_not_a_crash():
    """The caller falls back on InputRejected; a None velocity must land there like a NaN does."""
    ctl = HapticController(MASTER)
    v = [0.0] * MASTER.n_joints
    v[3] = None
    with pytest.raises(InputRejected) as err:
        ctl.step(0.0, DT, MASTER.q_home_rad, v)
    assert err.value.field == "joint_state"


# ------------------------------------------------------------------ workspace walls
def test_right_limb_boxes_are_the_left_boxes_mirrored_in_y():
    """WorkspaceConfig documents the right side as the left box mirrored in y."""
    config = WorkspaceConfig(
        hand_lower_m=(-0.25, -0.20, 0.55),
        hand_upper_m=(0.80, 0.75, 1.75),
        foot_lower_m=(-0.50, -0.10, -0.20),
        foot_upper_m=(0.60, 0.55, 0.50),
    )
    boxes = config.boxes()
    for left, right in ((0, 1), (2, 3)):
        (lo, hi), (r_lo, r_hi) = boxes[left], boxes[right]
        np.testing.assert_array_equal(r_lo, [lo[0], -hi[1], lo[2]])
        np.testing.assert_array_equal(r_hi, [hi[0], -lo[1], hi[2]])
    # A right grip at y = -0.1 (the mirror of a left grip at y = 0.1) is inside its box.
    lo, hi = boxes[1]
    grip = np.array([0.3, -0.1, 1.0])
    assert np.all(lo < grip) and np.all(grip < hi)


def test_wall_push_on_a_limb_at_rest_outside_is_the_spring_without_float_errors():
    """A resting limb outside its box (zero velocity) must not divide by that velocity."""
    lo, hi = np.array([-0.5, -0.5, 0.0]), np.array([0.5, 0.5, 1.0])
    with np.errstate(all="raise"):
        force = terms.workspace_wall_force(
            np.array([0.55, 0.0, 0.5]), np.zeros(3), lo, hi, 1000.0, 50.0, 100.0
        )
    np.testing.assert_allclose(force, [-50.0, 0.0, 0.0])


# ------------------------------------------------------------------ slave feedback
def test_disabled_feedback_feeds_nothing_back_even_with_fresh_samples():
    """``enabled=False`` switches f_slave off; fresh samples must not leak through."""
    fb = SlaveFeedback(SlaveFeedbackConfig(enabled=False))
    for k in range(200):
        t = k * DT
        fb.update(sample(t, (0.0, 0.0, -100.0), (0.0, 0.0, 400.0)))
        force, _, stale = fb.step(t, DT, 0.0)
        assert not stale
        assert np.all(force == 0.0)


def test_idle_cycles_before_the_first_sample_leave_no_trace_in_the_feedback():
    """The filter restarts at a new sample's steady state after a full fade (no high-pass kick)."""
    idle = SlaveFeedback(SlaveFeedbackConfig())
    for k in range(20):  # no sample yet: fully faded
        force, _, stale = idle.step(k * DT, DT, 0.0)
        assert stale and np.all(force == 0.0)
    fresh = SlaveFeedback(SlaveFeedbackConfig())
    for k in range(20, 120):
        t = k * DT
        for fb in (idle, fresh):
            fb.update(sample(t, (0.0, 0.0, -100.0), (0.0, 0.0, 400.0)))
        np.testing.assert_allclose(
            idle.step(t, DT, 0.0)[0], fresh.step(t, DT, 0.0)[0], rtol=0.0, atol=1e-12
        )


# ------------------------------------------------------------------ virtual floor
def test_stance_thresholds_count_a_sole_exactly_at_them_as_above():
    """Hysteresis band: below contact_on_m lands, at or above contact_off_m lifts (half-open)."""
    config = VirtualFloorConfig(contact_on_m=0.0, contact_off_m=0.005)
    contacts = FootContacts(config)
    assert contacts.update((0.0, -1e-4)) == (False, True)  # exactly at contact_on: not landed
    contacts.reset((True, True))
    assert contacts.update((0.005, 0.0049)) == (False, True)  # exactly at contact_off: lifted


def test_narrowed_pedal_boxes_push_both_feet_outward_alike():
    """After a live reconfigure the right pedal's wall is the mirror of the left's, force and all."""
    ctl = HapticController(MASTER, _only(workspace=True))
    new = dataclasses.replace(
        ctl.config,
        workspace=dataclasses.replace(ctl.config.workspace, foot_lower_m=(-0.5, 0.3, -0.2)),
    )
    ctl.reconfigure(new)
    out = ctl.step(0.0, DT, MASTER.q_home_rad, np.zeros(MASTER.n_joints))
    # Home pedals are at |y| = 0.17, now outside both pedal boxes (|y| >= 0.3): pushed outward.
    walls = [out.haptic.limbs[LIMBS.index(name)].f_wlimit for name in ("left_foot", "right_foot")]
    assert walls[0][1] > 0.0 and walls[1][1] < 0.0
    assert walls[0][1] == pytest.approx(-walls[1][1])
