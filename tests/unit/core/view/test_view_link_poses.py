"""Link poses for the live view: forward kinematics identities and known poses."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.kinematics.robot_model import load_robot
from tablis_teleop.core.view.link_poses import LinkPoseSolver


def planar_arm() -> pin.Model:
    """Two revolute-z joints, links 1 m long along x, fixed base; bodies at the joints."""
    model = pin.Model()
    parent_joint, parent_frame = 0, 0
    for k in range(2):
        offset = pin.SE3(np.eye(3), np.array([1.0 if k else 0.0, 0.0, 0.0]))
        joint = model.addJoint(parent_joint, pin.JointModelRZ(), offset, f"joint{k + 1}")
        model.appendBodyToJoint(joint, pin.Inertia.Random(), pin.SE3.Identity())
        joint_frame = model.addJointFrame(joint, parent_frame)
        parent_frame = model.addBodyFrame(f"link{k + 1}", joint, pin.SE3.Identity(), joint_frame)
        parent_joint = joint
    return model


@pytest.fixture(scope="module")
def talos():
    return load_robot("talos")


def test_planar_arm_known_poses_and_base_pose():
    solver = LinkPoseSolver(planar_arm())
    assert solver.names == ("link1", "link2") and solver.parents == (-1, 0)
    poses = solver.poses(["joint1", "joint2"], [math.pi / 2, 0.0])
    np.testing.assert_allclose(poses.position_of("link2"), [0.0, 1.0, 0.0], atol=1e-12)
    # The base pose moves the whole arm: 2 m up, turned half a turn about z.
    yaw_pi = (0.0, 0.0, 1.0, 0.0)
    moved = solver.poses(["joint1", "joint2"], [math.pi / 2, 0.0], (0.0, 0.0, 2.0), yaw_pi)
    np.testing.assert_allclose(moved.position_of("link2"), [0.0, -1.0, 2.0], atol=1e-12)
    segments = moved.segments_m()
    np.testing.assert_allclose(segments, [[[0.0, 0.0, 2.0], [0.0, -1.0, 2.0]]], atol=1e-12)


def test_unknown_joints_are_ignored_and_missing_ones_keep_the_reference():
    solver = LinkPoseSolver(planar_arm(), reference_q=np.array([0.0, 0.0]))
    poses = solver.poses(["gripper", "joint1"], [1.0, -math.pi / 2])
    np.testing.assert_allclose(poses.position_of("link2"), [0.0, -1.0, 0.0], atol=1e-12)


def test_talos_initial_posture_puts_the_soles_where_the_model_says(talos):
    """q_initial is shifted so that the two soles' midpoint is the world origin."""
    solver = LinkPoseSolver(talos.model, talos.q_initial)
    q = talos.q_initial
    poses = solver.poses(talos.joint_names, q[7:], q[:3], q[3:7])
    left = poses.position_of(talos.config.frames.left_foot)
    right = poses.position_of(talos.config.frames.right_foot)
    np.testing.assert_allclose(0.5 * (left + right), 0.0, atol=1e-12)
    np.testing.assert_allclose(left, [0.0, 0.085, 0.0], atol=1e-9)  # Talos half stance width
    # Every link agrees with Pinocchio's own frame placements of the floating-base q.
    data = talos.model.createData()
    pin.framesForwardKinematics(talos.model, data, q)
    for name, position in zip(poses.names, poses.positions_m, strict=True):
        expected = data.oMf[talos.model.getFrameId(name)].translation
        np.testing.assert_allclose(position, expected, atol=1e-12, err_msg=name)
    # Parents are links on the way to the root (the base has none).
    assert poses.parents[poses.names.index("base_link")] == -1
    sole = poses.names.index(talos.config.frames.left_foot)
    assert poses.names[poses.parents[sole]] == "leg_left_6_link"


def test_a_knee_bend_lifts_the_sole_and_the_base_pose_translates_it(talos):
    solver = LinkPoseSolver(talos.model, talos.q_initial)
    q = np.array(talos.q_initial)
    q[7 + talos.joint_index("leg_left_4_joint")] += 0.6
    base = solver.poses(talos.joint_names, q[7:], q[:3], q[3:7])
    shifted = solver.poses(talos.joint_names, q[7:], q[:3] + np.array([1.0, 0.0, 0.0]), q[3:7])
    assert base.position_of("left_sole_link")[2] > 0.05  # the foot comes off the floor
    np.testing.assert_allclose(
        shifted.positions_m - base.positions_m, np.tile([1.0, 0.0, 0.0], (len(base.names), 1))
    )


@pytest.mark.parametrize(
    ("names", "values", "base_q", "field"),
    [
        (["joint1"], [math.nan], (0, 0, 0, 1), "positions_rad"),
        (["joint1", "joint2"], [0.0], (0, 0, 0, 1), "joint_names"),
        (["joint1"], [0.0], (0, 0, 0, 0), "base_quaternion_xyzw"),
    ],
)
def test_bad_input_is_rejected_with_the_field(names, values, base_q, field):
    with pytest.raises(InputRejected) as info:
        LinkPoseSolver(planar_arm()).poses(names, values, (0, 0, 0), base_q)
    assert info.value.field == field
