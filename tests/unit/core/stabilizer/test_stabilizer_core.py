"""The stabilizer cycle on synthetic sensor samples: pass-through, signs of each feedback."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.kinematics.robot_model import FEET, load_robot
from tablis_teleop.core.stabilizer.command_guard import EffectiveCommand
from tablis_teleop.core.stabilizer.compliance import distribute_zmp
from tablis_teleop.core.stabilizer.stabilizer import Stabilizer, StabilizerConfig, leg_ik_robot
from tablis_teleop.core.stabilizer.types import (
    ImuSample,
    SlaveSensors,
    StabilizerMode,
    SupportState,
)
from tablis_teleop.core.types import LimbWrench

DT = 0.002


@pytest.fixture(scope="module")
def robot():
    return load_robot("talos")


def command(robot, q=None) -> EffectiveCommand:
    q = np.array(robot.q_initial if q is None else q)
    com = np.array(pin.centerOfMass(robot.model, robot.model.createData(), q, False))
    return EffectiveCommand(q, np.zeros(robot.nv), com, np.array([com[0], com[1], 0.0]),
                            StabilizerMode.ACTIVE, 0.0, None)  # fmt: skip


def sensors(robot, q, zmp_xy, stamp_ns=0, loads=(True, True), extra_torque=None) -> SlaveSensors:
    """Encoders and IMU that match ``q``; sole wrenches that put the ZMP at ``zmp_xy``."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    soles = [data.oMf[robot.frame_ids[f]] for f in FEET]
    weight = robot.mass_kg * 9.80665
    polygons = [np.asarray(robot.sole_polygons_m[f]) + s.translation[:2]
                for f, s in zip(FEET, soles, strict=True)]  # fmt: skip
    origins = [
        s.translation[:2] if loaded else None for s, loaded in zip(soles, loads, strict=True)
    ]
    targets = distribute_zmp(np.asarray(zmp_xy), weight, origins[0], origins[1],
                             polygons[0] if loads[0] else None,
                             polygons[1] if loads[1] else None)[:2]  # fmt: skip
    wrenches = []
    for i, (sole, target) in enumerate(zip(soles, targets, strict=True)):
        if target is None:
            wrenches.append(LimbWrench())
            continue
        cop = target.cop_world_m - sole.translation[:2]
        force = np.array([0.0, 0.0, target.normal_force_n])
        torque = np.array([cop[1] * force[2], -cop[0] * force[2], 0.0])
        if extra_torque is not None:
            torque = torque + extra_torque[i]
        wrenches.append(LimbWrench(force, torque, force, torque, True))
    return SlaveSensors(
        stamp_ns=stamp_ns, joint_names=robot.joint_names, positions_rad=np.array(q[7:]),
        velocities_radps=np.zeros(robot.n_joints), efforts_nm=np.zeros(robot.n_joints),
        imu=ImuSample(np.array(q[3:7])), left_hand=LimbWrench(), right_hand=LimbWrench(),
        left_foot=wrenches[0], right_foot=wrenches[1], zmp_measured_m=np.zeros(3),
        zmp_measured_valid=True,
    )  # fmt: skip


def run(stabilizer, robot, cycles, zmp_xy=None, **kwargs):
    cmd = command(robot)
    zmp = cmd.zmp_ref_m[:2] if zmp_xy is None else zmp_xy
    out = None
    for k in range(cycles):
        out = stabilizer.step(sensors(robot, cmd.q, zmp, k * 2_000_000, **kwargs), cmd, DT)
    return cmd, out


def test_the_stabilizer_ik_keeps_legs_com_and_pelvis_only(robot):
    lean = leg_ik_robot(robot)
    constraints = lean.config.constraints
    assert constraints.left_hand.weight_vector().max() == 0.0
    assert constraints.head.weight_vector().max() == 0.0
    references = set(constraints.joint_reference.joints)
    assert not any(name.startswith("leg_") for name in references)
    assert {"torso_1_joint", "arm_left_1_joint", "head_2_joint"} <= references


def test_consistent_sensors_give_back_the_command_exactly(robot):
    stabilizer = Stabilizer(robot)
    cmd, out = run(stabilizer, robot, 20)
    np.testing.assert_array_equal(out.positions_rad, cmd.q[7:])
    assert out.state.support == SupportState.DOUBLE
    np.testing.assert_allclose(out.state.zmp_measured_m[:2], cmd.zmp_ref_m[:2], atol=1e-9)
    np.testing.assert_allclose(out.state.dcm_error_m, 0.0, atol=1e-9)


def test_disabled_is_a_pass_through(robot):
    stabilizer = Stabilizer(robot, StabilizerConfig(enabled=False))
    cmd, out = run(stabilizer, robot, 20, zmp_xy=np.array([0.08, 0.05]))
    np.testing.assert_array_equal(out.positions_rad, cmd.q[7:])
    assert out.state.mode == StabilizerMode.PASSTHROUGH


