"""The PyBullet slave world: URDF preparation, servos, F/T sensors against the weight, IMU, falls."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sim.robot import PdGainsConfig, patched_urdf_text, pd_gains
from sim.scene import available_scenes
from sim.world import HumanoidWorld, WorldConfig
from tablis_teleop.core.errors import ConfigError, InputRejected
from tablis_teleop.core.kinematics.robot_model import load_robot, replace_config
from tablis_teleop.core.kinematics.whole_body_ik import (
    FrameTarget,
    IkConfig,
    WholeBodyIK,
    targets_from_posture,
)
from tablis_teleop.core.stabilizer.types import FallReason

G = 9.81


@pytest.fixture(scope="module")
def robot():
    return load_robot("talos")


@pytest.fixture(scope="module")
def standing(robot):
    """A world after 1 s of standing in the initial posture (servos only)."""
    world = HumanoidWorld(WorldConfig(), robot)
    start = world.base_pose().position_m
    world.step(1000)
    yield world, start
    world.close()


def test_patched_urdf_resolves_meshes_and_boxes_the_soles(robot, tmp_path):
    text = patched_urdf_text(robot)
    assert "package://" not in text
    assert 'name="left_foot_sole_box"' in text and 'name="right_foot_sole_box"' in text
    world = HumanoidWorld(WorldConfig(), robot, cache_dir=tmp_path)
    pb = world._pb
    masses = [
        pb.getDynamicsInfo(world.robot_id, j)[0] for j in range(-1, pb.getNumJoints(world.robot_id))
    ]
    assert sum(masses) == pytest.approx(robot.mass_kg, rel=1e-9)
    assert world.urdf_path.parent == tmp_path
    world.close()


def test_servo_gains_respect_the_explicit_stability_bounds(robot):
    dt = 0.001
    effort = np.array([300.0, 5.0, 100.0])
    inertia = np.array([0.2, 0.005, 0.0068])
    config = PdGainsConfig()
    kp, kd = pd_gains(effort, inertia, dt, config)
    assert np.all(np.sqrt(kp / inertia) * dt <= config.max_omega_dt + 1e-12)
    assert np.all(kd * dt / inertia <= 1.0 + 1e-12)
    assert kp[0] == pytest.approx(300.0 / config.position_error_at_effort_rad)


def test_standing_soles_carry_the_weight_and_the_robot_stays_put(standing, robot):
    world, start = standing
    sensors = world.sensors()
    total = sensors.left_foot.force_world_n + sensors.right_foot.force_world_n
    assert total[2] == pytest.approx(robot.mass_kg * G, rel=5e-3)
    assert abs(total[0]) < 2.0 and abs(total[1]) < 2.0
    assert sensors.left_foot.in_contact and sensors.right_foot.in_contact
    assert not sensors.left_hand.in_contact and not sensors.right_hand.in_contact
    assert np.linalg.norm(world.base_pose().position_m - start) < 2e-3
    truth = world.ground_truth()
    assert sensors.zmp_measured_valid
    np.testing.assert_allclose(sensors.zmp_measured_m[:2], truth.com_m[:2], atol=5e-3)
    assert truth.zmp_margin_m > 0.05
    assert not truth.fallen


def test_sensor_frames_are_consistent(standing):
    world, _ = standing
    sensors = world.sensors()
    poses = world.frame_poses()
    for limb in ("left_foot", "right_foot"):
        wrench = getattr(sensors, limb)
        rotation = np.asarray(world._pb.getMatrixFromQuaternion(poses[limb].quaternion_xyzw))
        rotation = rotation.reshape(3, 3)
        np.testing.assert_allclose(rotation @ wrench.force_local_n, wrench.force_world_n, atol=1e-9)
        np.testing.assert_allclose(rotation @ wrench.torque_local_nm, wrench.torque_world_nm,
                                   atol=1e-9)  # fmt: skip


def test_imu_reads_gravity_at_rest(standing):
    world, _ = standing
    imu = world.sensors().imu
    assert np.linalg.norm(imu.orientation_xyzw) == pytest.approx(1.0)
    assert imu.linear_acceleration_mps2[2] == pytest.approx(G, abs=0.05)
    assert np.linalg.norm(imu.angular_velocity_radps) < 1e-2


def test_friction_balances_a_steady_lateral_push(robot):
    world = HumanoidWorld(WorldConfig(), robot)
    world.step(500)
    world.push(np.array([0.0, 40.0, 0.0]), 2.0)
    world.step(1000)
    total = []
    for _ in range(250):
        world.step(2)
        s = world.sensors()
        total.append(s.left_foot.force_world_n + s.right_foot.force_world_n)
    mean = np.mean(total, axis=0)
    assert mean[1] == pytest.approx(-40.0, abs=4.0)  # the floor pushes back
    world.close()


def test_a_hard_push_is_a_fall(robot):
    world = HumanoidWorld(WorldConfig(), robot)
    world.step(200)
    world.push(np.array([0.0, 1500.0, 0.0]), 0.1)  # 150 N s
    for _ in range(1500):
        world.step(2)
        if world.fallen:
            break
    truth = world.ground_truth()
    assert truth.fallen
    assert truth.fall_reason in (FallReason.TILT, FallReason.PELVIS_LOW)
    assert 0.2 < truth.fall_time_s < 3.2
    world.reset()
    assert not world.fallen and world.t_ns == 0
    world.close()


def test_servo_references_reject_bad_input(robot):
    world = HumanoidWorld(WorldConfig(), robot)
    before = world.q_ref.copy()
    with pytest.raises(InputRejected):
        world.set_joint_targets(np.full(3, 0.1), names=("leg_left_1_joint", "nope", "x"))
    with pytest.raises(InputRejected):
        world.set_joint_targets(np.full(len(world.joint_names) - 1, 0.0))
    with pytest.raises(InputRejected):
        world.set_joint_targets(np.full(len(world.joint_names), np.nan))
    np.testing.assert_array_equal(world.q_ref, before)
    world.set_joint_targets(np.array([0.1]), names=("torso_1_joint",))
    assert world.q_ref[world.joint_names.index("torso_1_joint")] == pytest.approx(0.1)
    world.close()


def test_hand_sensor_feels_the_soft_block(robot):
    world = HumanoidWorld(WorldConfig(scene="contact_blocks"), robot)
    world.step(200)
    assert not world.sensors().left_hand.in_contact
    # Lower the left wrist 30 cm (the fingers press into the block top) with the IK.
    start = targets_from_posture(robot, robot.q_initial)
    hand = start.left_hand
    targets = dataclasses.replace(
        start, head=None, left_hand=FrameTarget(hand.position_m - [0.0, 0.0, 0.30], hand.rotation)
    )
    q = WholeBodyIK(robot, IkConfig(iterations_per_cycle=80)).solve(robot.q_initial, targets).q
    names = robot.joint_names
    for k in range(1, 401):  # ramp over 0.8 s so the arm does not slam
        s = k / 400
        world.set_joint_targets((1 - s) * robot.q_initial[7:] + s * q[7:], names=names)
        world.step(2)
    world.step(500)
    sensors = world.sensors()
    assert sensors.left_hand.in_contact
    assert sensors.left_hand.force_world_n[2] > 5.0  # the block pushes the hand up
    assert not world.fallen
    world.close()


@pytest.mark.parametrize("scene", available_scenes())
def test_every_scene_builds_and_leaves_the_robot_standing_free(robot, scene):
    world = HumanoidWorld(WorldConfig(scene=scene), robot)
    world.step(300)
    sensors = world.sensors()
    weight = sensors.left_foot.force_world_n[2] + sensors.right_foot.force_world_n[2]
    assert weight == pytest.approx(robot.mass_kg * G, rel=0.02)
    assert not sensors.left_hand.in_contact and not sensors.right_hand.in_contact
    for obj in world.scene.objects:
        mass = world._pb.getDynamicsInfo(world.object_ids[obj.name], -1)[0]
        assert mass == pytest.approx(obj.mass_kg)
    world.close()


def test_bad_robot_or_scene_fails_at_start_naming_the_file(robot, tmp_path):
    with pytest.raises(ConfigError) as info:
        HumanoidWorld(WorldConfig(robot=str(tmp_path / "none.yaml")))
    assert info.value.key == "robot" and "none.yaml" in str(info.value)
    with pytest.raises(ConfigError, match="no such scene"):
        HumanoidWorld(WorldConfig(scene="no_such_scene"), robot)
    with pytest.raises(ConfigError) as info:
        HumanoidWorld(WorldConfig(scene_parameters=("step_height_m=abc",)), robot)
    assert info.value.key == "scene_parameters[0]"
    frames = dataclasses.replace(robot.config.frames, left_foot="leg_left_6_joint")
    broken = replace_config(robot, frames=frames)
    with pytest.raises(ConfigError) as info:
        HumanoidWorld(WorldConfig(), broken)
    assert info.value.key == "frames.left_foot"
