"""Behaviour the mutation run of ``core/kinematics`` showed the other tests leave unchecked.

Each test pins one documented behaviour that a surviving mutant changed
(mutmut 3.10, sample of 150, seed 0); the mapping and the equivalent
mutants are in the mutation notes, not here. All tests use the module-scoped
Talos model of ``conftest.py`` and at most a few IK iterations.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from scipy import signal

from tablis_teleop.core.errors import ConfigError, InputRejected
from tablis_teleop.core.kinematics.pipeline import IkSmootherPipeline
from tablis_teleop.core.kinematics.robot_model import (
    RobotModel,
    RowsConfig,
    load_robot,
    load_robot_config,
    replace_config,
    sole_box_m,
)
from tablis_teleop.core.kinematics.smoother import SmootherConfig, SplineSmoother, spline_step
from tablis_teleop.core.kinematics.whole_body_ik import (
    FrameTarget,
    IkConfig,
    IkTargets,
    WholeBodyIK,
    ik_targets_from_whole_body_targets,
    quaternion_xyzw_from_rotation,
)
from tablis_teleop.core.kinematics.zmp_reference import ButterworthLowPass, LowPassConfig
from tablis_teleop.core.types import Pose, WholeBodyTargets

DT = 0.002
#: The one ``<limit>`` element of head_1_joint in Talos' URDF (example-robot-data 6.0.0).
HEAD_1_LIMIT = '<limit effort="8.0" lower="-0.261799387799" upper="0.785398163397" velocity="1.0"/>'

WriteYaml = Callable[[dict[str, Any]], Path]  # the write_robot_yaml fixture


def _com_moved(ik: WholeBodyIK, q: np.ndarray) -> IkTargets:
    """Targets satisfied at ``q`` except the COM, moved 1 cm forward and down."""
    at_q = ik.targets_at(q)
    com_m = at_q.com_position_m + np.array([0.01, 0.0, -0.01])
    return dataclasses.replace(at_q, com_position_m=com_m)


def _talos_with_head_1_limit(
    talos: RobotModel, talos_yaml: dict[str, Any], tmp_path: Path, limit: str
) -> dict[str, Any]:
    """Talos' YAML pointing at a copy of its URDF whose head_1_joint ``<limit>`` is ``limit``."""
    text = talos.urdf_path.read_text()
    assert text.count(HEAD_1_LIMIT) == 1
    urdf = tmp_path / "talos_edited.urdf"
    urdf.write_text(text.replace(HEAD_1_LIMIT, limit))
    talos_yaml["urdf"] = str(urdf)
    return talos_yaml


# ------------------------------------------------------------------ pipeline
def test_a_zero_period_is_rejected_before_the_targets_are_looked_at(talos: RobotModel) -> None:
    """``dt <= 0`` is the caller's bug: it is reported as such, not hidden behind bad targets."""
    pipeline = IkSmootherPipeline(talos)
    good = pipeline.ik.targets_at(talos.q_initial)
    bad = dataclasses.replace(good, com_position_m=np.array([math.nan, 0.0, 0.9]))
    with pytest.raises(ValueError, match=r"^dt must be > 0, got 0\.0$") as err:
        pipeline.step(bad, 0.0)
    assert not isinstance(err.value, InputRejected)
    np.testing.assert_array_equal(pipeline.q, talos.q_initial)


# ------------------------------------------------------------------ solver
def test_a_residual_exactly_at_the_tolerance_counts_as_converged(talos: RobotModel) -> None:
    """IkResult.converged means every residual is *within* tolerance, the bound included."""
    q0 = talos.q_initial
    targets = _com_moved(WholeBodyIK(talos), q0)
    first = WholeBodyIK(talos).solve(q0, targets)
    tasks = [r for name, r in first.residuals.items() if name != "joint_reference"]
    position_m = max(r.position_m for r in tasks)
    rotation_rad = max(r.rotation_rad for r in tasks)
    assert position_m > 0.0 and rotation_rad > 0.0 and not first.converged
    # Same solve (tolerances do not change the steps), tolerances set to the residuals it leaves.
    at_bound = IkConfig(position_tolerance_m=position_m, rotation_tolerance_rad=rotation_rad)
    assert WholeBodyIK(talos, at_bound).solve(q0, targets).converged
    just_below = dataclasses.replace(at_bound, position_tolerance_m=math.nextafter(position_m, 0))
    assert not WholeBodyIK(talos, just_below).solve(q0, targets).converged


