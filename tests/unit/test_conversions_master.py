"""msg <-> numpy round trips of the TABLIS master messages (MasterState, thermal, operator)."""

import numpy as np

from tablis_teleop.conversions import from_msg, to_msg
from tablis_teleop.core.haptics.types import MasterState, MotorThermalState, VirtualOperatorState
from tablis_teleop.core.types import Pose, StageStamp

Q = np.array([0.0, 0.0, np.sin(0.2), np.cos(0.2)])


def _poses(offset):
    return tuple(Pose.of([offset + i, 0.1 * i, -0.2 * i], Q) for i in range(4))


def test_master_state_round_trip():
    d = MasterState(
        stamp_ns=1_234_567_890, poses_master=_poses(0.0), twists_master=np.arange(24.0).reshape(4, 6),
        poses_world=_poses(1.0), odometry=Pose.of([1.0, 2.0, 0.0], Q), walked_distance_m=3.5,
        foot_contact=(True, False), floor_force_n=(120.0, 0.0), floor_height_m=(0.07, 0.0),
        trace=(StageStamp("tablis_controller", 1, 2, 3),),
    )  # fmt: skip
    msg = to_msg(d)
    assert (
        msg.header.frame_id == "tablis_base"
        and msg.left_foot_contact
        and not msg.right_foot_contact
    )
    back = from_msg(msg)
    for a, b in zip((*d.poses_master, *d.poses_world), (*back.poses_master, *back.poses_world),
                    strict=True):  # fmt: skip
        assert a.allclose(b)
    assert np.array_equal(back.twists_master, d.twists_master)
    assert back.odometry.allclose(d.odometry) and back.walked_distance_m == 3.5
    assert back.foot_contact == (True, False) and back.floor_force_n == (120.0, 0.0)
    assert back.floor_height_m == (0.07, 0.0) and back.trace == d.trace


def test_thermal_and_operator_round_trip():
    t = MotorThermalState(
        stamp_ns=5, joint_names=("left_knee_pitch", "waist_yaw"), winding_c=np.array([60.0, 30.0]),
        housing_c=np.array([40.0, 28.0]), current_a=np.array([5.0, 0.5]),
        torque_limit_nm=np.array([130.0, 72.0]), forced_air=(True, False),
    )  # fmt: skip
    back = from_msg(to_msg(t))
    assert back.joint_names == t.joint_names and back.forced_air == (True, False)
    assert np.array_equal(back.winding_c, t.winding_c) and np.array_equal(
        back.current_a, t.current_a
    )
    o = VirtualOperatorState(
        stamp_ns=7, intent="walk_forward", felt_wrench=np.arange(24.0).reshape(4, 6),
        intent_poses=_poses(0.0), device_poses=_poses(0.5),
        position_deviation_m=np.array([0.01, 0.0, 0.02, 0.03]),
        rotation_deviation_rad=np.zeros(4),
    )  # fmt: skip
    msg = to_msg(o)
    assert list(msg.limbs) == ["left_hand", "right_hand", "left_foot", "right_foot"]
    back = from_msg(msg)
    assert back.intent == "walk_forward" and np.array_equal(back.felt_wrench, o.felt_wrench)
    assert all(a.allclose(b) for a, b in zip(back.device_poses, o.device_poses, strict=True))
    assert np.array_equal(back.position_deviation_m, o.position_deviation_m)