def test_ankle_yields_to_an_excess_moment(robot):
    stabilizer = Stabilizer(robot)
    # The left sole presses 5 N m more on its +y edge than the distribution wants.
    extra = [np.array([5.0, 0.0, 0.0]), np.zeros(3)]
    run(stabilizer, robot, 50, extra_torque=extra)
    roll, pitch = stabilizer.ankle_offset[0]
    assert roll > 0.0  # lifts the +y edge
    assert abs(pitch) < 0.1 * roll
    assert abs(stabilizer.ankle_offset[1][0]) < roll


def test_zmp_ahead_of_the_desired_one_moves_the_com_forward(robot):
    stabilizer = Stabilizer(robot, StabilizerConfig(dcm_feedback_gain_per_s=0.0))
    cmd = command(robot)
    _, out = run(stabilizer, robot, 100, zmp_xy=cmd.zmp_ref_m[:2] + np.array([0.02, 0.0]))
    assert stabilizer.com_offset[0] > 1e-3
    assert abs(stabilizer.com_offset[1]) < 0.1 * stabilizer.com_offset[0]
    # ... and the IK puts the commanded COM there.
    data = robot.model.createData()
    q_out = np.concatenate([out.q[:7], out.positions_rad])
    com = pin.centerOfMass(robot.model, data, q_out, False)
    assert com[0] - cmd.com_ref_m[0] == pytest.approx(stabilizer.com_offset[0], abs=2e-3)


def test_more_load_on_the_left_than_wanted_raises_the_left_sole(robot):
    stabilizer = Stabilizer(robot)
    cmd = command(robot)
    # The ZMP measured 3 cm to the left of the reference: the left sole carries too much.
    run(stabilizer, robot, 50, zmp_xy=cmd.zmp_ref_m[:2] + np.array([0.0, 0.03]))
    assert stabilizer.foot_z_difference_m > 0.0


def test_unloaded_feet_mean_no_feedback(robot):
    stabilizer = Stabilizer(robot)
    cmd, out = run(stabilizer, robot, 20, loads=(False, False))
    assert out.state.support == SupportState.NONE
    np.testing.assert_array_equal(out.positions_rad, cmd.q[7:])


def test_sensors_without_the_robot_joints_are_rejected(robot):
    stabilizer = Stabilizer(robot)
    cmd = command(robot)
    sample = sensors(robot, cmd.q, cmd.zmp_ref_m[:2])
    sample = dataclasses.replace(sample, joint_names=("x",) * robot.n_joints)
    with pytest.raises(InputRejected):
        stabilizer.step(sample, cmd, DT)


def test_same_inputs_same_outputs(robot):
    a, b = Stabilizer(robot), Stabilizer(robot)
    extra = [np.array([3.0, -2.0, 0.0]), np.array([1.0, 1.0, 0.0])]
    _, out_a = run(a, robot, 30, extra_torque=extra)
    _, out_b = run(b, robot, 30, extra_torque=extra)
    np.testing.assert_array_equal(out_a.positions_rad, out_b.positions_rad)


def held_load(robot, q, zmp_xy, stamp_ns, hand_force_n):
    """Sensors of ``q`` with ``hand_force_n`` (world) on each hand, its weight on the soles."""
    s = sensors(robot, q, zmp_xy, stamp_ns)
    hand = LimbWrench(force_world_n=np.asarray(hand_force_n, dtype=float), in_contact=True)
    return dataclasses.replace(s, left_hand=hand, right_hand=hand)


def test_hands_that_take_over_the_robots_weight_leave_no_balance_shift(robot):
    """Hands pulled up by more than the robot's weight: the shift of the loads before is dropped.

    As the support m g - sum(F_z) falls towards zero the shift saturates; once the
    hands carry the robot there is no standing balance to correct, so it is zero
    again (it stayed saturated before this was fixed).
    """
    cmd = command(robot)
    weight = robot.mass_kg * 9.80665
    config = StabilizerConfig(hand_load_compensation=True, hand_load_time_constant_s=0.002)
    stabilizer = Stabilizer(robot, config)
    k = 0
    for share in (0.45, 0.6):  # each hand: nearly half the weight up, then more than half
        for _ in range(20):
            force = (0.0, 0.0, share * weight)
            stabilizer.step(held_load(robot, cmd.q, cmd.zmp_ref_m[:2], k * 2_000_000, force),
                            cmd, DT)  # fmt: skip
            k += 1
        if share < 0.5:
            assert np.abs(stabilizer.hand_load_shift).max() > 1e-3
    assert stabilizer.hand_load_n.sum() > weight
    np.testing.assert_array_equal(stabilizer.hand_load_shift, 0.0)


