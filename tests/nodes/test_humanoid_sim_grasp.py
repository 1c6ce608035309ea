"""humanoid_sim grasp (``grasp_object`` / ``grasp_at_s``): the pallet's load reaches the hand wrenches."""

from __future__ import annotations

import numpy as np
import pytest
from rclpy.parameter import Parameter
from test_humanoid_sim import setup, step_lockstep, wait_for_start

from sim.nodes.humanoid_sim import HumanoidSimNode
from tablis_teleop.conversions import from_msg, ns_from_time
from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.kinematics.robot_model import load_robot

MS = 1_000_000
PALLET_WEIGHT_N = 7.0 * 9.81


@pytest.fixture(scope="module")
def robot():
    return load_robot("talos")


def test_the_grasped_pallet_weighs_on_both_hands_from_grasp_at_s(ros, robot):
    node, io = setup(ros, scene="table_carry", grasp_object="pallet", grasp_at_s=0.05)
    wait_for_start(ros, node, io)
    step_lockstep(ros, node, io, robot, 150)  # 0.3 s: grasp at 0.05 s, then 0.25 s of holding
    final = node.world.t_ns
    assert ros.spin_until(lambda: ns_from_time(io["sensors"][-1].header.stamp) == final, 5.0)
    assert ros.spin_until(lambda: ns_from_time(io["wrenches"][-1].header.stamp) == final, 5.0)
    before = [from_msg(m) for m in io["sensors"] if ns_from_time(m.header.stamp) < 40 * MS]
    after = [from_msg(m) for m in io["sensors"] if ns_from_time(m.header.stamp) >= 250 * MS]
    assert len(before) == 20 and len(after) == 26  # reliable: every sample of 0-38, 250-300 ms
    for s in before:  # free hands: nothing touches them
        assert not s.left_hand.in_contact and not s.right_hand.in_contact
    for s in after:  # each hand holds about half the pallet, pushed down
        loads = -np.array([s.left_hand.force_world_n[2], s.right_hand.force_world_n[2]])
        assert abs(loads.sum() - PALLET_WEIGHT_N) < 0.15 * PALLET_WEIGHT_N, loads
        assert np.all(loads > 0.3 * PALLET_WEIGHT_N), loads
        assert s.left_hand.in_contact and s.right_hand.in_contact
        # Local and world force are the same vector in two frames.
        assert np.isclose(np.linalg.norm(s.left_hand.force_local_n),
                          np.linalg.norm(s.left_hand.force_world_n))  # fmt: skip
    wrench = from_msg(io["wrenches"][-1])
    assert -wrench.left_hand.force_world_n[2] > 0.3 * PALLET_WEIGHT_N
    assert "grasped pallet" in node.status()


def test_an_unknown_grasp_object_fails_at_start(ros):
    with pytest.raises(ConfigError) as info:
        ros.add(HumanoidSimNode, parameter_overrides=[Parameter("grasp_object", value="sofa")])
    assert "grasp_object" in str(info.value) and "not an object" in str(info.value)