def test_error_and_jacobian_take_any_real_configuration_array_like_solve(
    talos: RobotModel,
) -> None:
    """The diagnostic helper converts ``q`` to float64 as ``solve`` does (long double, object)."""
    ik = WholeBodyIK(talos)
    q0 = talos.q_initial
    targets = _com_moved(ik, q0)
    err0, w0, jac0 = ik.error_and_jacobian(q0, targets)
    for q in (q0.astype(np.longdouble), q0.astype(object)):
        err, w, jac = ik.error_and_jacobian(q, targets)
        np.testing.assert_array_equal(err, err0)
        np.testing.assert_array_equal(w, w0)
        np.testing.assert_array_equal(jac, jac0)
    # solve accepts the same inputs.
    np.testing.assert_array_equal(ik.solve(q0.astype(object), targets).q, ik.solve(q0, targets).q)


# ------------------------------------------------------------------ target validation
def test_valid_targets_are_checked_in_one_batch_and_walked_only_on_failure(
    talos: RobotModel, monkeypatch: pytest.MonkeyPatch
) -> None:
    """IkTargets.validate (run every cycle) names a culprit field by field only when needed.

    The only observable effect of the batch check is its cost, so this spies on the
    private per-field walk (``IkTargets._validate_one_by_one``).
    """
    walks = []
    walk = IkTargets._validate_one_by_one
    monkeypatch.setattr(
        IkTargets, "_validate_one_by_one", lambda self: (walks.append(1), walk(self))[1]
    )
    full = WholeBodyIK(talos).targets_at(talos.q_initial)
    com_only = IkTargets(full.com_position_m, None, None, None, None)
    for targets in (full, com_only):
        targets.validate()
    assert walks == []
    bent = full.left_hand.rotation * 1.01
    bad = dataclasses.replace(full, left_hand=dataclasses.replace(full.left_hand, rotation=bent))
    with pytest.raises(InputRejected) as err:
        bad.validate()
    assert err.value.field == "left_hand.orientation" and walks == [1]


@pytest.mark.parametrize("dt", [0.0, -0.002, math.nan])
def test_the_acceleration_filter_rejects_a_bad_period_saying_what_it_got(dt: float) -> None:
    """ButterworthLowPass.step: a non-positive or NaN dt is a ValueError that names dt and its value."""
    with pytest.raises(ValueError, match=r"dt must be > 0, got") as err:
        ButterworthLowPass(LowPassConfig(5.0, 2)).step(np.zeros(3), dt)
    assert str(dt) in str(err.value)


# ------------------------------------------------------------------ robot loading
def test_a_yaml_that_is_not_a_mapping_is_reported_as_a_file_error(tmp_path: Path) -> None:
    """A top-level list is a whole-file problem: key ``<file>``, the data, and why."""
    path = tmp_path / "robot.yaml"
    path.write_text("- talos\n- romeo\n")
    with pytest.raises(ConfigError) as info:
        load_robot_config(path)
    error = info.value
    assert (error.source, error.key, error.value) == (str(path), "<file>", ["talos", "romeo"])
    assert error.reason == "expected a mapping at the top level"


def test_an_extra_frame_on_an_unknown_parent_says_the_urdf_lacks_it(
    talos_yaml: dict[str, Any], write_robot_yaml: WriteYaml
) -> None:
    """extra_frames.<f>.parent names an URDF frame; the error says so and suggests close names."""
    talos_yaml["extra_frames"] = {"s": {"parent": "leg_left_7_link"}}
    with pytest.raises(ConfigError) as info:
        load_robot(write_robot_yaml(talos_yaml))
    assert info.value.key == "extra_frames.s.parent"
    assert info.value.reason.startswith("no such frame in URDF (close matches: [")


def test_a_urdf_joint_without_position_limits_is_an_urdf_error(
    talos: RobotModel, talos_yaml: dict[str, Any], tmp_path: Path, write_robot_yaml: WriteYaml
) -> None:
    """A revolute ``<limit>`` without lower/upper (URDF: [0, 0]) is reported as key ``urdf``."""
    data = _talos_with_head_1_limit(talos, talos_yaml, tmp_path, '<limit effort="8" velocity="1"/>')
    with pytest.raises(ConfigError) as info:
        load_robot(write_robot_yaml(data))
    error = info.value
    assert (error.key, error.value) == ("urdf", data["urdf"])
    assert error.reason == "joint head_1_joint has no finite position limits"


