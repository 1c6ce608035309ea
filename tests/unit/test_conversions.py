"""Every message <-> core type conversion round-trips exactly."""

import numpy as np
import pytest

from tablis_teleop import conversions as cv
from tablis_teleop.core import types as ct

RNG = np.random.default_rng(7)


def _pose():
    q = RNG.normal(size=4)
    return ct.Pose.of(RNG.normal(size=3), q / np.linalg.norm(q))


def _trace():
    return (
        ct.StageStamp("operator_tracker", 0, 1_700_000_000_000_000_001, 12_500_000),
        ct.StageStamp(
            "balance_assist", 1_700_000_000_000_100_000, 1_700_000_000_000_200_000, 14_000_000
        ),
    )


def _foot(mode):
    return ct.FootStateData(mode, 0.05, 0.07, True)


def _limb_wrench():
    return ct.LimbWrench(*(RNG.normal(size=3) for _ in range(4)), in_contact=True)


SAMPLES = [
    ct.WholeBodyTargets(
        stamp_ns=1_234_567_890_123,
        seq=42,
        com=_pose(),
        head=_pose(),
        left_hand=_pose(),
        right_hand=_pose(),
        left_foot=_pose(),
        right_foot=_pose(),
        left_foot_force_n=310.0,
        right_foot_force_n=12.5,
        left_contact_intent=ct.ContactIntent.LANDED,
        right_contact_intent=ct.ContactIntent.LIFTED,
        trace=_trace(),
    ),
    ct.BalanceState(
        stamp_ns=5,
        com_m=RNG.normal(size=3),
        com_velocity_mps=RNG.normal(size=3),
        dcm_m=RNG.normal(size=3),
        extended_dcm_m=RNG.normal(size=3),
        ccm_m=RNG.normal(size=3),
        zmp_ref_m=RNG.normal(size=3),
        zmp_measured_m=RNG.normal(size=3),
        zmp_measured_valid=True,
        support_region_m=RNG.normal(size=(6, 2)),
        omega_radps=3.2,
        landing_delay_s=0.1,
        dcm_margin_m=0.01,
        ccm_margin_m=0.02,
        com_velocity_limited=True,
        left_foot=_foot(ct.FootMode.SUPPORT),
        right_foot=_foot(ct.FootMode.LOCKED_FOR_LANDING),
        rejected_inputs=3,
        trace=_trace(),
    ),
    ct.WholeBodyCommand(
        stamp_ns=9,
        seq=3,
        joint_names=("a", "b", "c"),
        positions_rad=RNG.normal(size=3),
        velocities_radps=RNG.normal(size=3),
        base_pose=_pose(),
        com_ref_m=RNG.normal(size=3),
        zmp_ref_m=RNG.normal(size=3),
        trace=_trace(),
    ),
    ct.LimbWrenches(
        stamp_ns=11,
        left_hand=_limb_wrench(),
        right_hand=_limb_wrench(),
        left_foot=_limb_wrench(),
        right_foot=_limb_wrench(),
        trace=_trace(),
    ),
    ct.FloorHeights(
        stamp_ns=13,
        left_floor_height_m=0.0,
        right_floor_height_m=0.07,
        left_detected=False,
        right_detected=True,
        trace=_trace(),
    ),
    ct.DelayProbe(
        seq=7,
        segment="slave",
        sent_wall_ns=100,
        reflected_wall_ns=200,
        returned_wall_ns=300,
        reflected_by="/slave_stabilizer",
    ),
    ct.DelayStatistics(
        stamp_ns=17,
        segment="master",
        window_s=1.0,
        sent=100,
        received=98,
        lost=2,
        loss_ratio=0.02,
        mean_s=0.003,
        p50_s=0.0028,
        p99_s=0.006,
        max_s=0.009,
        min_s=0.001,
    ),
    ct.HapticState(
        stamp_ns=19,
        joint_names=("j1", "j2"),
        tau_gcomp_nm=RNG.normal(size=2),
        tau_jlimit_nm=RNG.normal(size=2),
        tau_refpos_nm=RNG.normal(size=2),
        tau_feedback_nm=RNG.normal(size=2),
        tau_total_nm=RNG.normal(size=2),
        limbs=tuple(
            ct.LimbHaptics(limb, *(RNG.normal(size=6) for _ in range(6))) for limb in ct.LIMBS
        ),
        feedback_age_s=0.02,
        feedback_stale=False,
        trace=_trace(),
    ),
]


def _same(a, b):
    if isinstance(a, ct.Pose):
        return a.allclose(b, atol=0.0)
    if isinstance(a, np.ndarray):
        return np.array_equal(a, b)
    if isinstance(a, tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if hasattr(a, "__dataclass_fields__"):
        return type(a) is type(b) and all(
            _same(getattr(a, f), getattr(b, f)) for f in a.__dataclass_fields__
        )
    return a == b


@pytest.mark.parametrize("data", SAMPLES, ids=lambda d: type(d).__name__)
def test_round_trip(data):
    back = cv.from_msg(cv.to_msg(data))
    assert _same(data, back), (data, back)


def test_every_message_type_is_covered():
    covered = {type(cv.to_msg(d)).__name__ for d in SAMPLES}
    from tablis_interfaces import msg

    top_level = {
        "WholeBodyTargets",
        "BalanceState",
        "WholeBodyCommand",
        "LimbWrenches",
        "FloorHeights",
        "DelayProbe",
        "DelayStatistics",
        "HapticState",
    }
    assert covered == top_level
    assert all(hasattr(msg, name) for name in top_level)


def test_time_conversion_is_exact():
    for ns in (0, 1, 999_999_999, 1_000_000_000, 1_765_000_000_123_456_789):
        assert cv.ns_from_time(cv.time_from_ns(ns)) == ns


def test_unknown_types_fail_loudly():
    with pytest.raises(TypeError):
        cv.to_msg(object())
    with pytest.raises(TypeError):
        cv.from_msg(3)


def test_validation_rejects_nan_and_unnormalised_quaternions():
    from tablis_teleop.core.errors import InputRejected

    good = SAMPLES[0]
    assert good.validated() is good
    with pytest.raises(InputRejected, match=r"left_hand\.position"):
        ct.Pose.of([np.nan, 0, 0]).validated("left_hand")
    with pytest.raises(InputRejected, match="quaternion norm"):
        ct.Pose.of([0, 0, 0], [0, 0, 0, 2.0]).validated("head")
