"""balance_assist node: stamp-matched assisted targets, held on bad input, safe stance on silence."""

import time

import numpy as np
import pytest
from rclpy.parameter import Parameter
from robot_targets import initial_targets
from tablis_interfaces.msg import BalanceState, FootState, WholeBodyTargets

from tablis_teleop.conversions import from_msg, to_msg
from tablis_teleop.core import types as ct
from tablis_teleop.nodes.balance_assist import (
    ASSISTED_TOPIC,
    OPERATOR_TOPIC,
    STATE_TOPIC,
    BalanceAssistNode,
)
from tablis_teleop.nodes.base import STREAM_QOS

TALOS_SOLE = [Parameter("balance.sole_x_min_m", value=-0.105),
              Parameter("balance.sole_x_max_m", value=0.105),
              Parameter("balance.sole_y_min_m", value=-0.065),
              Parameter("balance.sole_y_max_m", value=0.065)]  # fmt: skip


@pytest.fixture
def chain(ros):
    node = ros.add(BalanceAssistNode, parameter_overrides=TALOS_SOLE)
    pub = ros.publisher(WholeBodyTargets, OPERATOR_TOPIC, STREAM_QOS)
    out = ros.collect(WholeBodyTargets, ASSISTED_TOPIC, STREAM_QOS)
    states = ros.collect(BalanceState, STATE_TOPIC, STREAM_QOS)
    ros.spin_for(0.3)
    return node, pub, out, states


def _send(ros, pub, out, data):
    n = len(out)
    pub.publish(to_msg(data))
    assert ros.spin_until(lambda: len(out) > n, timeout_s=5.0)
    return from_msg(out[-1])


def test_standing_input_passes_through_stamp_matched(ros, chain):
    _node, pub, out, states = chain
    # Stamps follow the node clock (wall time here), as the tracker's do.
    for i in range(10):
        sample = initial_targets(time.time_ns(), i)
        result = _send(ros, pub, out, sample)
    assert result.stamp_ns == sample.stamp_ns
    assert result.trace[-1].stage == "balance_assist"
    target = initial_targets(0)
    assert np.allclose(result.left_foot.position_m, target.left_foot.position_m, atol=1e-6)
    assert np.allclose(result.com.position_m[:2], target.com.position_m[:2], atol=1e-3)
    assert ros.spin_until(lambda: len(states) >= 10, timeout_s=5.0)
    state = from_msg(states[-1])
    assert len(state.support_region_m) >= 4
    assert state.dcm_margin_m > 0 and state.ccm_margin_m > 0


def test_com_jump_is_limited_inside_the_support_region(ros, chain):
    _node, pub, out, states = chain
    _send(ros, pub, out, initial_targets(time.time_ns(), 0))
    for i in range(1, 40):  # the operator throws the COM 0.5 m sideways
        result = _send(ros, pub, out, initial_targets(time.time_ns(), i, (0.0, 0.5, 0.0)))
    assert result.com.position_m[1] < 0.2  # far from the input
    assert ros.spin_until(lambda: len(states) >= 40, timeout_s=5.0)
    state = from_msg(states[-1])
    assert state.com_velocity_limited or state.dcm_margin_m >= 0.0
    assert state.dcm_margin_m >= 0.0 and state.ccm_margin_m >= 0.0


def test_nan_sample_is_rejected_and_the_last_output_held(ros, chain):
    node, pub, out, _states = chain
    good = _send(ros, pub, out, initial_targets(time.time_ns(), 0))
    bad = initial_targets(time.time_ns(), 1)
    bad = ct.WholeBodyTargets(**{**bad.__dict__, "com": ct.Pose.of([np.nan, 0.0, 0.9])})
    held = _send(ros, pub, out, bad)
    assert node.rejections.count == 1
    assert held.stamp_ns == bad.stamp_ns
    assert np.array_equal(held.com.position_m, good.com.position_m)


def test_silence_brings_both_feet_down(ros, chain):
    _node, pub, out, states = chain
    for i in range(5):
        _send(ros, pub, out, initial_targets(time.time_ns(), i))
    # No more input: the watchdog (wall clock here) runs the no-input cycle.
    assert ros.spin_until(lambda: len(out) > 50, timeout_s=10.0)
    state = states[-1]
    assert state.left_foot.state in (FootState.SUPPORT, FootState.LOCKED_FOR_LANDING)
    assert state.right_foot.state in (FootState.SUPPORT, FootState.LOCKED_FOR_LANDING)
    assert all(np.isfinite(from_msg(m).com.position_m).all() for m in out)


def test_ablation_mode_switches_live(ros, chain):
    node, _pub, _out, _states = chain
    assert node.set_parameters([Parameter("limit_mode", value="lpf_only")])[0].successful
    assert node.assist.limit_mode.value == "lpf_only"
    result = node.set_parameters([Parameter("limit_mode", value="magic")])[0]
    assert not result.successful and "not one of" in result.reason


def test_landing_speed_and_com_cutoff_are_live(ros, chain):
    node, _pub, _out, _states = chain
    changes = [Parameter("balance.max_landing_speed_mps", value=0.25),
               Parameter("balance.com_cutoff_hz", value=0.7)]  # fmt: skip
    assert all(r.successful for r in node.set_parameters(changes))
    assert node.assist.config.max_landing_speed_mps == 0.25
    assert node.assist.config.com_cutoff_hz == 0.7
    # The unknown-terrain switch uses its own pair (thesis 6.2: 0.1 m/s, 0.4 Hz).
    assert node.set_parameters([Parameter("unknown_terrain", value=True)])[0].successful
    assert node.assist.unknown_terrain_mode
    assert node.assist._max_landing_speed_mps() == 0.1
    result = node.set_parameters([Parameter("balance.com_cutoff_hz", value=-1.0)])[0]
    assert not result.successful and node.assist.config.com_cutoff_hz == 0.7


def test_measured_zmp_comes_from_the_stabilizer_state(ros, chain):
    node, _pub, _out, _states = chain
    from tablis_interfaces.msg import StabilizerState

    from tablis_teleop.nodes.balance_assist import STABILIZER_TOPIC

    pub = ros.publisher(StabilizerState, STABILIZER_TOPIC, STREAM_QOS)
    msg = StabilizerState()
    msg.zmp_measured.x, msg.zmp_measured.y, msg.zmp_measured_valid = 0.01, 0.05, True
    assert ros.spin_until(lambda: (pub.publish(msg), node._measured_zmp is not None)[1],
                          timeout_s=5.0)  # fmt: skip
    assert np.allclose(node._measured_zmp[:2], (0.01, 0.05))
    msg.zmp_measured_valid = False  # no loaded sole: no measured ZMP for the landing decision
    assert ros.spin_until(lambda: (pub.publish(msg), node._measured_zmp is None)[1], timeout_s=5.0)
