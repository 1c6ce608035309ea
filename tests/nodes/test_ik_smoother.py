"""ik_smoother node: targets in, finite in-limit commands out, bad input held, lockstep order."""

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
from tablis_teleop.nodes.lockstep import LOCKSTEP_QOS


@pytest.fixture
def chain(ros):
    node = ros.add(IkSmootherNode)
    pub = ros.publisher(WholeBodyTargets, TARGETS_TOPIC, STREAM_QOS)
    commands = ros.collect(WholeBodyCommand, COMMAND_TOPIC, STREAM_QOS)
    states = ros.collect(IkState, STATE_TOPIC, STREAM_QOS)
    ros.spin_for(0.3)
    return node, pub, commands, states


def _lockstep_chain(ros, prefix=""):
    """An ik_smoother on sim time (reliable streams); ``prefix`` remaps its topics under it."""
    from rclpy.parameter import Parameter

    cli_args = None
    if prefix:
        cli_args = ["--ros-args", "-r", f"__node:=ik_smoother_{prefix.strip('/')}"]
        cli_args += [
            arg
            for topic in (TARGETS_TOPIC, COMMAND_TOPIC, STATE_TOPIC)
            for arg in ("-r", f"{topic}:={prefix}{topic}")
        ]
    node = ros.add(
        IkSmootherNode,
        parameter_overrides=[Parameter("use_sim_time", value=True)],
        cli_args=cli_args,
    )
    pub = ros.publisher(WholeBodyTargets, prefix + TARGETS_TOPIC, LOCKSTEP_QOS)
    commands = ros.collect(WholeBodyCommand, prefix + COMMAND_TOPIC, LOCKSTEP_QOS)
    states = ros.collect(IkState, prefix + STATE_TOPIC, LOCKSTEP_QOS)
    assert ros.spin_until(lambda: pub.get_subscription_count() >= 1, timeout_s=5.0)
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


def _hand_pair_of_command(cmd: ct.WholeBodyCommand) -> tuple[np.ndarray, np.ndarray]:
    """World poses (4x4) of the commanded hands, by forward kinematics of the command."""
    import pinocchio as pin

    from tablis_teleop.core.kinematics.dual_arm import transform

    q = np.concatenate([cmd.base_pose.position_m, cmd.base_pose.quaternion_xyzw, cmd.positions_rad])
    data = ROBOT.model.createData()
    pin.framesForwardKinematics(ROBOT.model, data, q)
    poses = []
    for key in ("left_hand", "right_hand"):
        placement = data.oMf[ROBOT.frame_ids[key]]
        poses.append(transform(placement.translation, placement.rotation))
    return poses[0], poses[1]


def _relative_pose_change(cmd, frozen) -> tuple[float, float]:
    import pinocchio as pin

    from tablis_teleop.core.kinematics.dual_arm import inverse, relative_pose

    error = inverse(frozen) @ relative_pose(*_hand_pair_of_command(cmd))
    return float(np.linalg.norm(error[:3, 3])), float(np.linalg.norm(pin.log3(error[:3, :3])))


def _independent_hand_motion(i: int) -> ct.WholeBodyTargets:
    """The operator's hands move apart and back independently (4 cm, different directions)."""
    data = _initial_targets(10**9 + i * 2_000_000, i)
    s = 0.04 * np.sin(np.pi * i / 200.0)
    left = ct.Pose.of(
        data.left_hand.position_m + np.array([0.5 * s, s, 0.0]), data.left_hand.quaternion_xyzw
    )
    right = ct.Pose.of(data.right_hand.position_m + np.array([-s, 0.0, 0.5 * s]),
                       data.right_hand.quaternion_xyzw)  # fmt: skip
    return ct.WholeBodyTargets(**{**data.__dict__, "left_hand": left, "right_hand": right})


def _largest_relative_change(ros, pub, commands) -> tuple[float, float]:
    frozen = None
    worst_m = worst_rad = 0.0
    for i in range(200):
        cmd = _send(ros, pub, commands, _independent_hand_motion(i), len(commands))
        if frozen is None:
            from tablis_teleop.core.kinematics.dual_arm import relative_pose

            frozen = relative_pose(*_hand_pair_of_command(cmd))
        change_m, change_rad = _relative_pose_change(cmd, frozen)
        worst_m, worst_rad = max(worst_m, change_m), max(worst_rad, change_rad)
    return worst_m, worst_rad


def _mode(dual_arm: bool) -> ct.TeleopMode:
    return ct.TeleopMode(stamp_ns=10**9, state=ct.TeleopState.SYNC, dual_arm=dual_arm,
                         unknown_terrain=False)  # fmt: skip


def test_dual_arm_mode_keeps_the_commanded_hands_rigid(ros, chain):
    from tablis_interfaces.msg import TeleopMode

    from tablis_teleop.nodes.teleop_mode import MODE_QOS, MODE_TOPIC

    node, pub, commands, _states = chain
    mode_pub = ros.publisher(TeleopMode, MODE_TOPIC, MODE_QOS)
    mode_pub.publish(to_msg(_mode(True)))
    assert ros.spin_until(lambda: node.dual_arm_on, timeout_s=5.0)
    coupled_m, coupled_rad = _largest_relative_change(ros, pub, commands)
    assert coupled_m < 3e-3 and coupled_rad < np.radians(1.0)
    print(f"dual-arm on: relative pose change {1e3 * coupled_m:.2f} mm, "
          f"{np.degrees(coupled_rad):.2f} deg")  # fmt: skip


