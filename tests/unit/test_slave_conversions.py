"""Round trips of the slave-side messages: SlaveSensors, SlaveGroundTruth, StabilizerState."""

from __future__ import annotations

import numpy as np
from tablis_interfaces import msg as tm

from tablis_teleop.conversions import from_msg, to_msg
from tablis_teleop.core.stabilizer.types import (
    FallReason,
    ImuSample,
    SlaveGroundTruth,
    SlaveSensors,
    StabilizerMode,
    StabilizerStateData,
    SupportState,
)
from tablis_teleop.core.types import LimbWrench, Pose, StageStamp

RNG = np.random.default_rng(3)


def wrench(contact: bool) -> LimbWrench:
    return LimbWrench(*(RNG.normal(size=3) for _ in range(4)), in_contact=contact)


def test_slave_sensors_round_trip():
    trace = (StageStamp("slave_stabilizer", 1, 2, 3), StageStamp("humanoid_sim", 4, 5, 6))
    data = SlaveSensors(
        stamp_ns=1_234_567_890, joint_names=("a", "b"), positions_rad=RNG.normal(size=2),
        velocities_radps=RNG.normal(size=2), efforts_nm=RNG.normal(size=2),
        imu=ImuSample(np.array([0.0, 0.0, 0.6, 0.8]), RNG.normal(size=3), RNG.normal(size=3)),
        left_hand=wrench(False), right_hand=wrench(True), left_foot=wrench(True),
        right_foot=wrench(False), zmp_measured_m=RNG.normal(size=3), zmp_measured_valid=True,
        command_timeouts=4, rejected_commands=2, trace=trace,
    )  # fmt: skip
    msg = to_msg(data)
    assert isinstance(msg, tm.SlaveSensors)
    back = from_msg(msg)
    assert back.stamp_ns == data.stamp_ns and back.joint_names == data.joint_names
    for name in ("positions_rad", "velocities_radps", "efforts_nm", "zmp_measured_m"):
        np.testing.assert_array_equal(getattr(back, name), getattr(data, name))
    np.testing.assert_array_equal(back.imu.orientation_xyzw, data.imu.orientation_xyzw)
    np.testing.assert_array_equal(back.left_foot.torque_world_nm, data.left_foot.torque_world_nm)
    assert back.right_hand.in_contact and not back.left_hand.in_contact
    assert (back.command_timeouts, back.rejected_commands) == (4, 2)
    assert back.trace == trace
    assert back.limb_wrenches().left_foot is back.left_foot


def test_ground_truth_round_trip():
    data = SlaveGroundTruth(
        stamp_ns=5, base_pose=Pose.of([0.1, 0.2, 0.9], [0.0, 0.0, 0.0, 1.0]),
        base_linear_velocity_mps=RNG.normal(size=3), base_angular_velocity_radps=RNG.normal(size=3),
        com_m=RNG.normal(size=3), com_velocity_mps=RNG.normal(size=3),
        support_polygon_m=np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), zmp_margin_m=0.05,
        torso_tilt_rad=0.01, fallen=True, fall_reason=FallReason.TILT, fall_time_s=3.5,
    )  # fmt: skip
    back = from_msg(to_msg(data))
    assert back.base_pose.allclose(data.base_pose)
    np.testing.assert_allclose(back.support_polygon_m, data.support_polygon_m)
    np.testing.assert_array_equal(back.com_velocity_mps, data.com_velocity_mps)
    assert back.fallen and back.fall_reason == FallReason.TILT and back.fall_time_s == 3.5


def test_stabilizer_state_round_trip():
    points = {name: RNG.normal(size=3) for name in (
        "zmp_ref_m", "zmp_desired_m", "zmp_measured_m", "com_ref_m", "com_measured_m",
        "dcm_ref_m", "dcm_measured_m", "com_offset_m", "left_foot_rotation_offset_rad",
        "right_foot_rotation_offset_rad")}  # fmt: skip
    data = StabilizerStateData(
        stamp_ns=9, mode=StabilizerMode.HOLDING, support=SupportState.LEFT,
        zmp_measured_valid=True, left_foot_z_offset_m=0.01, right_foot_z_offset_m=-0.01,
        ik_com_residual_m=1e-4, ik_feet_residual_m=2e-4, compute_time_s=3e-4,
        rejected_commands=1, command_misses=2, stale_holds=3, **points,
    )  # fmt: skip
    msg = to_msg(data)
    np.testing.assert_allclose([msg.zmp_error.x, msg.zmp_error.y],
                               (points["zmp_measured_m"] - points["zmp_ref_m"])[:2])  # fmt: skip
    back = from_msg(msg)
    for name, value in points.items():
        np.testing.assert_array_equal(getattr(back, name), value)
    assert back.mode == StabilizerMode.HOLDING and back.support == SupportState.LEFT
    assert (back.rejected_commands, back.command_misses, back.stale_holds) == (1, 2, 3)
