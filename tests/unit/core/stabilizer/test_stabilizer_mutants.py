"""Behaviour the mutation run of ``core/stabilizer`` showed the other tests leave unchecked.

Each test pins one documented behaviour that a surviving mutant changed
(mutmut 3.10, sample of 150, seed 0); the mapping and the equivalent
mutants are in the mutation notes, not here. Scenarios reuse the helpers of
the neighbouring stabilizer tests and stay short (a few hundred cycles at most).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest
from test_command_guard import lifted_posture, make_command
from test_stabilizer_compliance import SQUARE
from test_stabilizer_core import DT, command, held_load, run, sensors

from tablis_teleop.core.kinematics.robot_model import FEET, RowsConfig, load_robot, replace_config
from tablis_teleop.core.kinematics.whole_body_ik import targets_from_posture
from tablis_teleop.core.stabilizer.command_guard import CommandGuard, CommandGuardConfig
from tablis_teleop.core.stabilizer.compliance import damping_step, distribute_zmp, inset_polygon
from tablis_teleop.core.stabilizer.stabilizer import Stabilizer, StabilizerConfig
from tablis_teleop.core.stabilizer.types import StabilizerMode, SupportState
from tablis_teleop.core.stabilizer.wrench import wrench_from_point_forces, zmp_from_wrenches
from tablis_teleop.core.types import LimbWrench, StageStamp

MS = 1_000_000


@pytest.fixture(scope="module")
def robot():
    return load_robot("talos")


def com_of(robot, q) -> np.ndarray:
    return np.array(pin.centerOfMass(robot.model, robot.model.createData(), q, False))


def sole_positions(robot, q) -> list[np.ndarray]:
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return [data.oMf[robot.frame_ids[f]].translation.copy() for f in FEET]


# ------------------------------------------------------------------ command guard: validation
def test_a_valid_command_keeps_its_references_and_trace(robot):
    """The stabilizer follows the validated COM/ZMP references and the trace times the path."""
    guard = CommandGuard(robot)
    trace = (StageStamp("ik_smoother", 1, 2, 3),)
    original = make_command(robot, stamp_ns=MS, trace=trace)
    valid = guard.accept(original)
    np.testing.assert_array_equal(valid.com_ref_m, original.com_ref_m)
    np.testing.assert_array_equal(valid.zmp_ref_m, original.zmp_ref_m)
    assert valid.trace == trace


def test_a_column_of_velocities_is_flattened_like_the_positions(robot):
    """Only the number of values must match the joint names, not the array's shape."""
    guard = CommandGuard(robot)
    velocities = np.linspace(-0.1, 0.1, robot.n_joints)
    valid = guard.accept(make_command(robot, velocities_radps=velocities[:, None]))
    np.testing.assert_array_equal(valid.v[6:], velocities)


# ------------------------------------------------------------------ command guard: the hold
def test_the_hold_reports_the_com_of_the_posture_it_outputs(robot):
    """While the hold moves the robot, its COM and ZMP references follow the held posture."""
    guard = CommandGuard(robot)
    guard.reset(lifted_posture(robot))  # COM over the right sole: the hold moves it back
    start = com_of(robot, guard.effective(0, DT, (False, True)).q)
    for k in range(1, 200):
        held = guard.effective(k * 2 * MS, DT, (False, True))
    assert held.mode == StabilizerMode.HOLDING
    com = com_of(robot, held.q)
    assert abs(com[1] - start[1]) > 5e-3  # the hold has moved the COM
    np.testing.assert_allclose(held.com_ref_m, com, atol=1e-12)
    np.testing.assert_allclose(held.zmp_ref_m[:2], com[:2], atol=1e-12)


def test_the_hold_stands_a_tilted_pelvis_upright(robot):
    """The hold posture has the pelvis upright, not wherever the feet and COM leave it."""
    q = np.array(robot.q_initial)
    q[3:7] = pin.Quaternion(pin.utils.rpyToMatrix(0.0, 0.08, 0.0)).coeffs()  # pitched forward
    guard = CommandGuard(robot, CommandGuardConfig(hold_speed_fraction=1.0))
    guard.reset(q)
    for k in range(200):
        held = guard.effective(k * 2 * MS, DT)
    pelvis = targets_from_posture(robot, held.q).base.rotation
    assert pelvis[2, 2] == pytest.approx(1.0, abs=1e-6)