def test_a_joint_without_urdf_velocity_limit_asks_for_its_v_avg_entry(
    talos: RobotModel, talos_yaml: dict[str, Any], tmp_path: Path, write_robot_yaml: WriteYaml
) -> None:
    """No URDF velocity: the error names v_avg.joints_radps.<joint>, and an entry there fixes it."""
    limit = '<limit effort="8" lower="-0.26" upper="0.78" velocity="0"/>'
    data = _talos_with_head_1_limit(talos, talos_yaml, tmp_path, limit)
    with pytest.raises(ConfigError) as info:
        load_robot(write_robot_yaml(data))
    error = info.value
    assert (error.key, error.value) == ("v_avg.joints_radps.head_1_joint", None)
    assert "the URDF gives no velocity limit" in error.reason
    data["v_avg"]["joints_radps"] = {"head_1_joint": 0.7}
    robot = load_robot(write_robot_yaml(data))
    assert robot.v_avg_tangent[6 + robot.joint_index("head_1_joint")] == 0.7


def test_v_avg_entries_override_the_urdf_speed_of_exactly_their_joint(talos: RobotModel) -> None:
    """v_avg.joints_radps.<j> sets v_avg_tangent[6 + i] (tangent index); others keep theirs."""
    speeds = {"torso_2_joint": 0.25, "head_2_joint": 0.5}  # a middle joint and the last one
    v_avg = dataclasses.replace(talos.config.v_avg, joints_radps=speeds)
    robot = replace_config(talos, v_avg=v_avg)
    expected = np.array(talos.v_avg_tangent)
    for name, speed in speeds.items():
        expected[6 + talos.joint_index(name)] = speed
    np.testing.assert_array_equal(robot.v_avg_tangent, expected)


def test_a_replaced_config_keeps_naming_the_robots_yaml(talos: RobotModel) -> None:
    """replace_config rebuilds from the same YAML path: ``source`` and its errors name that file."""
    robot = replace_config(talos, joint_limit_margin_rad=0.03)
    assert robot.source == talos.source
    with pytest.raises(ConfigError) as info:
        replace_config(talos, joint_limit_margin_rad=5.0)
    assert (info.value.source, info.value.key) == (talos.source, "joint_limit_margin_rad")


# ------------------------------------------------------------------ smoother
def test_an_unknown_duration_rule_names_the_smoother_config() -> None:
    """SmootherConfig errors name the class as their source, like every config dataclass."""
    with pytest.raises(ConfigError) as info:
        SmootherConfig(duration_rule="mpc")
    error = info.value
    assert (error.source, error.key, error.value) == ("SmootherConfig", "duration_rule", "mpc")
    assert error.reason == "one of ('thesis', 'peak_limited')"


def test_a_reset_velocity_of_the_wrong_size_says_how_many_entries() -> None:
    """SplineSmoother.reset: a ``qd`` of the wrong length is a ValueError giving the right size."""
    smoother = SplineSmoother(np.ones(2))
    with pytest.raises(ValueError, match=r"^qd must have 2 entries$"):
        smoother.reset(np.zeros(2), np.zeros(3))


# ------------------------------------------------------------------ target construction
def test_a_non_unit_quaternion_target_is_rejected_with_its_norm() -> None:
    """FrameTarget.of names the orientation field and the norm that is not 1."""
    with pytest.raises(InputRejected) as info:
        FrameTarget.of([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 2.0], "left_hand")
    assert info.value.field == "left_hand.orientation"
    assert info.value.reason == "quaternion norm 2.000000 is not 1"


def test_an_orientation_of_the_wrong_shape_says_which_shapes_are_accepted() -> None:
    """FrameTarget.of takes a (3, 3) matrix or a (4,) quaternion; anything else says so."""
    with pytest.raises(InputRejected) as info:
        FrameTarget.of(None, [0.0, 0.0, 1.0], "head")
    assert info.value.field == "head.orientation"
    assert info.value.reason == "expected a (3, 3) rotation or a (4,) quaternion xyzw"


