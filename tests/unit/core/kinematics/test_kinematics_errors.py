"""Every kinematics validation names its source, key and value and says why (exact messages).

A bad robot YAML or IK input must be fixable from the error alone, so these
tests pin the whole ``str(exc)``: ``source: key=value: reason`` for
:class:`ConfigError`, ``field=value: reason`` for :class:`InputRejected`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from tablis_teleop.core.errors import ConfigError, InputRejected
from tablis_teleop.core.kinematics.dual_arm import DualArmConfig, DualArmCoupler
from tablis_teleop.core.kinematics.retarget import RetargetConfig
from tablis_teleop.core.kinematics.robot_model import (
    FRAME_ROWS,
    ConstraintsConfig,
    FramesConfig,
    InitialPostureConfig,
    JointReferenceConfig,
    JointSpeedConfig,
    JointWeightsConfig,
    RobotConfig,
    RowsConfig,
    SolePolygonsConfig,
)
from tablis_teleop.core.kinematics.smoother import SplineSmoother, spline_duration
from tablis_teleop.core.kinematics.whole_body_ik import FrameTarget, IkConfig, IkTargets
from tablis_teleop.core.kinematics.zmp_reference import (
    LowPassConfig,
    ZmpReferenceConfig,
    ZmpReferenceGenerator,
)

SQUARE = ((0.0, 0.0), (0.1, 0.0), (0.1, 0.1), (0.0, 0.1))


def _robot_config(**changes: Any) -> RobotConfig:
    fields: dict[str, Any] = {
        "name": "bot",
        "urdf": "bot.urdf",
        "frames": FramesConfig("lf", "rf", "lh", "rh", "head", "base"),
        "sole_polygons_m": SolePolygonsConfig(SQUARE, SQUARE),
    }
    fields.update(changes)
    return RobotConfig(**fields)


# (what is built, source, key, value, reason)
CONFIG_CASES: list[tuple[str, Callable[[], object], str, str, object, str]] = [
    (
        "duplicate row",
        lambda: RowsConfig(("x", "x")),
        "RowsConfig",
        "rows",
        ("x", "x"),
        "duplicate row",
    ),
    (
        "unknown row",
        lambda: RowsConfig(("x", "pitch")),
        "RowsConfig",
        "rows",
        "pitch",
        f"unknown row (known: {FRAME_ROWS})",
    ),
    (
        "weight count",
        lambda: RowsConfig(("x", "y", "z"), (1.0, 2.0)),
        "RowsConfig",
        "weights",
        (1.0, 2.0),
        "one weight, or one per row",
    ),
    (
        "negative weight",
        lambda: RowsConfig(("x",), (-1.0,)),
        "RowsConfig",
        "weights",
        (-1.0,),
        "weights must be >= 0",
    ),
    (
        "reference weight",
        lambda: JointReferenceConfig(weight=-0.1),
        "JointReferenceConfig",
        "weight",
        -0.1,
        "must be >= 0",
    ),
    (
        "duplicate reference joint",
        lambda: JointReferenceConfig(joints=("a", "a")),
        "JointReferenceConfig",
        "joints",
        ("a", "a"),
        "duplicate",
    ),
    (
        "targets not a mapping",
        lambda: JointReferenceConfig(targets_rad=[1.0]),  # type: ignore[arg-type]
        "JointReferenceConfig",
        "targets_rad",
        [1.0],
        "expected a mapping",
    ),
    (
        "target not a number",
        lambda: JointReferenceConfig(targets_rad={"a": True}),
        "JointReferenceConfig",
        "targets_rad.a",
        True,
        "expected a number",
    ),
    (
        "target not finite",
        lambda: JointReferenceConfig(targets_rad={"a": math.inf}),
        "JointReferenceConfig",
        "targets_rad.a",
        math.inf,
        "expected a number",
    ),
    (
        "COM rotation row",
        lambda: ConstraintsConfig(com=RowsConfig(("x", "rz"))),
        "ConstraintsConfig",
        "com.rows",
        "rz",
        "COM rows are x, y, z",
    ),
    *[
        (
            f"joint weight {key}",
            (lambda key=key: JointWeightsConfig(**{key: 0.0})),
            "JointWeightsConfig",
            key,
            0.0,
            "must be > 0",
        )
        for key in ("default", "base_translation", "base_rotation")
    ],
    (
        "joint weight zero",
        lambda: JointWeightsConfig(joints={"knee": 0.0}),
        "JointWeightsConfig",
        "joints.knee",
        0.0,
        "must be >= 1e-12",
    ),
    *[
        (
            f"speed {key}",
            (lambda key=key: JointSpeedConfig(**{key: -1.0})),
            "JointSpeedConfig",
            key,
            -1.0,
            "must be > 0",
        )
        for key in ("fraction_of_urdf_limit", "base_translation_mps", "base_rotation_radps")
    ],
    (
        "joint speed zero",
        lambda: JointSpeedConfig(joints_radps={"knee": 0.0}),
        "JointSpeedConfig",
        "joints_radps.knee",
        0.0,
        "must be >= 1e-09",
    ),
    (
        "posture not a number",
        lambda: InitialPostureConfig(joints_rad={"knee": "bent"}),
        "InitialPostureConfig",
        "joints_rad.knee",
        "bent",
        "expected a number",
    ),
    (
        "sole not pairs",
        lambda: SolePolygonsConfig(((0.0, 0.0, 0.0),), SQUARE),
        "SolePolygonsConfig",
        "left_foot",
        ((0.0, 0.0, 0.0),),
        "vertices must be [x, y] pairs",
    ),
    (
        "sole too few vertices",
        lambda: SolePolygonsConfig(SQUARE, ((0, 0), (1, 0))),
        "SolePolygonsConfig",
        "right_foot",
        [[0.0, 0.0], [1.0, 0.0]],
        ">= 3 vertices",
    ),
    (
        # integer vertices: the error shows them as the floats the code uses
        "sole clockwise",
        lambda: SolePolygonsConfig(((0, 0), (0, 1), (1, 0)), SQUARE),
        "SolePolygonsConfig",
        "left_foot",
        [[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]],
        "not counter-clockwise",
    ),
    (
        "empty robot name",
        lambda: _robot_config(name=""),
        "RobotConfig",
        "name",
        "",
        "must not be empty",
    ),
    (
        "negative margin",
        lambda: _robot_config(joint_limit_margin_rad=-0.01),
        "RobotConfig",
        "joint_limit_margin_rad",
        -0.01,
        "must be >= 0",
    ),
    (
        "limits not a mapping",
        lambda: _robot_config(joint_limits_rad=[[0.0, 1.0]]),
        "RobotConfig",
        "joint_limits_rad",
        [[0.0, 1.0]],
        "expected a mapping",
    ),
    (
        "limit not a pair",
        lambda: _robot_config(joint_limits_rad={"knee": [0.0]}),
        "RobotConfig",
        "joint_limits_rad.knee",
        [0.0],
        "expected [lower, upper] in rad",
    ),
    (
        "limit reversed",
        lambda: _robot_config(joint_limits_rad={"knee": [1.0, 0.5]}),
        "RobotConfig",
        "joint_limits_rad.knee",
        [1.0, 0.5],
        "lower must be < upper",
    ),
    (
        "iterations",
        lambda: IkConfig(iterations_per_cycle=0),
        "IkConfig",
        "iterations_per_cycle",
        0,
        ">= 1",
    ),
    (
        "damping bias",
        lambda: IkConfig(damping_bias=0.0),
        "IkConfig",
        "damping_bias",
        0.0,
        "must be > 0",
    ),
    *[
        (
            f"IK {key}",
            (lambda key=key: IkConfig(**{key: 0.0})),
            "IkConfig",
            key,
            0.0,
            "must be > 0",
        )
        for key in (
            "max_joint_step_rad",
            "max_base_step_m",
            "position_tolerance_m",
            "rotation_tolerance_rad",
        )
    ],
    (
        "retarget scale",
        lambda: RetargetConfig(scale=0.0),
        "RetargetConfig",
        "scale",
        0.0,
        "must be > 0",
    ),
    (
        "low-pass cut-off",
        lambda: LowPassConfig(cutoff_hz=0.0),
        "LowPassConfig",
        "cutoff_hz",
        0.0,
        "must be > 0",
    ),
    (
        "low-pass order",
        lambda: LowPassConfig(order=9),
        "LowPassConfig",
        "order",
        9,
        "must be in 1..8",
    ),
    (
        "gravity",
        lambda: ZmpReferenceConfig(gravity_mps2=-9.81),
        "ZmpReferenceConfig",
        "gravity_mps2",
        -9.81,
        "must be > 0",
    ),
    (
        "release blend",
        lambda: DualArmConfig(release_blend_s=-0.1),
        "DualArmConfig",
        "release_blend_s",
        -0.1,
        "must be finite, >= 0",
    ),
    (
        "acceleration cut-off",
        lambda: ZmpReferenceConfig(acceleration_cutoff_hz=0.0),
        "ZmpReferenceConfig",
        "acceleration_cutoff_hz",
        0.0,
        "must be > 0",
    ),
]


@pytest.mark.parametrize(
    ("build", "source", "key", "value", "reason"),
    [case[1:] for case in CONFIG_CASES],
    ids=[case[0] for case in CONFIG_CASES],
)
def test_config_error_names_source_key_value_and_reason(
    build: Callable[[], object], source: str, key: str, value: object, reason: str
) -> None:
    with pytest.raises(ConfigError) as info:
        build()
    error = info.value
    assert (error.source, error.key, error.value, error.reason) == (source, key, value, reason)
    assert str(error) == f"{source}: {key}={value!r}: {reason}"


def test_sub_hertz_cut_offs_are_valid() -> None:
    # Slow drifts are filtered below 1 Hz; only 0 and negative cut-offs are wrong.
    assert LowPassConfig(cutoff_hz=0.5).cutoff_hz == 0.5
    assert ZmpReferenceConfig(acceleration_cutoff_hz=0.5).acceleration_cutoff_hz == 0.5


def _rejected(call: Callable[[], object]) -> InputRejected:
    with pytest.raises(InputRejected) as info:
        call()
    return info.value


def test_frame_target_position_of_wrong_length_is_named() -> None:
    error = _rejected(lambda: FrameTarget.of([0.1, 0.2], np.eye(3), "left_hand"))
    assert str(error) == "left_hand.position=[0.1, 0.2]: expected 3 values"


def test_joint_reference_with_a_missing_value_is_rejected_not_a_crash() -> None:
    # None in a list becomes NaN as float: a rejection the caller handles, not a TypeError.
    targets = IkTargets.of(None, None, None, None, None, joint_reference_rad=[0.1, None])
    error = _rejected(targets.validate)
    assert error.field == "joint_reference_rad"
    assert error.reason == "non-finite"
    assert error.value[0] == 0.1 and math.isnan(error.value[1])


def test_joint_reference_of_wrong_length_is_rejected() -> None:
    targets = IkTargets.of(None, None, None, None, None, joint_reference_rad=[0.1, 0.2])
    error = _rejected(lambda: targets.validate(3))
    assert str(error) == "joint_reference_rad=[0.1, 0.2]: expected 3 values"


def test_smoother_errors_say_what_to_do() -> None:
    smoother = SplineSmoother(np.ones(2))
    with pytest.raises(ValueError, match=r"^call reset\(\) before step\(\)$"):
        smoother.step(np.zeros(2), 0.01)
    smoother.reset(np.zeros(2))
    error = _rejected(lambda: smoother.step(np.array([0.0, math.nan]), 0.01))
    assert error.field == "q_ref" and error.reason == "non-finite"


def test_zmp_reference_errors_name_the_input() -> None:
    generator = ZmpReferenceGenerator(None)
    with pytest.raises(ValueError, match=r"^ZmpReferenceGenerator was built without a robot$"):
        generator.com_of(np.zeros(7))
    error = _rejected(lambda: generator.step_com([0.0, math.nan, 0.9], 0.002))
    assert error.field == "com_position_m" and error.reason == "non-finite"
    assert error.value[0] == 0.0 and math.isnan(error.value[1]) and error.value[2] == 0.9
    error = _rejected(lambda: generator.step_com([0.0, 0.0, 0.9], 0.002, math.nan))
    assert error.field == "floor_height_m" and error.reason == "non-finite"
    assert math.isnan(error.value)
    with pytest.raises(ValueError, match=r"^dt must be > 0, got 0\.0$"):
        generator.step_com([0.0, 0.0, 0.9], 0.0)


def test_missing_values_in_targets_are_rejected_not_a_crash() -> None:
    # None inside an array-like becomes NaN and is rejected as non-finite.
    error = _rejected(lambda: FrameTarget.of(None, [0.0, 0.0, None, 1.0], "head"))
    assert (error.field, error.reason) == ("head.orientation", "non-finite")
    target = FrameTarget.of([0.1, None, 0.2], np.eye(3), "left_hand")
    error = _rejected(lambda: target.validate("left_hand"))
    assert (error.field, error.reason) == ("left_hand.position", "non-finite or not (3,)")
    error = _rejected(lambda: FrameTarget.of([0.1], np.eye(3)))
    assert error.field == "target.position"


def test_dual_arm_activation_names_the_bad_hand() -> None:
    coupler = DualArmCoupler()
    good = np.eye(4)
    bad = np.eye(4).tolist()
    bad[0][3] = None
    error = _rejected(lambda: coupler.activate(good, bad, good, good))
    assert (error.field, error.reason) == ("right_hand", "non-finite or not a (4, 4) transform")
    assert not coupler.active
    error = _rejected(lambda: coupler.activate(good, good, good, np.zeros((3, 3))))
    assert error.field == "right_hand"


def test_joint_weights_are_kept_read_only_as_floats() -> None:
    weights = JointWeightsConfig(joints={"knee": 2})
    assert weights.joints == {"knee": 2.0}
    assert isinstance(weights.joints["knee"], float)
    with pytest.raises(TypeError):
        weights.joints["knee"] = 3.0  # type: ignore[index]


def test_peak_limited_duration_grows_with_the_current_speed() -> None:
    # thesis rule: T = |delta| / V_avg; peak-limited: times (1 + |qd| / (2 V_avg)).
    delta, qd, v_avg = np.array([0.1, 0.05]), np.array([0.2, 0.0]), np.array([0.4, 0.5])
    assert spline_duration(delta, qd, v_avg, 0.002) == pytest.approx(0.25)
    assert spline_duration(delta, qd, v_avg, 0.002, "peak_limited") == pytest.approx(0.3125)
    assert spline_duration(delta, qd, v_avg, 0.5) == 0.5
    assert spline_duration(delta, qd, v_avg, 0.002, min_duration_s=0.4) == 0.4


@pytest.mark.parametrize(
    ("com", "field"),
    [(np.zeros((3, 1)), "com_position_m"), (np.zeros((1, 3)), "com_position_m")],
)
def test_a_com_target_of_the_wrong_shape_is_rejected_even_alone(com, field):
    """The batch check of IkTargets.validate must not pass what the field check rejects.

    A COM-only target of shape (3, 1) or (1, 3) stacked to a batch that reshaped to
    (n, 3); it reached the IK as a plain ValueError (or silently, for (1, 3)).
    """
    with pytest.raises(InputRejected) as err:
        IkTargets(com, None, None, None, None).validate()
    assert err.value.field == field


def test_a_flat_rotation_target_is_rejected_even_alone():
    """A (9,) rotation as the only oriented target is named, not reshaped into a matrix."""
    flat = FrameTarget(None, np.eye(3).reshape(9))
    with pytest.raises(InputRejected) as err:
        IkTargets(None, None, None, None, None, head=flat).validate()
    assert err.value.field == "head.orientation"