# ------------------------------------------------------------------ compliance helpers
def test_a_zero_margin_returns_the_polygon_exactly_as_given():
    """No inset at all: the vertices come back untouched, a repeated closing vertex included."""
    closed = np.vstack([SQUARE, SQUARE[:1]])
    np.testing.assert_array_equal(inset_polygon(closed, 0.0), closed)


def test_an_inset_of_exactly_the_half_width_collapses_to_the_centroid():
    """A margin equal to the inradius leaves no area: the polygon becomes its centroid."""
    np.testing.assert_array_equal(inset_polygon(SQUARE, 0.05), [[0.0, 0.0]])


def test_right_single_support_carries_everything_inside_its_sole():
    """The mirror of the left-only case: the right sole takes the load, CoP clamped into it."""
    right = np.array([0.0, -0.1])
    left_target, right_target, alpha = distribute_zmp(
        np.array([0.5, -0.1]), 800.0, None, right, None, SQUARE + right
    )
    assert left_target is None and alpha == 0.0 and right_target.normal_force_n == 800.0
    np.testing.assert_allclose(right_target.cop_world_m, [0.1, -0.1])


def test_coincident_sole_origins_share_the_load_equally():
    """Both origins at one point give no split direction: half the load on each foot."""
    origin = np.array([0.0, 0.0])
    left_target, right_target, alpha = distribute_zmp(
        np.array([0.02, 0.01]), 800.0, origin, origin, SQUARE, SQUARE
    )
    assert alpha == 0.5
    assert left_target.normal_force_n == right_target.normal_force_n == 400.0


def test_soles_one_micrometre_apart_still_split_by_position():
    """Only origins closer than |l − r|² = 1e-12 m² count as coincident; 1 µm still splits."""
    left, right = np.array([1e-6, 0.0]), np.array([0.0, 0.0])
    _, _, alpha = distribute_zmp(left.copy(), 800.0, left, right, SQUARE, SQUARE)
    assert alpha == 1.0  # the desired ZMP on the left origin: all on the left foot


def test_float32_offsets_are_integrated_in_double_precision():
    """The damping step computes in float64 whatever the offset's dtype (no float32 round-off)."""
    offset = np.array([0.1, -0.3], dtype=np.float32)
    out = damping_step(offset, 0.0, 1.0, 0.5, 1.0, DT)
    assert out.dtype == np.float64
    expected = offset.astype(np.float64) * math.exp(-DT / 0.5)
    np.testing.assert_array_equal(out, expected)


def test_integer_point_forces_give_a_float_wrench():
    """The wrench is the documented float64 vector even for integer inputs (no int arrays)."""
    force, torque = wrench_from_point_forces(
        [[0, 0, 0], [1, 0, 0]], [[0, 0, 3], [0, 0, 1]], [0, 0, 0]
    )
    assert force.dtype == np.float64 and torque.dtype == np.float64
    np.testing.assert_array_equal(force, [0.0, 0.0, 4.0])
    np.testing.assert_array_equal(torque, [0.0, -1.0, 0.0])


# ------------------------------------------------------------------ stabilizer: state record
def test_the_state_reports_the_sample_stamp_and_the_command_zmp_reference(robot):
    """StabilizerState carries the sensor sample's stamp and the ZMP reference it tracked."""
    cmd = command(robot)
    out = Stabilizer(robot).step(sensors(robot, cmd.q, cmd.zmp_ref_m[:2], 123 * MS), cmd, DT)
    assert out.state.stamp_ns == 123 * MS
    np.testing.assert_array_equal(out.state.zmp_ref_m, cmd.zmp_ref_m)
    np.testing.assert_allclose(out.state.zmp_error_m, 0.0, atol=1e-9)


