"""ik_smoother node: targets in, finite in-limit commands out, bad input held."""

from pathlib import Path

import numpy as np
import pytest
from robot_targets import ROBOT
from robot_targets import initial_targets as _initial_targets
from tablis_interfaces.msg import IkState, WholeBodyCommand, WholeBodyTargets

from tablis_teleop.conversions import from_msg, to_msg
from tablis_teleop.core import types as ct
from tablis_teleop.nodes.base import STREAM_QOS
from tablis_teleop.nodes.ik_smoother import (
    COMMAND_TOPIC,
    STATE_TOPIC,
    TARGETS_TOPIC,
    IkSmootherNode,
)


@pytest.fixture
def chain(ros):
    node = ros.add(IkSmootherNode)
    pub = ros.publisher(WholeBodyTargets, TARGETS_TOPIC, STREAM_QOS)
    commands = ros.collect(WholeBodyCommand, COMMAND_TOPIC, STREAM_QOS)
    states = ros.collect(IkState, STATE_TOPIC, STREAM_QOS)
    ros.spin_for(0.3)
    return node, pub, commands, states


def _send(ros, pub, commands, data, count_before):
    pub.publish(to_msg(data))
    assert ros.spin_until(lambda: len(commands) > count_before, timeout_s=5.0)
    return from_msg(commands[-1])


def test_initial_targets_keep_the_initial_posture(ros, chain):
    _node, pub, commands, states = chain
    cmd = None
    for i in range(5):
        cmd = _send(ros, pub, commands, _initial_targets(1_000_000_000 + i * 2_000_000, i), i)
    assert cmd.joint_names == ROBOT.joint_names
    assert np.allclose(cmd.positions_rad, ROBOT.q_initial[7:], atol=1e-3)
    assert cmd.stamp_ns == 1_000_000_000 + 4 * 2_000_000  # lockstep: the input's stamp
    assert cmd.trace[-1].stage == "ik_smoother"
    assert ros.spin_until(lambda: len(states) >= 5, timeout_s=5.0)
    state = states[-1]
    assert "com" in state.constraint_names and state.iterations == 1
    assert max(state.position_residual_m) < 5e-3


def test_com_shift_moves_com_ref_and_stays_finite(ros, chain):
    _node, pub, commands, _states = chain
    for i in range(60):
        cmd = _send(
            ros, pub, commands, _initial_targets(10**9 + i * 2_000_000, i, (0.0, 0.04, 0.0)), i
        )
    assert np.isfinite(cmd.positions_rad).all() and np.isfinite(cmd.zmp_ref_m).all()
    assert cmd.com_ref_m[1] > 0.02  # the COM follows toward the target
    lo, hi = ROBOT.joint_lower_rad, ROBOT.joint_upper_rad
    assert np.all(cmd.positions_rad >= lo - 1e-9) and np.all(cmd.positions_rad <= hi + 1e-9)


def test_nan_and_stale_targets_hold_the_last_command(ros, chain):
    node, pub, commands, _states = chain
    good = _send(ros, pub, commands, _initial_targets(10**9, 0), 0)
    bad = _initial_targets(10**9 + 2_000_000, 1)
    bad = ct.WholeBodyTargets(**{**bad.__dict__, "left_hand": ct.Pose.of([np.nan, 0, 0])})
    held = _send(ros, pub, commands, bad, 1)
    assert node.rejections.count == 1
    assert np.array_equal(held.positions_rad, good.positions_rad)
    assert np.all(held.velocities_radps == 0.0)
    assert held.stamp_ns == bad.stamp_ns  # downstream lockstep still advances
    pub.publish(to_msg(_initial_targets(10**9, 2)))  # older stamp: rejected, not republished
    assert ros.spin_until(lambda: node.rejections.count == 2, timeout_s=5.0)


def test_far_targets_give_bounded_in_limit_commands(ros, chain):
    _node, pub, commands, _states = chain
    far = _initial_targets(10**9, 0)
    far = ct.WholeBodyTargets(**{**far.__dict__,
                                 "right_hand": ct.Pose.of([3.0, -2.0, 4.0]),
                                 "com": ct.Pose.of([1.5, 0.0, 0.2])})  # fmt: skip
    previous = ROBOT.q_initial[7:]
    for i in range(20):
        data = ct.WholeBodyTargets(**{**far.__dict__, "stamp_ns": 10**9 + i * 2_000_000})
        cmd = _send(ros, pub, commands, data, i)
        assert np.isfinite(cmd.positions_rad).all()
        assert np.max(np.abs(cmd.positions_rad - previous)) < 0.1  # bounded per 2 ms cycle
        previous = cmd.positions_rad
    assert np.all(cmd.positions_rad >= ROBOT.joint_lower_rad - 1e-9)
    assert np.all(cmd.positions_rad <= ROBOT.joint_upper_rad + 1e-9)


def test_bad_robot_yaml_is_a_config_error(ros, tmp_path):
    from rclpy.parameter import Parameter

    from tablis_teleop.core.errors import ConfigError

    bad = tmp_path / "bad_robot.yaml"
    bad.write_text(Path(ROBOT.source).read_text().replace("left_sole_link", "left_sole_lnk"))
    with pytest.raises(ConfigError) as err:
        ros.add(IkSmootherNode, parameter_overrides=[Parameter("robot", value=str(bad))])
    assert "bad_robot.yaml" in str(err.value) and "left_sole_lnk" in str(err.value)
