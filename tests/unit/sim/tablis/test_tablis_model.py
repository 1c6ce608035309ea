"""TABLIS model generation: 27 DOF, Tab 4.6/4.7 per joint, masses, home posture, description errors."""

import math

import numpy as np
import pinocchio as pin
import pytest
import yaml

from sim.tablis.model import (
    DEFAULT_DESCRIPTION,
    EE_FRAMES,
    JOINT_NAMES,
    build_model,
    description_from_mapping,
    generate_urdf,
    load_description,
    load_tablis,
)
from tablis_teleop.core.errors import ConfigError

# Thesis Tab 4.6 continuous joint torque (N m) and Tab 4.7 total inertia (g cm^2).
TAB_4_6 = {"hip_yaw": 21.6, "hip_roll": 36.5, "hip_pitch": 66.0, "knee_pitch": 65.1,
           "ankle_pitch": 21.6, "ankle_roll": 22.1, "waist_yaw": 36.0, "shoulder_pitch": 14.7,
           "shoulder_roll": 14.7, "shoulder_yaw": 9.79, "elbow_pitch": 9.79, "wrist_yaw": 5.88,
           "wrist_pitch": 4.20, "wrist_roll": 4.20}  # fmt: skip
TAB_4_7 = {"hip_yaw": 128871, "hip_roll": 217845, "hip_pitch": 354845, "knee_pitch": 349785,
           "ankle_pitch": 128871, "ankle_roll": 131931, "waist_yaw": 211491,
           "shoulder_pitch": 9428, "shoulder_roll": 9428, "shoulder_yaw": 6285,
           "elbow_pitch": 6285, "wrist_yaw": 3771, "wrist_pitch": 2694, "wrist_roll": 2694}  # fmt: skip


@pytest.fixture(scope="module")
def tablis():
    return load_tablis()


def _raw():
    return yaml.safe_load(DEFAULT_DESCRIPTION.read_text())


def test_27_joints_in_the_thesis_layout(tablis):
    assert len(tablis.joint_names) == 27 == tablis.master.model.nv
    assert tablis.joint_names == JOINT_NAMES
    for side in ("left", "right"):
        leg = [n for n in JOINT_NAMES
               if n.startswith(side) and any(k in n for k in ("hip", "knee", "ankle"))]  # fmt: skip
        assert [n.removeprefix(f"{side}_") for n in leg] == [
            "hip_yaw", "hip_roll", "hip_pitch", "knee_pitch", "ankle_pitch", "ankle_roll"]  # fmt: skip
        arm = [n.removeprefix(f"{side}_") for n in JOINT_NAMES
               if n.startswith(side) and any(k in n for k in ("shoulder", "elbow", "wrist"))]  # fmt: skip
        assert arm == ["shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow_pitch",
                       "wrist_yaw", "wrist_pitch", "wrist_roll"]  # fmt: skip
    assert "waist_yaw" in JOINT_NAMES
    for frame in (*EE_FRAMES, "saddle"):
        assert tablis.master.model.existFrame(frame)


def test_torques_armature_friction_per_joint(tablis):
    m = tablis.master
    for i, kind in enumerate(tablis.joint_kinds):
        assert m.tau_continuous_nm[i] == pytest.approx(TAB_4_6[kind], rel=6e-3)
        assert m.tau_limit_nm[i] == pytest.approx(2.0 * m.tau_continuous_nm[i])
        assert tablis.armature_kgm2[i] == pytest.approx(TAB_4_7[kind] * 1e-7)
        assert m.model.armature[i] == pytest.approx(tablis.armature_kgm2[i])
        assert tablis.coulomb_friction_nm[i] > 0.0 and tablis.viscous_friction_nms[i] > 0.0
    # Fans on hip roll, hip pitch and knee only (thesis 4.6.1).
    fanned = {k for k, f in zip(tablis.joint_kinds, tablis.forced_air, strict=True) if f}
    assert fanned == {"hip_roll", "hip_pitch", "knee_pitch"}


def test_physical_armature_rule_reflects_rotor_inertia_times_ratio_squared():
    d = load_description()
    d.joints  # noqa: B018
    import dataclasses

    model = build_model(dataclasses.replace(d, armature_rule="n_squared"))
    knee = JOINT_NAMES.index("left_knee_pitch")
    assert model.armature_kgm2[knee] == pytest.approx(5060e-7 * 67.5**2)


