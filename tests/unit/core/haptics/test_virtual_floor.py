"""Virtual floor: stance hysteresis, rate-limited floor heights, SE(2) walking odometry."""

import math

import numpy as np
import pytest

from tablis_teleop.core.errors import ConfigError, InputRejected
from tablis_teleop.core.haptics.floor import (
    FloorHeights,
    FloorOdometry,
    FootContacts,
    VirtualFloorConfig,
)
from tablis_teleop.core.types import FloorHeights as FloorHeightsSample


def test_contacts_have_hysteresis():
    contacts = FootContacts(VirtualFloorConfig(contact_on_m=0.0, contact_off_m=0.005))
    assert contacts.update((0.01, -0.002)) == (False, True)
    assert contacts.update((0.003, 0.004)) == (False, True)  # right stays down below 5 mm
    assert contacts.update((-0.001, 0.006)) == (True, False)
    with pytest.raises(ConfigError):
        VirtualFloorConfig(contact_on_m=0.01, contact_off_m=0.005)


def test_floor_heights_rate_limited_and_validated():
    heights = FloorHeights(VirtualFloorConfig(max_floor_rate_mps=0.2))
    heights.update(FloorHeightsSample(1, 0.07, 0.0, True, False))
    for _ in range(100):
        out = heights.step(0.001)
    assert out[0] == pytest.approx(0.02) and out[1] == 0.0  # 0.2 m/s for 0.1 s
    for _ in range(1000):
        out = heights.step(0.001)
    assert out[0] == pytest.approx(0.07)
    with pytest.raises(InputRejected):
        heights.update(FloorHeightsSample(2, math.nan, 0.0, True, False))
    with pytest.raises(InputRejected):
        heights.update(FloorHeightsSample(3, 3.0, 0.0, True, False))


def test_stance_foot_sliding_back_moves_the_odometry_forward():
    odom = FloorOdometry()
    for k in range(101):  # left foot in stance slides back 0.2 m; right in the air moves forward
        left = (0.1 - 0.002 * k, 0.17, 0.0)
        right = (-0.1 + 0.002 * k, -0.17, 0.0)
        odom.update((left, right), (True, False), (100.0, 0.0))
    assert odom.pose[0] == pytest.approx(0.2) and odom.pose[1] == pytest.approx(0.0)
    assert odom.walked_distance_m == pytest.approx(0.2)
    # The stance foot stands still in the world.
    assert odom.to_world(np.array([left[0], left[1], 0.0]))[0] == pytest.approx(0.1)


def test_odometry_holds_with_no_stance_and_weights_loaded_feet():
    odom = FloorOdometry()
    odom.update(((0.0, 0.1, 0.0), (0.0, -0.1, 0.0)), (False, False))
    odom.update(((0.5, 0.1, 0.0), (0.5, -0.1, 0.0)), (False, False))
    assert odom.pose == (0.0, 0.0, 0.0)
    odom.update(((0.0, 0.1, 0.0), (0.0, -0.1, 0.0)), (True, True), (300.0, 100.0))
    odom.update(((-0.04, 0.1, 0.0), (0.0, -0.1, 0.0)), (True, True), (300.0, 100.0))
    assert odom.pose[0] == pytest.approx(0.75 * 0.04)


def test_turning_in_place_turns_the_odometry():
    odom = FloorOdometry()
    for k in range(11):
        yaw = -0.05 * k  # the stance foot turns clockwise under the saddle
        odom.update(((0.0, 0.0, yaw), (0.0, -0.3, 0.0)), (True, False))
    assert odom.pose[2] == pytest.approx(0.5)


def test_an_older_floor_sample_is_rejected_and_changes_nothing():
    heights = FloorHeights(VirtualFloorConfig())
    heights.update(FloorHeightsSample(10, 0.05, 0.0, True, False))
    heights.update(FloorHeightsSample(10, 0.06, 0.0, True, False))  # the same stamp again: taken
    with pytest.raises(InputRejected, match="older than the last sample"):
        heights.update(FloorHeightsSample(9, 0.2, 0.1, True, True))
    np.testing.assert_array_equal(heights.targets_m, [0.06, 0.0])


def test_two_unloaded_stance_feet_count_alike():
    odom = FloorOdometry()
    feet = ((0.0, 0.1, 0.0), (0.0, -0.1, 0.0))
    odom.update(feet, (True, True), (0.0, 0.0))
    odom.update(((-0.04, 0.1, 0.0), (0.0, -0.1, 0.0)), (True, True), (0.0, 0.0))
    assert odom.pose[0] == pytest.approx(0.02) and math.isfinite(odom.pose[1])


def test_a_sideways_walk_counts_its_distance():
    odom = FloorOdometry()
    odom.reset((0.0, 0.5, 0.0))  # off the origin: the distance is from where it starts
    for k in range(51):  # the stance foot slides 0.1 m to the right: the operator steps left
        odom.update(((0.0, 0.1 - 0.002 * k, 0.0), (0.0, -0.3, 0.0)), (True, False))
    assert odom.pose[1] == pytest.approx(0.6)
    assert odom.walked_distance_m == pytest.approx(0.1)