def test_every_message_pose_maps_to_its_own_ik_target(talos: RobotModel) -> None:
    """ik_targets_from_whole_body_targets: each message pose becomes the IK target of that frame."""
    t = WholeBodyIK(talos).targets_at(talos.q_initial)

    def pose(target: FrameTarget, position: np.ndarray | None = None) -> Pose:
        p = target.position_m if position is None else position
        return Pose.of(p, quaternion_xyzw_from_rotation(target.rotation))

    feet_and_hands = ("left_foot", "right_foot", "left_hand", "right_hand")
    message = WholeBodyTargets(
        stamp_ns=0,
        seq=0,
        com=pose(t.base, t.com_position_m),
        head=pose(t.head),
        **{key: pose(t.frame(key)) for key in feet_and_hands},
    )
    targets = ik_targets_from_whole_body_targets(message)
    np.testing.assert_allclose(targets.com_position_m, t.com_position_m, atol=1e-12)
    for key in feet_and_hands:
        got, want = targets.frame(key), t.frame(key)
        assert got is not None and want is not None, key
        np.testing.assert_allclose(got.position_m, want.position_m, atol=1e-12, err_msg=key)
        np.testing.assert_allclose(got.rotation, want.rotation, atol=1e-12, err_msg=key)
    for key in ("head", "base"):
        got = targets.frame(key)
        assert got is not None and got.position_m is None, key
        np.testing.assert_allclose(got.rotation, t.frame(key).rotation, atol=1e-12, err_msg=key)


# ------------------------------------------------------------------ solver limits
def test_a_start_outside_the_limits_is_clipped_even_without_iterations(talos: RobotModel) -> None:
    """IkResult.q has joints within limits: solve clips the given ``q`` before the first step."""
    ik = WholeBodyIK(talos)
    targets = ik.targets_at(talos.q_initial)
    q = np.array(talos.q_initial)
    head, knee = talos.joint_index("head_1_joint"), talos.joint_index("leg_left_4_joint")
    q[7 + head] = talos.joint_upper_rad[head] + 0.3
    q[7 + knee] = talos.joint_lower_rad[knee] - 0.3
    result = ik.solve(q, targets, iterations=0)
    assert result.q[7 + head] == talos.joint_upper_rad[head]
    assert result.q[7 + knee] == talos.joint_lower_rad[knee]


@pytest.mark.parametrize(
    ("config", "iterations"),
    [(IkConfig(), 0), (IkConfig(stop_when_converged=True), 3)],
    ids=["no iterations", "converged before the first step"],
)
def test_a_solve_without_a_step_reports_no_joint_at_a_limit(
    talos: RobotModel, config: IkConfig, iterations: int
) -> None:
    """IkResult.joints_at_limit counts joints fixed in the last step: the int 0 without a step."""
    ik = WholeBodyIK(talos, config)
    result = ik.solve(talos.q_initial, ik.targets_at(talos.q_initial), iterations=iterations)
    assert result.iterations == 0
    assert result.joints_at_limit == 0 and isinstance(result.joints_at_limit, int)


# ------------------------------------------------------------------ robot description errors
def test_an_extra_frame_offset_that_is_not_a_triple_says_three_numbers_are_expected(
    talos_yaml: dict[str, Any], write_robot_yaml: WriteYaml
) -> None:
    """extra_frames.<f>.xyz_m is an (x, y, z) offset: a pair is refused, naming file, key, why."""
    talos_yaml["extra_frames"] = {"sole": {"parent": "leg_left_6_link", "xyz_m": [0.0, -0.1]}}
    path = write_robot_yaml(talos_yaml)
    with pytest.raises(ConfigError) as info:
        load_robot(path)
    error = info.value
    assert (error.source, error.key, error.value) == (
        str(path),
        "extra_frames.sole.xyz_m",
        (0.0, -0.1),
    )
    assert error.reason == "expected 3 numbers"


def test_an_extra_frame_without_a_name_is_refused_naming_the_key(
    talos: RobotModel, talos_yaml: dict[str, Any], write_robot_yaml: WriteYaml
) -> None:
    """An ``extra_frames`` entry needs a non-empty string name, from a YAML file or from code."""
    entry = {"parent": "leg_left_6_link"}
    talos_yaml["extra_frames"] = {7: entry}  # a YAML key that is a number, not a name
    path = write_robot_yaml(talos_yaml)
    with pytest.raises(ConfigError) as info:
        load_robot(path)
    error = info.value
    assert (error.source, error.key, error.value) == (str(path), "extra_frames.7", 7)
    assert error.reason == "expected a name"
    # Built in code (no file), the error names the config class, as every config dataclass does.
    with pytest.raises(ConfigError) as info:
        dataclasses.replace(talos.config, extra_frames={"": entry})
    error = info.value
    assert (error.source, error.key, error.value) == ("RobotConfig", "extra_frames.", "")
    assert error.reason == "expected a name"