def test_a_load_held_ahead_leans_the_com_back_until_it_balances(robot):
    """34 N down on each hand (a 7 kg pallet) ahead of the COM: the IK's COM target moves back.

    The soles read the ZMP of robot and load at the command's ZMP (balanced), so
    only the load compensation can move the COM; by the static balance point it
    goes back by Σ (x_hand − x_com) W / (m g + W).
    """
    cmd = command(robot)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, cmd.q)
    hands_x = np.mean([data.oMf[robot.frame_ids[h]].translation[0]
                       for h in ("left_hand", "right_hand")])  # fmt: skip
    assert hands_x - cmd.com_ref_m[0] > 0.1  # the hands are ahead of the COM
    force = np.array([0.0, 0.0, -34.0])
    weight = robot.mass_kg * 9.80665
    expected = -2 * 34.0 * (hands_x - cmd.com_ref_m[0]) / (weight + 2 * 34.0)
    on = Stabilizer(robot, StabilizerConfig(hand_load_compensation=True))
    off = Stabilizer(robot, StabilizerConfig(hand_load_compensation=False))
    outs = {}
    for name, stabilizer in (("on", on), ("off", off)):
        for k in range(2500):  # 5 s, ten low-pass time constants
            out = stabilizer.step(held_load(robot, cmd.q, cmd.zmp_ref_m[:2], k * 2_000_000, force),
                                  cmd, DT)  # fmt: skip
        outs[name] = out
    np.testing.assert_allclose(on.hand_load_shift[0], -expected, rtol=0.02)
    assert abs(on.hand_load_shift[1]) < 1e-3  # both hands alike: no sideways shift
    com_on = pin.centerOfMass(robot.model, robot.model.createData(), outs["on"].q, False)
    com_off = pin.centerOfMass(robot.model, robot.model.createData(), outs["off"].q, False)
    assert com_on[0] - cmd.com_ref_m[0] < 0.5 * expected  # leaned back (expected < 0)
    assert abs(com_off[0] - cmd.com_ref_m[0]) < 1e-3  # without it: the load is ignored


def on_a_step(robot, knee_bend_rad=0.4):
    """The half-sitting posture with the left sole raised 0.071 m, level (bent left knee)."""
    q = np.array(robot.q_initial)
    for joint, share in (("leg_left_3_joint", -0.5), ("leg_left_4_joint", 1.0),
                         ("leg_left_5_joint", -0.5)):  # fmt: skip
        q[robot.model.joints[robot.model.getJointId(joint)].idx_q] += share * knee_bend_rad
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return q, data.oMf[robot.frame_ids[FEET[0]]].translation.copy()


def test_a_sole_on_a_detected_step_is_a_support_foot(robot):
    # Single support on the left sole, which stands on a 0.071 m step; the measured ZMP
    # 2 cm ahead of the sole's middle. Without the floor under each foot the left sole reads
    # as swinging (0.071 m above the right one) and nothing balances the robot.
    q, left = on_a_step(robot)
    cmd = command(robot, q)
    zmp = left[:2] + np.array([0.02, 0.0])
    blind = Stabilizer(robot)
    for k in range(20):
        out = blind.step(sensors(robot, q, zmp, k * 2_000_000, loads=(True, False)), cmd, DT)
    assert out.state.support == SupportState.NONE
    np.testing.assert_array_equal(out.positions_rad, cmd.q[7:])
    told = Stabilizer(robot)
    for k in range(20):
        s = sensors(robot, q, zmp, k * 2_000_000, loads=(True, False))
        out = told.step(s, cmd, DT, floor_heights_m=(float(left[2]), 0.0))
    assert out.state.support == SupportState.LEFT
    assert np.abs(out.positions_rad - cmd.q[7:]).max() > 1e-4


def test_floors_at_the_lower_sole_change_nothing(robot):
    cmd = command(robot)
    zmp = cmd.zmp_ref_m[:2] + np.array([0.02, 0.01])
    outs = []
    for floors in (None, (0.0, 0.0)):
        stabilizer = Stabilizer(robot)
        for k in range(30):
            out = stabilizer.step(sensors(robot, cmd.q, zmp, k * 2_000_000), cmd, DT, floors)
        outs.append(out.positions_rad)
    np.testing.assert_allclose(outs[0], outs[1], atol=1e-12)


@pytest.mark.parametrize("bad", [(float("nan"), 0.0), (0.0, float("inf"))])
def test_non_finite_floor_heights_are_refused(robot, bad):
    cmd = command(robot)
    with pytest.raises(ValueError, match="floor heights"):
        Stabilizer(robot).step(sensors(robot, cmd.q, cmd.zmp_ref_m[:2]), cmd, DT, bad)


def test_double_support_soles_yield_only_to_horizontal_force_beyond_their_share(robot):
    # The placement rule on its own (Stabilizer._update_placement): in double support each
    # sole yields to the horizontal force it carries beyond its share of the vertical load.
    stabilizer = Stabilizer(robot)
    feet = [pin.SE3.Identity(), pin.SE3.Identity()]
    both = [True, True]
    in_proportion = [np.array([30.0, 6.0, 600.0]), np.array([10.0, 2.0, 200.0])]  # 3 : 1
    stabilizer._update_placement(both, both, feet, feet, in_proportion, DT)
    np.testing.assert_array_equal(stabilizer.foot_xy_offset, 0.0)  # nothing to yield to
    squeeze = [np.array([20.0, 0.0, 400.0]), np.array([-20.0, 0.0, 400.0])]
    stabilizer._update_placement(both, both, feet, feet, squeeze, DT)
    left, right = stabilizer.foot_xy_offset
    assert left[0] > 0.0 and right[0] == -left[0] and left[1] == right[1] == 0.0
