"""The PyBullet TABLIS world and the operator intents."""

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from sim.tablis.intents import ShakeLegIntent, WalkIntent, make_intent
from sim.tablis.model import load_tablis
from sim.tablis.scenario import home_pose
from sim.tablis.world import TablisWorld, WorldConfig

TABLIS = load_tablis()


@pytest.fixture
def world():
    w = TablisWorld(TABLIS, WorldConfig(friction=False))
    yield w
    w.close()


def test_full_gravity_compensation_holds_the_posture_and_kinematics_agree(world):
    model, data = TABLIS.master.model, TABLIS.master.model.createData()
    for _ in range(500):
        world.step(pin.computeGeneralizedGravity(model, data, world.q_rad))
    assert np.abs(world.q_rad - TABLIS.master.q_home_rad).max() < 2e-3
    pin.framesForwardKinematics(model, data, world.q_rad)
    for ee, frame in zip(world.end_effectors(), TABLIS.ee_frames, strict=True):
        assert np.allclose(ee.position_m, data.oMf[model.getFrameId(frame)].translation, atol=1e-6)


def test_commands_are_clipped_to_the_peak_torque(world):
    world.step(np.full(27, 1e4))
    assert np.allclose(world.applied_tau_nm, TABLIS.master.tau_limit_nm)
    world.step(np.full(27, np.nan))
    assert np.all(world.applied_tau_nm == 0.0)


def test_armature_slows_the_joint_response():
    knee = TABLIS.joint_names.index("left_knee_pitch")
    rule_tab = load_tablis()
    rule_phys = load_tablis(armature_rule="n_squared")
    moved = []
    for tablis, armature in ((rule_tab, False), (rule_tab, True), (rule_phys, True)):
        w = TablisWorld(tablis, WorldConfig(gravity_mps2=0.0, friction=False, armature=armature))
        tau = np.zeros(27)
        tau[knee] = 5.0
        for _ in range(50):
            w.step(tau)
        moved.append(abs(w.q_rad[knee] - tablis.master.q_home_rad[knee]))
        w.close()
    assert moved[0] > moved[1] > moved[2]


def test_friction_resists_a_small_torque():
    hip = TABLIS.joint_names.index("left_hip_yaw")
    result = []
    for friction in (False, True):
        w = TablisWorld(TABLIS, WorldConfig(gravity_mps2=0.0, friction=friction))
        tau = np.zeros(27)
        tau[hip] = 0.8 * TABLIS.coulomb_friction_nm[hip]
        for _ in range(300):
            w.step(tau)
        result.append(abs(w.q_rad[hip] - TABLIS.master.q_home_rad[hip]))
        w.close()
    assert result[1] < 0.1 * result[0]


def test_walk_intent_ground_truth_and_gait():
    home = home_pose(TABLIS)
    walk = WalkIntent(home, steps=10, step_length_m=0.2)
    assert walk.walked_distance_m(walk.duration_s) == pytest.approx(1.8, abs=0.05)
    in_place = make_intent("walk_in_place", home, steps=4)
    assert in_place.walked_distance_m(in_place.duration_s) == pytest.approx(0.0, abs=1e-9)
    mid = walk.targets(walk.start_s + 2.0)
    assert mid.stance != (False, False)  # never both feet in the air
    lifted = [walk.targets(t).position_m[2:, 2].max() for t in np.arange(1.0, 9.0, 0.01)]
    assert max(lifted) == pytest.approx(0.08, abs=1e-3)


def test_shake_intent_windows_cover_each_axis():
    shake = ShakeLegIntent(home_pose(TABLIS), cycles=2)
    start, end = shake.window("z")
    mid = shake.targets(0.5 * (start + end) + 0.25)
    assert not np.allclose(mid.position_m, shake.targets(shake.duration_s).position_m)
    with pytest.raises(ValueError):
        make_intent("dance", home_pose(TABLIS))
    assert dataclasses.is_dataclass(mid)


def test_operator_scenario_library_motions_map_onto_the_seated_operator():
    home = home_pose(TABLIS)
    walk = make_intent("scenario:walk_forward", home)
    assert walk.name == "scenario:walk_forward"
    start, end = walk.targets(0.0), walk.targets(walk.duration_s)
    assert np.allclose(start.position_m, home.position_m)
    samples = [walk.targets(t) for t in np.arange(0.0, walk.duration_s, 0.1)]
    feet = np.array([s.position_m[2:] for s in samples])
    assert feet[:, :, 2].min() >= 0.0 and feet[:, :, 2].max() > 0.03  # feet lift, never sink
    assert np.ptp(feet[:, :, 0]) > 0.2  # stance feet slide back under the saddle
    assert any(s.stance == (True, False) for s in samples)
    assert np.allclose(end.position_m[2:, 2], home.position_m[2:, 2], atol=1e-3)
    kick = make_intent("scenario", home, scenario="high_kick")
    assert max(kick.targets(t).position_m[3, 2] for t in np.arange(0, kick.duration_s, 0.1)) > 0.4
