import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from tablis_teleop.core.balance.workspace import (
    ContactIntentFilter,
    RotationLimits,
    clamp_com_height,
    limit_reach,
    limit_rotation,
    limit_step_reach,
    quat_conjugate,
    quat_from_yaw,
    quat_from_yaw_tilt,
    quat_multiply,
    quat_normalized,
    wrap_angle,
    yaw_tilt_from_quat,
)

quaternions = st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(
    lambda q: np.linalg.norm(q) > 0.1
)


@settings(max_examples=60, deadline=None)
@given(a=quaternions, b=quaternions)
def test_quaternion_product_matches_scipy(a, b):
    qa, qb = quat_normalized(tuple(a)), quat_normalized(tuple(b))
    got = Rotation.from_quat(quat_multiply(qa, qb))
    want = Rotation.from_quat(qa) * Rotation.from_quat(qb)
    assert (got.inv() * want).magnitude() < 1e-9
    identity = Rotation.from_quat(quat_multiply(quat_conjugate(qa), qa))
    assert identity.magnitude() < 1e-9


@settings(max_examples=80, deadline=None)
@given(q=quaternions)
def test_yaw_tilt_split_round_trip_and_meaning(q):
    q = quat_normalized(tuple(q))
    yaw, tx, ty = yaw_tilt_from_quat(q)
    rebuilt = quat_from_yaw_tilt(yaw, tx, ty)
    assert (Rotation.from_quat(rebuilt).inv() * Rotation.from_quat(q)).magnitude() < 1e-7
    # The tilt is the angle between the body z axis and the world z axis.
    z_axis = Rotation.from_quat(q).apply([0.0, 0.0, 1.0])
    assert math.hypot(tx, ty) == pytest.approx(math.acos(np.clip(z_axis[2], -1, 1)), abs=1e-7)
    # The yaw is a rotation about world z applied after the tilt.
    tilt_only = Rotation.from_quat(quat_from_yaw_tilt(0.0, tx, ty))
    assert (Rotation.from_euler("z", yaw) * tilt_only).approx_equal(Rotation.from_quat(q), 1e-7)


def test_limit_rotation():
    limits = RotationLimits.from_degrees(yaw=(-20, 5), tilt_x=(-30, 30), tilt_y=(-30, 30))
    inside = quat_from_yaw_tilt(math.radians(-10), 0.1, -0.2)
    assert limit_rotation(inside, limits) == (inside, False)
    clamped, hit = limit_rotation(
        quat_from_yaw_tilt(math.radians(40), math.radians(50), 0.0), limits
    )
    yaw, tx, ty = yaw_tilt_from_quat(clamped)
    assert hit
    assert (math.degrees(yaw), math.degrees(tx), ty) == pytest.approx((5.0, 30.0, 0.0), abs=1e-9)
    # Relative to a reference frame: a foot yawed with the COM is within limits.
    heading = quat_from_yaw(1.0)
    foot = quat_from_yaw(1.0 - math.radians(10))
    assert limit_rotation(foot, limits, heading) == (foot, False)


def test_limit_step_reach_and_crossing():
    # Left swing foot, right support at the origin heading +x.
    xy, reach, crossing = limit_step_reach((0.3, 0.4), (0.0, 0.0), 0.0, True, 0.25, 0.16)
    assert reach and not crossing and xy == pytest.approx((0.15, 0.2))
    xy, reach, crossing = limit_step_reach((0.0, -0.1), (0.0, 0.0), 0.0, True, 0.25, 0.16)
    assert crossing and xy[1] == pytest.approx(0.16)
    xy, _, crossing = limit_step_reach((0.3, 0.05), (0.0, 0.0), 0.0, True, 0.25, 0.16)
    assert crossing and xy[1] == pytest.approx(0.16) and math.hypot(*xy) <= 0.25 + 1e-12
    # Right swing foot beside a left support foot that is turned by 90 deg.
    xy, _, crossing = limit_step_reach((-0.05, 0.0), (0.0, 0.0), math.pi / 2, False, 0.25, 0.16)
    assert crossing and xy[0] == pytest.approx(0.16)
    assert limit_step_reach((0.1, -0.2), (0.0, 0.0), 0.0, False, 0.25, 0.16) == (
        (0.1, -0.2),
        False,
        False,
    )


def test_com_height_and_wrap():
    assert clamp_com_height(0.5, 0.9, -0.15, 0.03) == (pytest.approx(0.75), True)
    assert clamp_com_height(0.92, 0.9, -0.15, 0.03) == (0.92, False)
    assert wrap_angle(3 * math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)


def test_contact_intent_hysteresis():
    intent = ContactIntentFilter(20.0, 50.0)
    seq = [400, 30, 19, 30, 49, 51, 30, 19]
    assert [intent.step(f, 0.002) for f in seq] == [
        False,
        False,
        True,
        True,
        True,
        False,
        False,
        True,
    ]
    intent.reset()
    assert not intent.lifted
    with pytest.raises(ValueError):
        ContactIntentFilter(50.0, 20.0)
    with pytest.raises(ValueError):
        quat_normalized((0.0, 0.0, 0.0, 0.0))


def test_limit_reach_keeps_the_direction_and_passes_what_is_inside():
    center = (1.0, 2.0, 0.9)
    assert limit_reach((1.5, 2.0, 0.9), center, 1.0) == ((1.5, 2.0, 0.9), False)
    point, clamped = limit_reach((1.0, 2.0, 10.9), center, 1.2)
    assert clamped and point == pytest.approx((1.0, 2.0, 2.1))
    point, clamped = limit_reach((4.0, 6.0, 0.9), center, 1.0)  # 3-4-5 triangle
    assert clamped and point == pytest.approx((1.6, 2.8, 0.9))
