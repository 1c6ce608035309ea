"""Robot loading edge cases and IK row bookkeeping a caller relies on.

Finding example-robot-data without the interpreter-prefix fallback, the
exact errors of unusable URDFs and YAML, the base bounds that keep
``randomConfiguration`` usable, and how constraints without a target or
without weight enter the error vector and the convergence test.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from tablis_teleop.core.errors import ConfigError, InputRejected
from tablis_teleop.core.kinematics.retarget import Retargeter
from tablis_teleop.core.kinematics.robot_model import (
    FRAME_ROWS,
    ROBOT_CONFIG_DIR,
    RobotModel,
    RowsConfig,
    example_robot_data_share_dir,
    load_robot,
    replace_config,
    resolve_robot_yaml,
)
from tablis_teleop.core.kinematics.whole_body_ik import (
    LIMIT_WEIGHT_CAP,
    IkConfig,
    IkTargets,
    WholeBodyIK,
)

WriteYaml = Callable[[dict[str, Any]], Path]  # the write_robot_yaml fixture


def _config_error(yaml_path: Path) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        load_robot(yaml_path)
    return info.value


def test_share_dir_is_found_from_the_distribution_alone(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    # A virtualenv elsewhere than the interpreter prefix: the file list must suffice.
    expected = example_robot_data_share_dir()
    monkeypatch.setattr(sys, "prefix", str(tmp_path))
    monkeypatch.setattr(sys, "base_prefix", str(tmp_path))
    assert example_robot_data_share_dir() == expected
    assert (expected / "example-robot-data" / "robots").is_dir()


def test_missing_example_robot_data_says_how_to_install(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    def not_installed(name: str) -> None:
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "distribution", not_installed)
    monkeypatch.setattr(sys, "prefix", str(tmp_path))
    monkeypatch.setattr(sys, "base_prefix", str(tmp_path))
    with pytest.raises(ConfigError) as info:
        example_robot_data_share_dir()
    assert str(info.value) == (
        "example-robot-data: share_dir=None: "
        "package example-robot-data is not installed (pip install example-robot-data)"
    )


def test_yaml_paths_are_kept_and_names_go_to_the_robot_directory() -> None:
    assert resolve_robot_yaml("elsewhere/mine.yml") == Path("elsewhere/mine.yml")
    assert resolve_robot_yaml("elsewhere/mine.yaml") == Path("elsewhere/mine.yaml")
    assert resolve_robot_yaml("talos") == ROBOT_CONFIG_DIR / "talos.yaml"


def test_invalid_yaml_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "robot.yaml"
    path.write_text("name: [talos\n")
    error = _config_error(path)
    assert (error.source, error.key, error.value) == (str(path), "<file>", None)
    assert error.reason.startswith("not valid YAML: ")


def test_missing_urdf_error_is_exact(
    talos_yaml: dict[str, Any], write_robot_yaml: WriteYaml
) -> None:
    data = talos_yaml
    data["urdf"] = "example-robot-data/robots/missing.urdf"
    path = write_robot_yaml(data)
    error = _config_error(path)
    assert str(error) == f"{path}: urdf='{data['urdf']}': URDF file not found"


def test_urdf_without_joints_is_rejected(
    tmp_path: Path, talos_yaml: dict[str, Any], write_robot_yaml: WriteYaml
) -> None:
    rock = tmp_path / "rock.urdf"
    rock.write_text(
        "<robot name='rock'><link name='body'><inertial><mass value='1'/>"
        "<inertia ixx='1' ixy='0' ixz='0' iyy='1' iyz='0' izz='1'/></inertial></link></robot>"
    )
    data = talos_yaml
    data["urdf"] = str(rock)
    path = write_robot_yaml(data)
    error = _config_error(path)
    assert str(error) == f"{path}: urdf='{rock}': expected a robot with movable joints"


def test_reference_target_outside_the_limits_names_the_joint(
    talos_yaml: dict[str, Any], write_robot_yaml: WriteYaml
) -> None:
    data = talos_yaml
    data["constraints"]["joint_reference"]["targets_rad"] = {"arm_left_4_joint": 5.0}
    error = _config_error(write_robot_yaml(data))
    assert error.key == "constraints.joint_reference.targets_rad.arm_left_4_joint"
    assert (error.value, error.reason) == (5.0, "outside the joint limits")


def test_base_has_finite_symmetric_bounds_for_random_configurations(talos: RobotModel) -> None:
    np.testing.assert_array_equal(talos.model.lowerPositionLimit[:7], -10.0)
    np.testing.assert_array_equal(talos.model.upperPositionLimit[:7], 10.0)
    pin.seed(3)
    qs = np.array([pin.randomConfiguration(talos.model) for _ in range(20)])
    # The base position is spread over the box, not pinned to one of its corners.
    assert np.all(np.abs(qs[:, :3]) <= 10.0)
    assert np.ptp(qs[:, :3], axis=0).min() > 1.0


def test_retargeting_passes_the_joint_references_through() -> None:
    op0 = IkTargets.of([0.0, 0.0, 1.0], None, None, None, None)
    robot0 = IkTargets.of([0.1, 0.0, 0.8], None, None, None, None)
    reference = np.linspace(-0.5, 0.5, 14)
    moved = dataclasses.replace(op0, joint_reference_rad=reference)
    out = Retargeter(robot0, op0).retarget(moved)
    np.testing.assert_array_equal(out.joint_reference_rad, reference)


def test_constraints_without_target_add_no_error(talos: RobotModel) -> None:
    ik = WholeBodyIK(talos)
    q = talos.q_initial
    exact = ik.targets_at(q)
    free = dataclasses.replace(exact, left_hand=None, head=None, com_position_m=None)
    err, w, jac = ik.error_and_jacobian(q, free)
    assert ik.n_rows == len(err) == len(w) == jac.shape[0]
    np.testing.assert_allclose(err, 0.0, atol=1e-9)
    # The rows stay in place with zero weight.
    err_all, w_all, _ = ik.error_and_jacobian(q, exact)
    assert len(err_all) == ik.n_rows and (w == 0.0).sum() > (w_all == 0.0).sum()


def test_error_and_jacobian_checks_the_joint_reference_length(talos: RobotModel) -> None:
    ik = WholeBodyIK(talos)
    targets = dataclasses.replace(ik.targets_at(talos.q_initial), joint_reference_rad=np.zeros(3))
    with pytest.raises(InputRejected) as info:
        ik.error_and_jacobian(talos.q_initial, targets)
    assert info.value.field == "joint_reference_rad"
    assert info.value.reason == "expected 14 values"


def test_rows_weighted_zero_do_not_block_convergence(talos: RobotModel) -> None:
    constraints = dataclasses.replace(
        talos.config.constraints,
        left_hand=RowsConfig(FRAME_ROWS, (0.0, 0.0, 0.0, 0.1, 0.1, 0.1)),
    )
    robot = replace_config(talos, constraints=constraints)
    ik = WholeBodyIK(robot, IkConfig(stop_when_converged=True))
    exact = ik.targets_at(robot.q_initial)
    assert exact.left_hand is not None
    far = dataclasses.replace(
        exact,
        left_hand=dataclasses.replace(
            exact.left_hand, position_m=exact.left_hand.position_m + np.array([0.3, 0.0, 0.0])
        ),
    )
    result = ik.solve(robot.q_initial, far, 3)
    # The hand is 0.3 m off but its position weighs nothing: converged at once.
    assert result.residuals["left_hand"].position_m == pytest.approx(0.3)
    assert result.residuals["left_hand"].rotation_rad == pytest.approx(0.0, abs=1e-9)
    assert result.converged and result.iterations == 0


def test_a_margin_that_leaves_no_range_names_the_joint(
    talos_yaml: dict[str, Any], write_robot_yaml: WriteYaml
) -> None:
    data = talos_yaml
    data["joint_limit_margin_rad"] = 5.0
    error = _config_error(write_robot_yaml(data))
    assert (error.key, error.value) == ("joint_limit_margin_rad", 5.0)
    assert error.reason.startswith("leaves no range for joint ")


def test_reference_target_for_an_unlisted_joint(
    talos_yaml: dict[str, Any], write_robot_yaml: WriteYaml
) -> None:
    data = talos_yaml
    data["constraints"]["joint_reference"]["targets_rad"] = {"leg_left_1_joint": 0.0}
    error = _config_error(write_robot_yaml(data))
    assert error.key == "constraints.joint_reference.targets_rad.leg_left_1_joint"
    assert error.reason == "not listed in constraints.joint_reference.joints"


def test_every_joint_speed_is_the_fraction_of_its_urdf_limit() -> None:
    robot = load_robot("talos")  # built here: a module fixture would hide the build from mutmut
    full = pin.buildModelFromUrdf(str(robot.urdf_path), pin.JointModelFreeFlyer())
    fraction = robot.config.v_avg.fraction_of_urdf_limit
    for i, name in enumerate(robot.joint_names):
        joint = full.joints[full.getJointId(name)]
        expected = fraction * full.velocityLimit[joint.idx_v]
        assert robot.v_avg_tangent[6 + i] == pytest.approx(expected), name
    np.testing.assert_array_equal(robot.v_avg_tangent[:3], robot.config.v_avg.base_translation_mps)
    np.testing.assert_array_equal(robot.v_avg_tangent[3:6], robot.config.v_avg.base_rotation_radps)


def _with_constraints(talos: RobotModel, **rows: RowsConfig) -> RobotModel:
    return replace_config(talos, constraints=dataclasses.replace(talos.config.constraints, **rows))


def test_single_row_constraints_are_kept(talos: RobotModel) -> None:
    full = WholeBodyIK(talos)
    robot = _with_constraints(
        talos, head=RowsConfig(("rz",), (0.1,)), com=RowsConfig(("z",), (1000.0,))
    )
    ik = WholeBodyIK(robot)
    # head: 2 rows -> 1, COM: 3 rows -> 1
    assert ik.n_rows == full.n_rows - 3
    assert "head" in ik.constraint_names and "com" in ik.constraint_names
    q = robot.q_initial
    exact = ik.targets_at(q)
    lower = dataclasses.replace(exact, com_position_m=exact.com_position_m - [0.0, 0.0, 0.02])
    result = ik.solve(q, lower, 0)
    assert result.residuals["com"].position_m == pytest.approx(0.02)


def test_a_com_weighted_zero_has_no_rows(talos: RobotModel) -> None:
    robot = _with_constraints(talos, com=RowsConfig(("x", "y", "z"), (0.0,)))
    ik = WholeBodyIK(robot)
    assert "com" not in ik.constraint_names
    assert ik.n_rows == WholeBodyIK(talos).n_rows - 3
    result = ik.solve(robot.q_initial, ik.targets_at(robot.q_initial), 1)
    assert "com" not in result.residuals and result.converged


def test_joint_limit_weight_is_chan_dubey_toward_a_limit(talos: RobotModel) -> None:
    # W = 1 + |dH/dtheta|, dH/dtheta = r^2 (2 theta - max - min) / (4 (max - theta)^2 (theta - min)^2)
    ik = WholeBodyIK(talos)
    lower, upper = talos.joint_lower_rad, talos.joint_upper_rad
    theta = lower + 0.8 * (upper - lower)  # past the centre, toward the upper limit
    r = upper - lower
    dh = r**2 * (2.0 * theta - upper - lower) / (4.0 * (upper - theta) ** 2 * (theta - lower) ** 2)
    expected = np.minimum(1.0 + np.abs(dh), LIMIT_WEIGHT_CAP)
    np.testing.assert_allclose(ik._limit_multiplier(theta, np.ones_like(theta)), expected)
    # Moving away from the limit is not penalised.
    np.testing.assert_array_equal(ik._limit_multiplier(theta, -np.ones_like(theta)), 1.0)
    # At the 80 % point: |dH| = r^2 0.6 r / (4 (0.2 r)^2 (0.8 r)^2) = 0.6 / (0.1024 r) per rad.
    np.testing.assert_allclose(dh, 0.6 / (0.1024 * r))