def test_mass_height_and_limbs_longer_than_the_operator(tablis):
    inertias = tablis.master.model.inertias
    total = sum(inertias[i].mass for i in range(len(inertias)))
    d = tablis.description
    assert total == pytest.approx(90.0 + 34.0)  # Tab 4.2: 90 kg, 124 kg with the base frame
    assert d.masses.total_kg() == pytest.approx(90.0)
    g, op = d.geometry, d.operator
    assert g.thigh_m > op.thigh_m and g.shank_m > op.shank_m and g.upper_arm_m > op.upper_arm_m
    # Standing (stretched) height: sole at q = 0 to the top of the upper body, 1.9 m.
    model, data = tablis.master.model, tablis.master.model.createData()
    pin.framesForwardKinematics(model, data, np.zeros(model.nq))
    sole_z = data.oMf[model.getFrameId("left_pedal")].translation[2]
    assert g.waist_height_m + g.torso_top_m - sole_z == pytest.approx(1.9)


def test_home_posture_keeps_knees_and_elbows_bent_with_feet_on_the_floor(tablis):
    m = tablis.master
    model, data = m.model, m.model.createData()
    pin.framesForwardKinematics(model, data, m.q_home_rad)
    for frame in ("left_pedal", "right_pedal"):
        placement = data.oMf[model.getFrameId(frame)]
        assert placement.translation[2] == pytest.approx(0.0, abs=1e-6)
        assert np.allclose(placement.rotation, np.eye(3), atol=1e-6)
    assert abs(data.oMf[model.getFrameId("left_pedal")].translation[1]
               - data.oMf[model.getFrameId("right_pedal")].translation[1]) > 0.3  # fmt: skip
    knee = math.degrees(m.q_home_rad[JOINT_NAMES.index("left_knee_pitch")])
    assert knee > 45.0  # well away from the stretched singularity (thesis 4.3)
    assert np.all(m.q_home_rad >= m.lower_rad) and np.all(m.q_home_rad <= m.upper_rad)


def test_pinocchio_model_from_the_written_urdf_matches(tablis):
    from_file = pin.buildModelFromUrdf(str(tablis.urdf_path))
    assert tuple(from_file.names[1:]) == JOINT_NAMES
    assert np.allclose(from_file.effortLimit, tablis.master.tau_limit_nm)
    assert np.allclose(from_file.friction, tablis.coulomb_friction_nm)
    assert np.allclose(from_file.damping, tablis.viscous_friction_nms)
    assert tablis.urdf_path.read_text() == generate_urdf(tablis.description)


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (lambda d: d["joints"].pop("knee_pitch"), "joints.knee_pitch"),
        (lambda d: d["joints"]["hip_pitch"].update(lower_deg=40, upper_deg=30),
         "joints.hip_pitch.upper_deg"),
        (lambda d: d["joints"]["wrist_roll"].update(gear_ratio=0.0), "joints.wrist_roll.gear_ratio"),
        (lambda d: d["joints"]["waist_yaw"].update(motor="ec45"), "joints.waist_yaw.motor"),
        (lambda d: d["joints"]["hip_yaw"].update(axis="w"), "joints.hip_yaw.axis"),
        (lambda d: d["joints"].update(toe_pitch=d["joints"]["hip_yaw"]), "joints.toe_pitch"),
        (lambda d: d["masses"].update(thigh=9.0), "masses"),
        (lambda d: d["geometry"].update(thigh_m=0.40), "geometry.thigh_m"),
        (lambda d: d.update(standing_height_m=2.4), "standing_height_m"),
        (lambda d: d["home"].update(left_foot_m=[0.0, 0.17, -0.6]), "home"),
        (lambda d: d["home"].update(left_hand_m=[0.3, 0.28]), "home.left_hand_m"),
        (lambda d: d.update(armature_rule="guess"), "armature_rule"),
    ],
)  # fmt: skip
def test_description_errors_name_the_key(edit, key):
    data = _raw()
    edit(data)
    with pytest.raises(ConfigError) as info:
        build_model(description_from_mapping(data, "tablis.yaml"))
    assert info.value.key == key, info.value
    assert info.value.source == "tablis.yaml"
    assert key in str(info.value)


def test_unreadable_description_is_a_config_error(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("joints: [unclosed\n")
    with pytest.raises(ConfigError, match="invalid YAML"):
        load_description(bad)
    with pytest.raises(ConfigError, match="cannot read"):
        load_tablis(tmp_path / "missing.yaml")
