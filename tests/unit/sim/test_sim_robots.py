"""Robots other than Talos in the PyBullet world: the G1, whose soles are extra frames."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pybullet
import pytest

from sim.robot import (
    PdGainsConfig,
    cap_coupled_damping,
    coupled_damping_dt,
    floating_base_mobility,
    patched_urdf_text,
)
from sim.scenarios import SlaveLoop, run_scenario
from sim.world import HumanoidWorld, WorldConfig
from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.kinematics.robot_model import (
    FEET,
    ExtraFrameConfig,
    load_robot,
    replace_config,
)

G = 9.81
DT_S = 0.001


@pytest.fixture(scope="module")
def g1():
    return load_robot("g1")


@pytest.fixture(scope="module")
def world(g1, tmp_path_factory):
    world = HumanoidWorld(WorldConfig(robot="g1"), g1, cache_dir=tmp_path_factory.mktemp("urdf"))
    yield world
    world.close()


def test_extra_frames_become_fixed_links_and_talos_keeps_its_links(g1):
    text = patched_urdf_text(g1)
    for frame in g1.config.extra_frames:
        assert f'<link name="{frame}">' in text
        assert f'<joint name="{frame}_extra_frame_joint" type="fixed">' in text
    assert 'name="left_foot_sole_box"' in text and 'name="right_foot_sole_box"' in text
    talos = load_robot("talos")
    assert "_extra_frame_joint" not in patched_urdf_text(talos)
    assert patched_urdf_text(talos).count("<link ") == talos.urdf_path.read_text().count("<link ")


def test_an_extra_frame_on_a_joint_frame_is_refused_with_its_key(g1):
    extra = {**g1.config.extra_frames, "knee_marker": ExtraFrameConfig(parent="left_knee_joint")}
    broken = replace_config(g1, extra_frames=extra)
    with pytest.raises(ConfigError) as info:
        patched_urdf_text(broken)
    assert info.value.key == "extra_frames.knee_marker.parent"
    assert info.value.value == "left_knee_joint"


def test_g1_loads_with_its_soles_as_links_where_the_ik_puts_them(world, g1):
    pb = world._pb
    masses = [pb.getDynamicsInfo(world.robot_id, j)[0] for j in range(-1, pb.getNumJoints(world.robot_id))]  # fmt: skip
    assert sum(masses) == pytest.approx(g1.mass_kg, rel=1e-9)
    q, _ = world.configuration()
    data = g1.model.createData()
    pin.framesForwardKinematics(g1.model, data, q)
    poses = world.frame_poses()
    for foot in FEET:
        expected = data.oMf[g1.frame_ids[foot]]
        # Bullet's link transforms carry ~1e-8 m of float round-off.
        np.testing.assert_allclose(poses[foot].position_m, expected.translation, atol=1e-6)
        rotation = np.reshape(pybullet.getMatrixFromQuaternion(poses[foot].quaternion_xyzw), (3, 3))
        np.testing.assert_allclose(rotation, expected.rotation, atol=1e-6)
        # The sole link carries the sole box, the ankle-roll spheres are gone.
        shapes = [pb.getCollisionShapeData(world.robot_id, link) for link, limb in
                  world._limb_of_link.items() if limb == foot]  # fmt: skip
        kinds = [shape[2] for per_link in shapes for shape in per_link]
        assert kinds == [pybullet.GEOM_BOX]


def test_coupled_damping_cap_softens_only_the_fast_mode():
    config = PdGainsConfig()
    # Joints 0 and 1 share a light body (strongly coupled), joint 2 is alone.
    mobility = np.array([[20.0, 18.0, 0.0], [18.0, 20.0, 0.0], [0.0, 0.0, 10.0]])
    kd = np.array([50.0, 50.0, 50.0])
    assert coupled_damping_dt(kd, mobility, DT_S) == pytest.approx(1.9)
    capped = cap_coupled_damping(kd, mobility, DT_S, config)
    assert coupled_damping_dt(capped, mobility, DT_S) <= config.max_coupled_damping_dt + 1e-9
    assert capped[2] == 50.0 and np.all(capped[:2] < 50.0)
    soft = np.array([10.0, 10.0, 10.0])
    np.testing.assert_array_equal(cap_coupled_damping(soft, mobility, DT_S, config), soft)


def test_g1_servos_meet_the_floating_base_damping_bound(world, g1):
    n = g1.n_joints
    bound = coupled_damping_dt(world.kd[:n], floating_base_mobility(g1), world.dt_s)
    assert bound <= world.config.pd.max_coupled_damping_dt + 1e-9


def test_g1_stands_2_s_in_the_lockstep_slave_loop(world, g1):
    loop = SlaveLoop(WorldConfig(robot="g1"), robot=g1, world=world)
    loop.reset()
    com0 = world.ground_truth().com_m
    result = run_scenario(loop, 2.0, metrics_from_s=0.2, record_every=10)
    truth = world.ground_truth()
    assert not result.fallen and result.rejected_commands == 0
    assert np.linalg.norm(truth.com_m[:2] - com0[:2]) < 5e-3
    assert truth.torso_tilt_rad < 0.01
    assert result.min_zmp_margin_m > 0.05
    sensors = world.sensors()
    total = sensors.left_foot.force_world_n + sensors.right_foot.force_world_n
    assert total[2] == pytest.approx(g1.mass_kg * G, rel=0.02)
    assert sensors.left_foot.in_contact and sensors.right_foot.in_contact