def test_the_sole_height_offsets_are_opposite_halves_of_the_difference(robot):
    """The left sole goes up by half the height difference and the right one down by half."""
    stabilizer = Stabilizer(robot)
    left_of_ref = command(robot).zmp_ref_m[:2] + np.array([0.0, 0.03])  # left sole overloaded
    _, out = run(stabilizer, robot, 50, zmp_xy=left_of_ref)
    d = stabilizer.foot_z_difference_m
    assert d > 1e-4
    assert out.state.left_foot_z_offset_m == 0.5 * d
    assert out.state.right_foot_z_offset_m == -0.5 * d


def test_output_velocities_are_the_backward_difference_of_the_positions(robot):
    """From the second cycle on, the joint velocities are (q_k − q_{k−1}) / dt."""
    stabilizer = Stabilizer(robot, StabilizerConfig(enabled=False))
    first, second = command(robot), command(robot)
    second.q[7:] += np.linspace(-1e-3, 1e-3, robot.n_joints)
    zmp = first.zmp_ref_m[:2]
    stabilizer.step(sensors(robot, first.q, zmp, 0), first, DT)
    out = stabilizer.step(sensors(robot, first.q, zmp, 2 * MS), second, DT)
    np.testing.assert_allclose(out.velocities_radps, (second.q[7:] - first.q[7:]) / DT)


def test_the_dcm_reference_of_a_moving_com_reference_leads_it_by_v_over_omega(robot):
    """The filtered reference velocity settles at the reference's speed: ξ_ref = c_ref + v/ω."""
    stabilizer = Stabilizer(robot)
    cmd = command(robot)
    velocity = np.array([0.05, 0.0, 0.0])
    for k in range(200):  # 0.4 s, 24 time constants of the 8 Hz low-pass
        moving = dataclasses.replace(cmd, com_ref_m=cmd.com_ref_m + velocity * k * DT)
        out = stabilizer.step(sensors(robot, cmd.q, cmd.zmp_ref_m[:2], k * 2 * MS), moving, DT)
    floor = min(p[2] for p in sole_positions(robot, cmd.q))
    omega = math.sqrt(9.80665 / (moving.com_ref_m[2] - floor))
    np.testing.assert_allclose(out.state.dcm_ref_m - moving.com_ref_m, velocity / omega, atol=1e-7)


@pytest.mark.parametrize("dtype", [np.float32, np.longdouble])
def test_encoder_readings_of_any_float_dtype_are_read_as_float64(robot, dtype):
    """Positions arrive as float32 or extended precision too: they are read as float64 values."""
    cmd = command(robot)
    zmp = cmd.zmp_ref_m[:2] + np.array([0.02, 0.01])
    outs = []
    for as_given in (True, False):
        stabilizer = Stabilizer(robot)
        for k in range(5):
            s = sensors(robot, cmd.q, zmp, k * 2 * MS)
            positions = np.asarray(s.positions_rad).astype(dtype)
            if not as_given:
                positions = positions.astype(np.float64)
            out = stabilizer.step(dataclasses.replace(s, positions_rad=positions), cmd, DT)
        outs.append(out)
    np.testing.assert_array_equal(outs[0].positions_rad, outs[1].positions_rad)
    np.testing.assert_array_equal(outs[0].state.com_measured_m, outs[1].state.com_measured_m)


# ------------------------------------------------------------------ stabilizer: support and feet
def test_with_a_zero_swing_height_the_soles_on_the_floor_are_support_feet(robot):
    """Swinging means above floor + swing_height_m; a sole exactly at that height stands."""
    stabilizer = Stabilizer(robot, StabilizerConfig(swing_height_m=0.0))
    _, out = run(stabilizer, robot, 3)
    assert out.state.support == SupportState.DOUBLE


def test_a_sole_on_the_floor_but_unloaded_relaxes_its_ankle(robot):
    """Only a loaded sole yields to its ankle-moment error; an unloaded one holds no moment."""
    stabilizer = Stabilizer(robot)
    cmd = command(robot)
    left = sole_positions(robot, cmd.q)[0]
    _, out = run(
        stabilizer, robot, 20, zmp_xy=left[:2] + np.array([0.02, 0.0]), loads=(True, False)
    )
    assert out.state.support == SupportState.LEFT
    assert np.abs(out.state.left_foot_rotation_offset_rad).max() > 1e-4  # the loaded one yields
    np.testing.assert_array_equal(out.state.right_foot_rotation_offset_rad, 0.0)


