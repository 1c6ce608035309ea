"""tablis_sim node: lockstep stepping on the command of the step, bounded timeout, bad commands."""

import math

import numpy as np
import pytest
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from tablis_interfaces.msg import VirtualOperatorState

from sim.tablis.model import load_tablis
from sim.tablis.nodes.tablis_sim import (
    CLOCK_TOPIC,
    COMMAND_TOPIC,
    JOINT_STATE_TOPIC,
    OPERATOR_TOPIC,
    TablisSimNode,
)
from tablis_teleop.conversions import from_msg, header, ns_from_time
from tablis_teleop.nodes.base import RELIABLE_QOS, STREAM_QOS

TABLIS = load_tablis()
NAMES = list(TABLIS.joint_names)


@pytest.fixture
def sim(ros):
    node = ros.add(TablisSimNode, parameter_overrides=[
        Parameter("step_timeout_s", value=0.2), Parameter("operator_every", value=1),
        Parameter("intent", value="stand"),
    ])  # fmt: skip
    cmd = ros.publisher(JointState, COMMAND_TOPIC, STREAM_QOS)
    states = ros.collect(JointState, JOINT_STATE_TOPIC, STREAM_QOS)
    clock = ros.collect(Clock, CLOCK_TOPIC, RELIABLE_QOS)
    operator = ros.collect(VirtualOperatorState, OPERATOR_TOPIC, STREAM_QOS)
    ros.spin_until(lambda: len(states) > 0, 3.0)
    return node, cmd, states, clock, operator


def _command(stamp_ns, tau):
    msg = JointState(header=header(stamp_ns), name=NAMES)
    msg.effort = [float(x) for x in tau]
    return msg


def _gravity():
    import pinocchio as pin

    m = TABLIS.master
    return 0.9 * pin.computeGeneralizedGravity(m.model, m.model.createData(), m.q_home_rad)


def test_lockstep_waits_for_the_command_of_the_step(ros, sim):
    node, cmd, states, clock, operator = sim
    ros.spin_for(0.3)
    assert node.world.steps == 0  # no command yet: time stands still at t = 0
    assert {ns_from_time(s.header.stamp) for s in states} == {0}
    assert clock and ns_from_time(clock[-1].clock) == 0
    tau = _gravity()
    for k in range(20):
        stamp = ns_from_time(states[-1].header.stamp)
        assert stamp == k * 1_000_000
        cmd.publish(_command(stamp, tau))
        assert ros.spin_until(lambda k=k: node.world.steps == k + 1, 3.0)
        assert ros.spin_until(
            lambda k=k: ns_from_time(states[-1].header.stamp) == (k + 1) * 10**6, 3.0
        )
    assert ros.spin_until(lambda: ns_from_time(clock[-1].clock) == 20 * 10**6, 2.0)
    cmd.publish(_command(5 * 10**6, tau))  # a late command of an old step steps nothing
    ros.spin_for(0.05)
    assert node.world.steps == 20
    assert len(states[-1].position) == 27 and np.all(np.isfinite(states[-1].velocity))
    assert ros.spin_until(lambda: len(operator) > 5, 2.0)
    op = from_msg(operator[-1])
    assert op.intent == "stand" and op.felt_wrench.shape == (4, 6)


def test_lockstep_steps_after_the_timeout_once_commands_flowed(ros, sim):
    node, cmd, _states, _, _ = sim
    cmd.publish(_command(0, _gravity()))
    assert ros.spin_until(lambda: node.world.steps == 1, 3.0)
    assert ros.spin_until(lambda: node.world.steps >= 3, 3.0)  # 0.2 s per missing command
    assert node.step_timeouts >= 2


def test_bad_commands_are_rejected(ros, sim):
    node, cmd, _states, _, _ = sim
    tau = _gravity()
    tau[2] = math.nan
    cmd.publish(_command(0, tau))
    assert ros.spin_until(lambda: node.rejections.count == 1, 3.0)
    short = JointState(header=header(0), name=NAMES[:3], effort=[0.0, 0.0, 0.0])
    cmd.publish(short)
    assert ros.spin_until(lambda: node.rejections.count == 2, 3.0)
    # The bad answer to step 0 still advances the step (lockstep never stalls), with
    # the held command - zero torque here - never with the bad values.
    assert node.world.steps == 1 and np.all(node.world.applied_tau_nm == 0.0)
    assert np.all(node._held == 0.0)


def test_realtime_mode_steps_with_wall_time(ros):
    node = ros.add(TablisSimNode, parameter_overrides=[Parameter("mode", value="realtime")])
    ros.spin_for(0.5)
    # No commands: zero torque after command_hold_s (the motor-driver watchdog); the sim
    # still runs at roughly real time, catching up a few steps per tick when late.
    assert node.world.steps > 100
    assert node.world.t_s <= 0.6
    assert np.all(node.world.applied_tau_nm == 0.0)
