"""Every haptics rejection names its source, key and value and says why (exact messages).

Master settings, slave wrenches, floor heights and joint states that cannot
be used must be fixable from the error alone: ``source: key=value: reason``
for :class:`ConfigError`, ``field=value: reason`` for :class:`InputRejected`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pinocchio as pin
import pytest

from sim.tablis.model import load_tablis
from tablis_teleop.core.errors import ConfigError, InputRejected
from tablis_teleop.core.haptics.controller import HapticController, WorkspaceConfig
from tablis_teleop.core.haptics.dual_arm_coupling import (
    DualArmCouplingConfig,
    dual_arm_coupling_wrenches,
)
from tablis_teleop.core.haptics.feedback import SlaveFeedback, SlaveFeedbackConfig
from tablis_teleop.core.haptics.floor import FloorHeights, VirtualFloorConfig
from tablis_teleop.core.haptics.model import MasterModel
from tablis_teleop.core.haptics.shaping import BandShapingConfig
from tablis_teleop.core.haptics.thermal import EC90_FLAT_260W, MotorThermalModel, ThermalConfig
from tablis_teleop.core.types import LIMBS, LimbWrench, LimbWrenches
from tablis_teleop.core.types import FloorHeights as FloorHeightsSample

MASTER = load_tablis().master


def _config_error(call: Callable[[], object]) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        call()
    return info.value


def _rejected(call: Callable[[], object]) -> InputRejected:
    with pytest.raises(InputRejected) as info:
        call()
    return info.value


def _fields(error: ConfigError) -> tuple[str, str, object, str]:
    return error.source, error.key, error.value, error.reason


CONFIG_CASES = [
    (
        "hand box corners",
        lambda: WorkspaceConfig(hand_upper_m=(0.8, 0.75)),
        ("WorkspaceConfig", "hand_upper_m", (0.8, 0.75), "boxes need 3 numbers per corner"),
    ),
    (
        "foot box inverted",
        lambda: WorkspaceConfig(foot_upper_m=(0.6, -0.2, 0.5)),
        (
            "WorkspaceConfig",
            "foot_upper_m",
            (0.6, -0.2, 0.5),
            "must be above foot_lower_m (-0.5, -0.1, -0.2) on every axis",
        ),
    ),
    (
        "hand box flat",
        lambda: WorkspaceConfig(hand_lower_m=(0.8, -0.2, 0.55)),
        (
            "WorkspaceConfig",
            "hand_upper_m",
            (0.8, 0.75, 1.75),
            "must be above hand_lower_m (0.8, -0.2, 0.55) on every axis",
        ),
    ),
    (
        "negative coupling damping",
        lambda: DualArmCouplingConfig(damping_nspm=-1.0),
        ("DualArmCouplingConfig", "damping_nspm", -1.0, "must be finite and >= 0"),
    ),
    (
        "infinite coupling torque",
        lambda: DualArmCouplingConfig(max_torque_nm=math.inf),
        ("DualArmCouplingConfig", "max_torque_nm", math.inf, "must be finite and >= 0"),
    ),
    (
        "unknown limb",
        lambda: SlaveFeedbackConfig(limbs=("left_hand", "tail")),
        ("SlaveFeedbackConfig", "limbs", ("left_hand", "tail"), "unknown limbs ['tail']"),
    ),
    (
        "floor hysteresis",
        lambda: VirtualFloorConfig(contact_on_m=0.01, contact_off_m=0.01),
        ("VirtualFloorConfig", "contact_off_m", 0.01, "must be above contact_on_m 0.01"),
    ),
    (
        "band edges",
        lambda: BandShapingConfig(low_cutoff_hz=20.0, high_cutoff_hz=20.0),
        ("BandShapingConfig", "high_cutoff_hz", 20.0, "must be above low_cutoff_hz 20.0"),
    ),
    (
        "thermal order",
        lambda: ThermalConfig(derate_start_c=80.0, cutoff_c=80.0),
        ("ThermalConfig", "cutoff_c", 80.0, "need derate_start_c < cutoff_c < winding_limit_c"),
    ),
    (
        "thermal cut-off at the winding limit",
        lambda: ThermalConfig(cutoff_c=120.0),
        ("ThermalConfig", "cutoff_c", 120.0, "need derate_start_c < cutoff_c < winding_limit_c"),
    ),
]


@pytest.mark.parametrize(
    ("build", "expected"), [c[1:] for c in CONFIG_CASES], ids=[c[0] for c in CONFIG_CASES]
)
def test_config_error_names_source_key_value_and_reason(
    build: Callable[[], object], expected: tuple[str, str, object, str]
) -> None:
    error = _config_error(build)
    assert _fields(error) == expected
    assert str(error) == f"{expected[0]}: {expected[1]}={expected[2]!r}: {expected[3]}"


def test_config_limits_that_are_allowed() -> None:
    # Zero gains and an open band (low < high by a hair) are valid settings.
    DualArmCouplingConfig(stiffness_npm=0.0, damping_nspm=0.0, max_force_n=0.0)
    BandShapingConfig(low_cutoff_hz=19.9, high_cutoff_hz=20.0)
    VirtualFloorConfig(contact_on_m=0.0, contact_off_m=0.001)
    ThermalConfig(derate_start_c=70.0, cutoff_c=70.5, winding_limit_c=71.0)
    WorkspaceConfig(hand_lower_m=(0.0, 0.0, 0.0), hand_upper_m=(0.01, 0.01, 0.01))


def test_master_model_errors_name_the_model_and_key() -> None:
    source = f"master model {MASTER.model.name}"
    args = (MASTER.q_home_rad, MASTER.tau_limit_nm, MASTER.tau_continuous_nm)
    error = _config_error(lambda: MasterModel(MASTER.model, MASTER.ee_frames[:3], *args))
    assert _fields(error) == (source, "ee_frames", MASTER.ee_frames[:3], f"need one per {LIMBS}")
    frames = ("left_grip", "nope", *MASTER.ee_frames[2:])
    error = _config_error(lambda: MasterModel(MASTER.model, frames, *args))
    assert _fields(error) == (source, "ee_frames.right_hand", "nope", "no such frame")
    n = MASTER.model.nv
    short = MASTER.q_home_rad[:-1]
    error = _config_error(
        lambda: MasterModel(
            MASTER.model, MASTER.ee_frames, short, MASTER.tau_limit_nm, MASTER.tau_continuous_nm
        )
    )
    assert _fields(error) == (source, "q_home_rad", (n - 1,), f"expected {n} finite values")
    bad = MASTER.tau_continuous_nm.copy()
    bad[0] = math.nan
    error = _config_error(
        lambda: MasterModel(
            MASTER.model, MASTER.ee_frames, MASTER.q_home_rad, MASTER.tau_limit_nm, bad
        )
    )
    assert _fields(error) == (source, "tau_continuous_nm", (n,), f"expected {n} finite values")
    limits = MASTER.tau_limit_nm.copy()
    limits[3] = 0.0
    error = _config_error(
        lambda: MasterModel(
            MASTER.model, MASTER.ee_frames, MASTER.q_home_rad, limits, MASTER.tau_continuous_nm
        )
    )
    assert _fields(error) == (source, "tau_limit_nm", limits.tolist(), "must be > 0")


def test_unknown_master_joint_is_a_key_error() -> None:
    with pytest.raises(KeyError, match=f"^\"no joint 'elbow_9' in {MASTER.model.name}\"$"):
        MASTER.joint_index("elbow_9")
    assert MASTER.joint_index(MASTER.joint_names[4]) == 4


def _wrenches(stamp_ns: int, **limbs: tuple[list[float], list[float]]) -> LimbWrenches:
    out = {limb: LimbWrench() for limb in LIMBS}
    for limb, (force, torque) in limbs.items():
        out[limb] = LimbWrench(
            force_world_n=np.asarray(force, float), torque_world_nm=np.asarray(torque, float)
        )
    return LimbWrenches(stamp_ns=stamp_ns, **out)


def test_bad_slave_wrenches_name_the_limb() -> None:
    config = SlaveFeedbackConfig(max_force_n=100.0, max_torque_nm=10.0)
    feedback = SlaveFeedback(config)
    sample = _wrenches(1, right_foot=([0.0, math.nan, 0.0], [0.0, 0.0, 0.0]))
    error = _rejected(lambda: feedback.update(sample))
    assert str(error) == "right_foot.world=[0.0, nan, 0.0, 0.0, 0.0, 0.0]: non-finite wrench"
    sample = _wrenches(1, left_foot=([60.0, 0.0, 80.1], [0.0, 0.0, 0.0]))
    error = _rejected(lambda: feedback.update(sample))
    assert str(error) == "left_foot.world.force=[60.0, 0.0, 80.1]: above 100.0 N"
    sample = _wrenches(1, right_hand=([0.0, 0.0, 0.0], [6.0, 8.0, 0.1]))
    error = _rejected(lambda: feedback.update(sample))
    assert str(error) == "right_hand.world.torque=[6.0, 8.0, 0.1]: above 10.0 N m"
    # Exactly at the limits is accepted (force 100 N, torque 10 N m).
    feedback.update(_wrenches(2, left_foot=([60.0, 0.0, 80.0], [6.0, 8.0, 0.0])))
    error = _rejected(lambda: feedback.update(_wrenches(2)))
    assert str(error) == "stamp_ns=2: not newer than the last sample"
    feedback.update(_wrenches(3))


def test_bad_floor_heights_are_rejected() -> None:
    heights = FloorHeights(VirtualFloorConfig(max_floor_height_m=0.3))
    error = _rejected(lambda: heights.update(FloorHeightsSample(5, 0.0, math.inf, True, True)))
    assert str(error) == "right_floor_height_m=inf: must be finite and within ±0.3 m"
    error = _rejected(lambda: heights.update(FloorHeightsSample(5, -0.31, 0.0, True, True)))
    assert str(error) == "left_floor_height_m=-0.31: must be finite and within ±0.3 m"
    heights.update(FloorHeightsSample(5, -0.3, 0.3, True, True))
    np.testing.assert_array_equal(heights.targets_m, [-0.3, 0.3])
    error = _rejected(lambda: heights.update(FloorHeightsSample(4, 0.0, 0.0, True, True)))
    assert str(error) == "stamp_ns=4: older than the last sample"
    heights.update(FloorHeightsSample(5, 0.1, 0.1, True, True))  # same stamp: accepted
    np.testing.assert_array_equal(heights.targets_m, [0.1, 0.1])


def test_coupling_inputs_are_checked() -> None:
    eye, zero3, zero6 = np.eye(3), np.zeros(3), np.zeros(6)
    right_in_left = np.eye(4)
    config = DualArmCouplingConfig()
    error = _rejected(
        lambda: dual_arm_coupling_wrenches(
            [0.0, 0.0], eye, zero6, zero3, eye, zero6, right_in_left, config
        )
    )
    assert str(error) == "left_position_m=[0.0, 0.0]: non-finite or not (3,)"
    twist = np.array([0.0, 0.0, 0.0, math.nan, 0.0, 0.0])
    error = _rejected(
        lambda: dual_arm_coupling_wrenches(
            zero3, eye, zero6, zero3, eye, twist, right_in_left, config
        )
    )
    assert error.field == "right_twist" and error.reason == "non-finite or not (6,)"
    error = _rejected(
        lambda: dual_arm_coupling_wrenches(
            zero3, eye, twist, zero3, eye, zero6, right_in_left, config
        )
    )
    assert error.field == "left_twist"


def test_controller_rejects_bad_period_and_state() -> None:
    controller = HapticController(MASTER)
    n = MASTER.n_joints
    q, v = MASTER.q_home_rad, np.zeros(n)
    for dt in (0.0, -1e-3, math.inf, math.nan):
        error = _rejected(lambda dt=dt: controller.step(0.0, dt, q, v))
        assert (error.field, error.reason) == ("dt_s", "must be a positive finite period")
    error = _rejected(lambda: controller.step(0.0, 1e-3, q[:-1], v))
    assert str(error) == f"joint_state=({(n - 1,)}, {(n,)}): expected {n} positions and velocities"
    bad_v = v.copy()
    bad_v[2] = math.nan
    error = _rejected(lambda: controller.step(0.0, 1e-3, q, bad_v))
    assert error.field == "joint_state" and error.value == q.tolist()
    assert error.reason == "non-finite position or velocity"


def test_thermal_model_needs_one_flag_per_motor() -> None:
    with pytest.raises(ValueError, match=r"^0 motors but 1 forced_air flags$"):
        MotorThermalModel((), (True,))


def test_a_master_model_built_here_names_its_joints() -> None:
    # Built inside the test (MASTER is built at import, before any test runs).
    master = MasterModel(
        MASTER.model,
        MASTER.ee_frames,
        MASTER.q_home_rad,
        MASTER.tau_limit_nm,
        MASTER.tau_continuous_nm,
    )
    assert master.joint_names == tuple(MASTER.model.names[1:])
    assert master.n_joints == len(master.joint_names) == MASTER.model.nv
    name = master.joint_names[7]
    assert master.joint_index(name) == 7


def test_a_master_with_a_multi_dof_joint_is_rejected() -> None:
    model = pin.Model()
    model.name = "floating"
    model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    error = _config_error(lambda: MasterModel(model, (), np.zeros(7), np.ones(6), np.ones(6)))
    assert _fields(error) == (
        "master model floating",
        "joints",
        7,
        "every joint must be 1-DOF revolute (nq == nv)",
    )


def test_switching_the_fans_changes_only_the_air_resistances() -> None:
    params = (EC90_FLAT_260W, EC90_FLAT_260W)
    model = MotorThermalModel(params, (False, False))
    model.winding_c[:] = (60.0, 70.0)
    model.set_forced_air((True, False), params)
    np.testing.assert_array_equal(model.forced_air, [True, False])
    np.testing.assert_array_equal(
        model.r_wa, [EC90_FLAT_260W.winding_air_forced_kpw, EC90_FLAT_260W.winding_air_kpw]
    )
    np.testing.assert_array_equal(
        model.r_ha, [EC90_FLAT_260W.housing_air_forced_kpw, EC90_FLAT_260W.housing_air_kpw]
    )
    np.testing.assert_array_equal(model.winding_c, [60.0, 70.0])  # temperatures are kept
    # With the fan on, the first motor cools faster from the same temperature.
    model.winding_c[:] = 70.0
    model.housing_c[:] = 60.0
    model.step(np.zeros(2), 10.0)
    assert model.winding_c[0] < model.winding_c[1]


def test_master_state_is_stamped_with_the_cycle_time() -> None:
    controller = HapticController(MASTER)
    out = controller.step(1.25, 1e-3, MASTER.q_home_rad, np.zeros(MASTER.n_joints))
    assert out.master.stamp_ns == 1_250_000_000
    assert out.haptic.stamp_ns == 1_250_000_000