def test_without_dual_arm_mode_the_hands_follow_independently(ros, chain):
    from tablis_interfaces.msg import TeleopMode

    from tablis_teleop.nodes.teleop_mode import MODE_QOS, MODE_TOPIC

    node, pub, commands, _states = chain
    mode_pub = ros.publisher(TeleopMode, MODE_TOPIC, MODE_QOS)
    mode_pub.publish(to_msg(_mode(True)))
    assert ros.spin_until(lambda: node.dual_arm_on, timeout_s=5.0)
    mode_pub.publish(to_msg(_mode(False)))  # off again before any motion: independent
    assert ros.spin_until(lambda: not node.dual_arm_on, timeout_s=5.0)
    free_m, _ = _largest_relative_change(ros, pub, commands)
    print(f"dual-arm off: relative pose change {1e3 * free_m:.2f} mm")
    assert free_m > 0.03  # the 4 cm apart-and-back motion reaches the command


def test_release_returns_smoothly_to_independent_hands(ros):
    from rclpy.parameter import Parameter
    from tablis_interfaces.msg import TeleopMode

    from tablis_teleop.core.kinematics.dual_arm import inverse, relative_pose, transform
    from tablis_teleop.nodes.teleop_mode import MODE_QOS, MODE_TOPIC

    node = ros.add(IkSmootherNode,
                   parameter_overrides=[Parameter("dual_arm_release_blend_s", value=0.1)])  # fmt: skip
    pub = ros.publisher(WholeBodyTargets, TARGETS_TOPIC, STREAM_QOS)
    commands = ros.collect(WholeBodyCommand, COMMAND_TOPIC, STREAM_QOS)
    mode_pub = ros.publisher(TeleopMode, MODE_TOPIC, MODE_QOS)
    ros.spin_for(0.3)
    mode_pub.publish(to_msg(_mode(True)))
    assert ros.spin_until(lambda: node.dual_arm_on, timeout_s=5.0)
    frozen = np.eye(4)
    for i in range(100):  # coupled while the operator's hands drift apart
        cmd = _send(ros, pub, commands, _independent_hand_motion(i), len(commands))
        if i == 0:
            frozen = relative_pose(*_hand_pair_of_command(cmd))
    mode_pub.publish(to_msg(_mode(False)))
    assert ros.spin_until(lambda: not node.dual_arm_on, timeout_s=5.0)
    previous = relative_pose(*_hand_pair_of_command(cmd))
    largest_step_m = 0.0
    for i in range(100, 300):
        data = _independent_hand_motion(i)
        cmd = _send(ros, pub, commands, data, len(commands))
        current = relative_pose(*_hand_pair_of_command(cmd))
        largest_step_m = max(
            largest_step_m, float(np.linalg.norm((inverse(previous) @ current)[:3, 3]))
        )
        previous = current
    operator = relative_pose(
        *(
            transform(p.position_m, _rotation(p.quaternion_xyzw))
            for p in (data.left_hand, data.right_hand)
        )
    )
    to_operator_m = float(np.linalg.norm((inverse(operator) @ current)[:3, 3]))
    to_frozen_m = float(np.linalg.norm((inverse(frozen) @ current)[:3, 3]))
    print(f"after release: {1e3 * to_operator_m:.1f} mm from the operator's pair, "
          f"{1e3 * to_frozen_m:.1f} mm from the frozen one; largest step {1e3 * largest_step_m:.2f} mm")  # fmt: skip
    assert to_operator_m < 5e-3 and to_frozen_m > 0.05
    assert largest_step_m < 3e-3  # blended: no jump at the release


def _rotation(quaternion_xyzw) -> np.ndarray:
    from tablis_teleop.core.kinematics.whole_body_ik import rotation_from_quaternion_xyzw

    return rotation_from_quaternion_xyzw(np.asarray(quaternion_xyzw))


def test_lockstep_answers_every_sample_once_in_stamp_order(ros):
    node, pub, commands, states = _lockstep_chain(ros)
    assert node.lockstep
    sent = [_initial_targets(10**9 + i * 2_000_000, i, (0.0, 0.002 * i, 0.0)) for i in range(10)]
    for data in sent:  # a burst: reliable streams keep every sample, in order
        pub.publish(to_msg(data))
    assert ros.spin_until(lambda: len(commands) == 10 and len(states) == 10, timeout_s=10.0)
    data = [from_msg(m) for m in commands]
    assert [d.stamp_ns for d in data] == [s.stamp_ns for s in sent]
    assert [d.seq for d in data] == list(range(1, 11))
    assert all(np.isfinite(d.positions_rad).all() for d in data)
    # The repeated last stamp (a producer asking again) gets the same command again.
    pub.publish(to_msg(sent[-1]))
    assert ros.spin_until(lambda: len(commands) == 11, timeout_s=10.0)
    assert commands[-1] == commands[-2]
    assert node.rejections.count == 0 and len(states) == 10


def test_lockstep_and_realtime_give_the_same_commands(ros, chain):
    _node, pub, commands, _states = chain
    _lock_node, lock_pub, lock_commands, _ = _lockstep_chain(ros, "/lockstep")
    for i in range(20):
        data = _initial_targets(10**9 + i * 2_000_000, i, (0.0, 0.002 * i, 0.0))
        ours = _send(ros, pub, commands, data, i)
        theirs = _send(ros, lock_pub, lock_commands, data, i)
        np.testing.assert_array_equal(ours.positions_rad, theirs.positions_rad)
        np.testing.assert_array_equal(ours.velocities_radps, theirs.velocities_radps)
        np.testing.assert_array_equal(ours.zmp_ref_m, theirs.zmp_ref_m)
        assert ours.stamp_ns == theirs.stamp_ns == data.stamp_ns
