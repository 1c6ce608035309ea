"""tablis_sim node: lockstep stepping on the command of the step, bounded timeout, bad commands."""

import math
import time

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
from tablis_teleop.conversions import from_msg, header, ns_from_time, time_from_ns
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
    start = time.monotonic()
    node = ros.add(TablisSimNode, parameter_overrides=[Parameter("mode", value="realtime")])
    # No commands: zero torque after command_hold_s (the motor-driver watchdog); the sim
    # steps on its own wall-clock timer (no lockstep partner needed), never ahead of the
    # wall clock. (How close to real time it keeps up is a load question, not asserted.)
    assert ros.spin_until(lambda: node.world.steps > 100, timeout_s=60.0)
    assert node.world.t_s <= time.monotonic() - start + 0.01
    assert np.all(node.world.applied_tau_nm == 0.0)


def test_lockstep_pacing_never_steps_beyond_the_slave_clock_plus_the_lead(ros):
    node = ros.add(TablisSimNode, parameter_overrides=[
        Parameter("intent", value="stand"), Parameter("step_timeout_s", value=0.05),
        Parameter("clock_topic", value="/master/clock"),
        Parameter("pace_clock_topic", value="/slave/clock"), Parameter("max_lead_s", value=0.005),
        Parameter("pace_timeout_s", value=1.5),
    ])  # fmt: skip
    cmd = ros.publisher(JointState, COMMAND_TOPIC, STREAM_QOS)
    slave = ros.publisher(Clock, "/slave/clock", STREAM_QOS)
    states = ros.collect(JointState, JOINT_STATE_TOPIC, STREAM_QOS)
    master_clock = ros.collect(Clock, "/master/clock", RELIABLE_QOS)
    assert ros.spin_until(lambda: slave.get_subscription_count() > 0, 3.0)
    tau = _gravity()

    def answer_steps(duration_s):
        """Act as the controller: answer every new step's state with a command."""
        answered = set()

        def step():
            if not states:
                return False
            stamp = ns_from_time(states[-1].header.stamp)
            if stamp not in answered:
                answered.add(stamp)
                cmd.publish(_command(stamp, tau))
            return False

        ros.spin_until(step, duration_s)

    # The slave clock has not been heard: the master publishes nothing and does not step.
    answer_steps(0.4)
    assert node.world.steps == 0 and node.step_timeouts == 0
    assert not states and not master_clock
    # The slave is at 10 ms: the master starts there, steps to 15 ms (lead 5 ms) and waits.
    slave.publish(Clock(clock=time_from_ns(10_000_000)))
    assert ros.spin_until(lambda: len(states) > 0, 3.0)
    assert ns_from_time(states[0].header.stamp) == 10_000_000
    answer_steps(0.6)
    assert node.world.steps == 5 and node.step_timeouts == 0 and node.pace_waits >= 1
    assert ns_from_time(master_clock[-1].clock) == 15_000_000
    # The slave moves on: so does the master, by the same amount.
    slave.publish(Clock(clock=time_from_ns(30_000_000)))
    answer_steps(0.6)
    assert node.world.steps == 25 and node.step_timeouts == 0
    assert ns_from_time(states[-1].header.stamp) == 35_000_000
    # The slave goes silent for longer than pace_timeout_s: the master runs on unpaced.
    answer_steps(2.5)
    assert node.pace_timeouts == 1 and node.world.steps > 40
    # The slave restarted at 0: pacing resumes relative to it, the master time never goes back.
    slave.publish(Clock(clock=time_from_ns(0)))
    assert ros.spin_until(lambda: not node._pace_suspended, 2.0)
    held_steps = node.world.steps
    answer_steps(0.5)
    assert held_steps <= node.world.steps <= held_steps + 6  # at most the lead (5 ms) + 1
    slave.publish(Clock(clock=time_from_ns(10_000_000)))
    answer_steps(0.5)
    assert node.world.steps >= held_steps + 10
    stamps = [ns_from_time(m.header.stamp) for m in states]
    assert np.all(np.diff(stamps) >= 0)


def test_intent_waits_intent_start_s_at_its_start_pose(ros):
    node = ros.add(TablisSimNode, parameter_overrides=[
        Parameter("intent", value="walk_forward"), Parameter("intent_start_s", value=1.0),
        Parameter("intent_repeat", value=True), Parameter("mode", value="realtime"),
    ])  # fmt: skip
    duration_s = node.operator.intent.duration_s
    assert node._intent_time(0.0) == 0.0 and node._intent_time(0.5) == 0.0
    assert node._intent_time(1.25) == pytest.approx(0.25)
    # After the intent's end it starts over (intent_repeat).
    assert node._intent_time(1.0 + duration_s + 0.1) == 0.0
    assert node._intent_time(1.0 + duration_s + 0.3) == pytest.approx(0.2)