def test_a_package_url_names_the_urdf_under_the_example_robot_data_share_dir(
    talos: RobotModel, talos_yaml: dict[str, Any], write_robot_yaml: WriteYaml
) -> None:
    """RobotConfig: ``urdf: package://P/...`` is resolved under the share dir, like the ROS URL."""
    assert talos.package_dir is not None
    relative = talos.urdf_path.relative_to(talos.package_dir)
    talos_yaml["urdf"] = f"package://{relative.as_posix()}"
    robot = load_robot(write_robot_yaml(talos_yaml))
    assert robot.urdf_path == talos.urdf_path
    assert robot.joint_names == talos.joint_names


def test_a_multi_dof_urdf_joint_must_be_locked_and_the_error_names_the_file(
    talos: RobotModel, talos_yaml: dict[str, Any], tmp_path: Path, write_robot_yaml: WriteYaml
) -> None:
    """Every IK joint has one DOF: a planar one is a ConfigError (file, ``urdf``); locking it loads."""
    revolute = '<joint name="head_2_joint" type="revolute">'
    text = talos.urdf_path.read_text()
    assert text.count(revolute) == 1
    urdf = tmp_path / "talos_planar_head.urdf"
    urdf.write_text(text.replace(revolute, '<joint name="head_2_joint" type="planar">'))
    talos_yaml["urdf"] = str(urdf)
    path = write_robot_yaml(talos_yaml)
    with pytest.raises(ConfigError) as info:
        load_robot(path)
    error = info.value
    assert (error.source, error.key, error.value) == (str(path), "urdf", str(urdf))
    assert error.reason == (
        "joint head_2_joint has 4 position coordinates, not 1 (only revolute and prismatic joints "
        "are driven; continuous ones have 2); lock it (locked_joints)"
    )
    talos_yaml["locked_joints"] = [*talos_yaml["locked_joints"], "head_2_joint"]
    robot = load_robot(write_robot_yaml(talos_yaml))
    assert "head_2_joint" not in robot.joint_names
    assert "head_2_joint" in robot.locked_joint_values_rad


# ------------------------------------------------------------------ spline
def test_a_default_spline_plan_arrives_at_the_target_at_rest() -> None:
    """spline_step plans toward ``(q_ref, q̇_ref = 0)`` (module doc) unless told another end speed."""
    delta, qd = np.array([0.3, -0.2, 0.0]), np.array([0.5, 0.1, -0.4])
    end, end_velocity = spline_step(delta, qd, 0.4, 0.4)
    np.testing.assert_allclose(end, delta, atol=1e-12)
    np.testing.assert_allclose(end_velocity, np.zeros(3), atol=1e-12)


# ------------------------------------------------------------------ solver: layout and results
def test_a_frame_constrained_in_some_translation_rows_ignores_the_others(
    talos: RobotModel,
) -> None:
    """Rows left out of a frame constraint are deleted (Fig 3.6): a hand held in height only."""
    constraints = dataclasses.replace(
        talos.config.constraints,
        left_hand=RowsConfig(("z", "rx", "ry", "rz"), (1.0, 1.0, 1.0, 0.1)),
    )
    robot = replace_config(talos, constraints=constraints)
    ik = WholeBodyIK(robot)
    full = WholeBodyIK(talos)
    assert ik.n_rows == full.n_rows - 2
    at_q = ik.targets_at(robot.q_initial)
    hand = at_q.left_hand
    assert hand is not None and hand.position_m is not None

    def hand_moved(offset: list[float]) -> IkTargets:
        position = hand.position_m + np.array(offset)
        return dataclasses.replace(at_q, left_hand=dataclasses.replace(hand, position_m=position))

    horizontal = ik.solve(robot.q_initial, hand_moved([0.05, -0.03, 0.0]), iterations=0)
    assert horizontal.residuals["left_hand"].position_m == pytest.approx(0.0, abs=1e-12)
    raised = ik.solve(robot.q_initial, hand_moved([0.05, -0.03, 0.02]), iterations=0)
    assert raised.residuals["left_hand"].position_m == pytest.approx(0.02, abs=1e-12)
    # A few steps take out the height error.
    moved = ik.solve(robot.q_initial, hand_moved([0.05, -0.03, 0.02]), iterations=3)
    assert moved.residuals["left_hand"].position_m < 0.5 * 0.02


