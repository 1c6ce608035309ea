"""Robot YAML loading: both example robots, the floating base, and every rejection path."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.kinematics.robot_model import (
    FRAME_KEYS,
    ROBOT_CONFIG_DIR,
    RobotModel,
    example_robot_data_share_dir,
    load_robot,
    load_robot_config,
)

WriteYaml = Callable[[dict[str, Any]], Path]  # the write_robot_yaml fixture


def test_share_dir_holds_example_robot_data() -> None:
    share = example_robot_data_share_dir()
    assert (share / "example-robot-data" / "robots" / "talos_data").is_dir()


def test_talos_has_floating_base_and_locked_grippers(talos: RobotModel) -> None:
    assert talos.model.joints[1].shortname() == "JointModelFreeFlyer"
    assert talos.n_joints == 30
    assert talos.nq == 7 + 30 and talos.nv == 6 + 30
    assert "gripper_left_joint" not in talos.joint_names
    assert set(talos.locked_joint_values_rad) == {"gripper_left_joint", "gripper_right_joint"}
    assert set(talos.frame_ids) == set(FRAME_KEYS)
    assert 85.0 < talos.mass_kg < 95.0
    assert talos.package_dir is not None
    assert talos.urdf_path.name == "talos_reduced.urdf"


def test_talos_initial_posture_stands_on_the_floor_with_bent_knees(talos: RobotModel) -> None:
    q0 = talos.q_initial
    assert np.all(q0[7:] >= talos.joint_lower_rad) and np.all(q0[7:] <= talos.joint_upper_rad)
    data = talos.model.createData()
    pin.framesForwardKinematics(talos.model, data, q0)
    left = data.oMf[talos.frame_ids["left_foot"]]
    right = data.oMf[talos.frame_ids["right_foot"]]
    np.testing.assert_allclose(0.5 * (left.translation + right.translation), 0.0, atol=1e-12)
    np.testing.assert_allclose(left.rotation, np.eye(3), atol=1e-6)  # level soles
    for knee in ("leg_left_4_joint", "leg_right_4_joint"):
        assert q0[7 + talos.joint_index(knee)] > 0.8
        assert talos.joint_lower_rad[talos.joint_index(knee)] == pytest.approx(0.1)


def test_limits_are_urdf_limits_tightened_by_the_margin(talos: RobotModel) -> None:
    full = pin.buildModelFromUrdf(str(talos.urdf_path), pin.JointModelFreeFlyer())
    i = talos.joint_index("arm_left_4_joint")
    j = full.joints[full.getJointId("arm_left_4_joint")]
    assert talos.joint_lower_rad[i] == pytest.approx(full.lowerPositionLimit[j.idx_q] + 0.02)
    assert talos.joint_upper_rad[i] == pytest.approx(full.upperPositionLimit[j.idx_q] - 0.02)
    assert talos.v_avg_tangent[6 + i] == pytest.approx(0.6 * full.velocityLimit[j.idx_v])


def test_weights_and_references_come_from_the_yaml(talos: RobotModel) -> None:
    assert talos.w_q[6 + talos.joint_index("torso_1_joint")] == 10.0
    assert talos.w_q[6 + talos.joint_index("leg_left_1_joint")] == 1.0
    assert len(talos.joint_reference_indices) == 14
    names = [talos.joint_names[i] for i in talos.joint_reference_indices]
    assert all(n.startswith("arm_") for n in names)
    np.testing.assert_allclose(
        talos.joint_reference_rad, talos.q_initial[7 + talos.joint_reference_indices]
    )
    assert talos.sole_polygons_m["left_foot"].shape == (4, 2)
    assert not talos.q_initial.flags.writeable


def test_romeo_loads_through_the_same_code() -> None:
    romeo = load_robot("romeo")
    assert romeo.n_joints == 31
    assert set(romeo.frame_ids) == set(FRAME_KEYS)
    assert np.all(romeo.q_initial[7:] >= romeo.joint_lower_rad)
    assert np.all(romeo.q_initial[7:] <= romeo.joint_upper_rad)


def test_config_reads_without_urdf() -> None:
    config = load_robot_config(ROBOT_CONFIG_DIR / "talos.yaml")
    assert config.frames.head == "head_2_link"
    assert config.constraints.head.rows == ("ry", "rz")


@pytest.mark.parametrize(
    ("path", "value", "key"),
    [
        (("frames", "left_hand"), "no_such_frame", "frames.left_hand"),
        (("urdf",), "example-robot-data/robots/missing.urdf", "urdf"),
        (("locked_joints",), ["gripper_left_joint", "no_such_joint"], "locked_joints[1]"),
        (("joint_weights", "joints"), {"torso_9_joint": 2.0}, "joint_weights.joints.torso_9_joint"),
        (("v_avg", "joints_radps"), {"knee": 1.0}, "v_avg.joints_radps.knee"),
        (
            ("joint_limits_rad",),
            {"leg_left_4_joint": [-0.5, 1.0]},
            "joint_limits_rad.leg_left_4_joint",
        ),
        (
            ("initial_posture", "joints_rad", "leg_left_4_joint"),
            -1.0,
            "initial_posture.joints_rad.leg_left_4_joint",
        ),
        (("constraints", "head", "rows"), ["ry", "pitch"], "constraints.head.rows"),
        (("constraints", "com", "rows"), ["x", "rz"], "constraints.com.rows"),
        (
            ("constraints", "joint_reference", "joints"),
            ["gripper_left_joint"],
            "constraints.joint_reference.joints[0]",
        ),
        (("frames", "eyes"), "rgbd_link", "frames.eyes"),
        (
            ("sole_polygons_m", "left_foot"),
            [[0.1, 0.0], [0.0, 0.1], [0.1, 0.1]],
            "sole_polygons_m.left_foot",
        ),
        (("extra_frames",), [1.0], "extra_frames"),
        (("extra_frames", "s"), [0.0, 0.0, -0.1], "extra_frames.s"),
        (("extra_frames", "s"), {"parent": "leg_left_7_link"}, "extra_frames.s.parent"),
        (("extra_frames", "s"), {"parnet": "leg_left_6_link"}, "extra_frames.s.parnet"),
        (
            ("extra_frames", "s"),
            {"parent": "leg_left_6_link", "xyz_m": [0.0, -0.1]},
            "extra_frames.s.xyz_m",
        ),
        (
            ("extra_frames", "left_sole_link"),
            {"parent": "base_link"},
            "extra_frames.left_sole_link",
        ),
    ],
)
def test_bad_yaml_names_the_key(
    talos_yaml: dict[str, Any],
    write_robot_yaml: WriteYaml,
    path: tuple[str, ...],
    value: object,
    key: str,
) -> None:
    data = talos_yaml
    node = data
    for part in path[:-1]:
        node = node.setdefault(part, {})
    node[path[-1]] = value
    yaml_path = write_robot_yaml(data)
    with pytest.raises(ConfigError) as info:
        load_robot(yaml_path)
    assert info.value.key == key
    assert info.value.source == str(yaml_path)


def test_extra_frames_add_a_sole_frame_the_urdf_lacks(
    talos: RobotModel, talos_yaml: dict[str, Any], write_robot_yaml: WriteYaml
) -> None:
    # Talos' left_sole_link is 0.107 m below leg_left_6_link: an extra frame there
    # is the same frame, so the robot stands exactly as before.
    data = talos_yaml
    data["extra_frames"] = {
        "my_sole": {"parent": "leg_left_6_link", "xyz_m": [0.0, 0.0, -0.107]},
        "my_toe": {"parent": "my_sole", "xyz_m": [0.1, 0.0, 0.0], "rpy_rad": [0.0, 0.0, 0.5]},
    }
    data["frames"]["left_foot"] = "my_sole"
    robot = load_robot(write_robot_yaml(data))
    np.testing.assert_allclose(robot.q_initial, talos.q_initial, atol=1e-12)
    pose = robot.model.createData()
    pin.framesForwardKinematics(robot.model, pose, robot.q_initial)
    sole = pose.oMf[robot.frame_ids["left_foot"]]
    ref = pose.oMf[robot.model.getFrameId("left_sole_link")]
    np.testing.assert_allclose(sole.homogeneous, ref.homogeneous, atol=1e-12)
    toe = pose.oMf[robot.model.getFrameId("my_toe")]
    expected = ref * pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, 0.5), np.array([0.1, 0.0, 0.0]))
    np.testing.assert_allclose(toe.homogeneous, expected.homogeneous, atol=1e-12)
    assert robot.model.frames[robot.frame_ids["left_foot"]].parentJoint == (
        robot.model.getJointId("leg_left_6_joint")
    )


def test_urdf_that_does_not_load_is_a_config_error(
    tmp_path: Path, talos_yaml: dict[str, Any], write_robot_yaml: WriteYaml
) -> None:
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'></robot>")
    data = talos_yaml
    data["urdf"] = str(broken)
    with pytest.raises(ConfigError) as info:
        load_robot(write_robot_yaml(data))
    assert info.value.key == "urdf"
    assert "does not load" in info.value.reason


def test_missing_yaml_file_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError) as info:
        load_robot(tmp_path / "nope.yaml")
    assert info.value.key == "<file>"


def test_unknown_frame_error_suggests_close_names(
    talos_yaml: dict[str, Any], write_robot_yaml: WriteYaml
) -> None:
    data = talos_yaml
    data["frames"]["left_foot"] = "left_sole_lnk"
    with pytest.raises(ConfigError, match="left_sole_link"):
        load_robot(write_robot_yaml(data))