def test_a_swing_sole_target_moves_by_the_integral_of_its_placement_error(robot):
    """A stance-leg deflection leaves the swing sole off: its target moves by ∫ k e dt."""
    stabilizer = Stabilizer(robot)
    config = stabilizer.config
    q_cmd = lifted_posture(robot)  # left sole 5 cm up, COM over the right one
    cmd = command(robot, q_cmd)
    q_measured = np.array(q_cmd)
    q_measured[robot.model.joints[robot.model.getJointId("leg_left_3_joint")].idx_q] += 0.05
    right = sole_positions(robot, q_cmd)[1]
    error = (sole_positions(robot, q_cmd)[0] - sole_positions(robot, q_measured)[0])[:2]
    assert np.abs(error).max() > 0.01
    cycles = 10
    for k in range(cycles):
        s = sensors(robot, q_measured, right[:2], k * 2 * MS, loads=(False, True))
        out = stabilizer.step(s, cmd, DT)
    assert out.state.support == SupportState.RIGHT
    expected = cycles * config.swing_placement_gain_per_s * DT * error
    np.testing.assert_allclose(stabilizer.foot_xy_offset[0], expected, rtol=1e-6)
    np.testing.assert_array_equal(stabilizer.foot_xy_offset[1], 0.0)


def test_a_measured_zmp_in_the_edge_band_does_not_drive_the_com_admittance(robot):
    """In the margin band the feet are tipping, not tracking: no ZMP admittance on the COM."""
    stabilizer = Stabilizer(robot)
    cmd = command(robot)
    band = np.array([0.1, cmd.zmp_ref_m[1]])  # inside the sole (0.105), outside the inset (0.09)
    _, out = run(stabilizer, robot, 20, zmp_xy=band)
    assert out.state.support == SupportState.DOUBLE
    np.testing.assert_allclose(out.state.zmp_measured_m[:2], band, atol=1e-9)
    np.testing.assert_allclose(out.state.com_offset_m, 0.0, atol=1e-12)


# ------------------------------------------------------------------ stabilizer: IK targets
def test_the_ik_com_target_moves_back_by_the_hand_load_shift(robot):
    """The IK's COM target is c_ref + Δc − s (the state's com_offset_m): the body leans back."""
    config = StabilizerConfig(
        hand_load_compensation=True,
        hand_load_time_constant_s=0.002,
        com_admittance_gain_per_s2=0.0,
        ik_iterations=10,
    )
    stabilizer = Stabilizer(robot, config)
    cmd = command(robot)
    for k in range(30):
        s = held_load(robot, cmd.q, cmd.zmp_ref_m[:2], k * 2 * MS, [0.0, 0.0, -34.0])
        out = stabilizer.step(s, cmd, DT)
    assert stabilizer.hand_load_shift[0] > 5e-3  # the load's balance point is ahead
    np.testing.assert_allclose(out.state.com_offset_m[:2], -stabilizer.hand_load_shift, atol=1e-12)
    com = com_of(robot, out.q)
    np.testing.assert_allclose(com[:2], (cmd.com_ref_m + out.state.com_offset_m)[:2], atol=1e-3)


def test_hands_carrying_the_whole_weight_give_no_balance_shift(robot):
    """At Σ f_z = m g the hands hold the robot up: no standing balance, so no shift (no 0/0)."""
    config = StabilizerConfig(hand_load_compensation=True, hand_load_time_constant_s=0.001)
    stabilizer = Stabilizer(robot, config)
    cmd = command(robot)
    weight = robot.mass_kg * config.gravity_mps2
    s = sensors(robot, cmd.q, cmd.zmp_ref_m[:2])
    s = dataclasses.replace(
        s, left_hand=LimbWrench(force_world_n=np.array([0.0, 0.0, weight]), in_contact=True)
    )
    # A 25 Hz cycle is 40 low-pass time constants: the filter takes the sample whole.
    out = stabilizer.step(s, cmd, 0.04)
    assert stabilizer.hand_load_n.sum() == weight  # exactly the boundary case
    np.testing.assert_array_equal(stabilizer.hand_load_shift, 0.0)
    assert np.all(np.isfinite(out.state.com_offset_m))