def test_a_negative_iteration_count_is_refused_saying_what_it_got(talos: RobotModel) -> None:
    """solve(iterations=-1) is the caller's bug: a ValueError naming the count, not a silent no-op."""
    ik = WholeBodyIK(talos)
    with pytest.raises(ValueError, match=r"^iterations must be >= 0, got -1$") as err:
        ik.solve(talos.q_initial, ik.targets_at(talos.q_initial), iterations=-1)
    assert not isinstance(err.value, InputRejected)


def test_the_step_norm_is_the_length_of_the_last_step_taken(talos: RobotModel) -> None:
    """IkResult.step_norm: ‖Δq‖ of the last LM step in the tangent space (0.0 without a step)."""
    ik = WholeBodyIK(talos)
    q0 = talos.q_initial
    targets = _com_moved(ik, q0)
    one = ik.solve(q0, targets, iterations=1)
    assert one.iterations == 1 and one.joints_at_limit == 0
    dq = pin.difference(talos.model, q0, one.q)
    assert isinstance(one.step_norm, float)
    assert one.step_norm == pytest.approx(float(np.linalg.norm(dq)), rel=1e-9)
    assert one.step_norm > 1e-4
    two = ik.solve(q0, targets, iterations=2)
    last = pin.difference(talos.model, ik.solve(q0, targets, iterations=1).q, two.q)
    assert two.step_norm == pytest.approx(float(np.linalg.norm(last)), rel=1e-9)
    assert ik.solve(q0, targets, iterations=0).step_norm == 0.0


# ------------------------------------------------------------------ acceleration filter
def test_a_first_order_acceleration_filter_is_accepted_and_is_butterworth() -> None:
    """LowPassConfig.order is 1..8: order 1 is a first-order Butterworth; 0 and 9 are refused."""
    dt = 0.002
    low_pass = ButterworthLowPass(LowPassConfig(5.0, 1))
    x = np.ones(50)
    y = np.array([low_pass.step(v, dt)[0] for v in x])
    expected = signal.sosfilt(signal.butter(1, 5.0, fs=1.0 / dt, output="sos"), x)
    np.testing.assert_allclose(y, expected, rtol=1e-12, atol=1e-15)
    for order in (0, 9):
        with pytest.raises(ConfigError) as info:
            LowPassConfig(5.0, order)
        assert (info.value.key, info.value.value) == ("order", order)


def test_a_cutoff_exactly_at_nyquist_passes_the_signal_unchanged() -> None:
    """ButterworthLowPass: a cut-off at or above Nyquist (here 250 Hz at 2 ms) is no filter."""
    dt = 0.002
    assert 0.5 / dt == 250.0
    for cutoff_hz in (250.0, 400.0):
        low_pass = ButterworthLowPass(LowPassConfig(cutoff_hz, 2))
        for x in ([1.0, -2.0, 3.0], [0.5, 0.0, 7.0]):
            np.testing.assert_array_equal(low_pass.step(np.array(x), dt), x)


def test_the_acceleration_filter_returns_float64_whatever_the_sample_type() -> None:
    """ButterworthLowPass.step returns the float64 ``Vec`` it is annotated with.

    Integer samples (through a pass-through filter) and long double ones (through a
    real filter) come out as float64, with the values of float64 input.
    """
    dt = 0.002
    passing = ButterworthLowPass(LowPassConfig(250.0, 2))
    y = passing.step(np.array([1, -2, 3]), dt)
    assert y.dtype == np.float64
    np.testing.assert_array_equal(y, [1.0, -2.0, 3.0])
    plain, wide = (
        ButterworthLowPass(LowPassConfig(5.0, 2)),
        ButterworthLowPass(LowPassConfig(5.0, 2)),
    )
    for x in ([0.1, 0.2, 0.3], [1.0, -1.0, 0.5]):
        expected = plain.step(np.array(x), dt)
        got = wide.step(np.array(x, dtype=np.longdouble), dt)
        assert got.dtype == np.float64
        np.testing.assert_array_equal(got, expected)


def test_the_sole_box_is_the_right_soles_bounds_in_x_then_y(
    talos_yaml: dict[str, Any], write_robot_yaml: WriteYaml
) -> None:
    """An off-centre, non-square right sole: x min, x max, y min, y max, each its own value."""
    talos_yaml["sole_polygons_m"]["right_foot"] = [
        [-0.09, -0.07], [0.14, -0.06], [0.13, 0.05], [-0.08, 0.04]
    ]  # fmt: skip
    box = sole_box_m(load_robot_config(write_robot_yaml(talos_yaml)))
    assert box == (-0.09, 0.14, -0.07, 0.05)
    assert all(type(v) is float for v in box)