def test_an_attitude_offset_of_exactly_one_nanoradian_is_not_round_off(robot):
    """Offsets *below* 1 nrad skip the IK; exactly 1 nrad is a correction the IK must make.

    Sets the public ``attitude_offset`` directly (with the attitude gain off so the
    cycle keeps it): no sensor sample produces an offset of exactly 1e-9 rad.
    """
    stabilizer = Stabilizer(robot, StabilizerConfig(attitude_gain_per_s=0.0))
    stabilizer.attitude_offset = np.array([1e-9, 0.0])
    cmd = command(robot)
    out = stabilizer.step(sensors(robot, cmd.q, cmd.zmp_ref_m[:2]), cmd, DT)
    assert stabilizer.attitude_offset[0] == 1e-9
    assert np.any(out.positions_rad != cmd.q[7:])  # the IK ran


def test_an_ik_without_com_rows_reports_no_com_residual(robot):
    """A robot whose IK has no COM constraint reports a zero COM residual, not a made-up one."""
    constraints = dataclasses.replace(
        robot.config.constraints, com=RowsConfig(("x", "y", "z"), (0.0,))
    )
    no_com = replace_config(robot, constraints=constraints)
    stabilizer = Stabilizer(no_com)
    cmd = command(no_com)
    _, out = run(stabilizer, no_com, 5, zmp_xy=cmd.zmp_ref_m[:2] + np.array([0.02, 0.0]))
    assert np.any(out.positions_rad != cmd.q[7:])  # the IK ran
    assert out.state.ik_com_residual_m == 0.0
    assert out.state.ik_feet_residual_m < 1e-3


def test_a_single_point_force_gives_its_own_wrench():
    """One contact point: its force, and the moment of its lever arm about the origin."""
    force, torque = wrench_from_point_forces([[0.1, 0.0, 0.0]], [[0.0, 0.0, 10.0]], [0, 0, 0])
    np.testing.assert_array_equal(force, [0.0, 0.0, 10.0])
    np.testing.assert_allclose(torque, [0.0, -1.0, 0.0], atol=1e-15)


def test_no_point_forces_give_a_zero_force_and_a_zero_3d_moment():
    """No contact points: the zero wrench, with the same (3,) shapes as any other."""
    force, torque = wrench_from_point_forces(np.zeros((0, 3)), np.zeros((0, 3)), [0, 0, 0])
    assert force.shape == torque.shape == (3,)
    assert not force.any() and not torque.any()


def test_the_zmp_is_computed_in_float64_from_extended_precision_origins():
    """Sole origins in extended precision give the float64 ZMP of the float64 origins."""
    origins = np.array([[0.0, -0.1, 0.0], [0.0, 0.1, 0.0]])
    forces = np.array([[0.0, 0.0, 400.0], [0.0, 0.0, 500.0]])
    torques = np.array([[1.0, -2.0, 0.0], [0.5, 3.0, 0.0]])
    expected, valid = zmp_from_wrenches(origins, forces, torques)
    zmp, valid_ld = zmp_from_wrenches(origins.astype(np.longdouble), forces, torques)
    assert valid and valid_ld and zmp.dtype == np.float64
    np.testing.assert_array_equal(zmp, expected)


@pytest.mark.parametrize("field", ["q", "v"])
def test_a_command_in_extended_precision_is_stepped_like_its_float64_values(robot, field):
    """A command's q or v in extended precision is read as float64 (pinocchio takes no other).

    The first cycle's positions and velocities equal those of the float64 command.
    """
    cmd = command(robot)
    s = sensors(robot, cmd.q, cmd.zmp_ref_m[:2], 0)
    expected = Stabilizer(robot).step(s, cmd, DT)
    value = np.asarray(getattr(cmd, field)).astype(np.longdouble)
    out = Stabilizer(robot).step(s, dataclasses.replace(cmd, **{field: value}), DT)
    assert out.velocities_radps.dtype == np.float64
    np.testing.assert_array_equal(out.positions_rad, expected.positions_rad)
    np.testing.assert_array_equal(out.velocities_radps, expected.velocities_radps)
