"""tablis_sim node: exact lockstep, deadlock guard, bad commands, pacing, realtime.

Lockstep: a step needs the torque command of its time and the MasterState of its grid.
"""

import math
import time

import numpy as np
import pytest
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from tablis_interfaces.msg import MasterState, VirtualOperatorState

from sim.tablis.model import load_tablis
from sim.tablis.nodes.tablis_sim import (
    CLOCK_TOPIC,
    COMMAND_TOPIC,
    JOINT_STATE_TOPIC,
    MASTER_STATE_TOPIC,
    OPERATOR_TOPIC,
    TablisSimNode,
)
from tablis_teleop.conversions import from_msg, header, ns_from_time, time_from_ns
from tablis_teleop.core.lockstep import Waiting
from tablis_teleop.nodes.base import STREAM_QOS
from tablis_teleop.nodes.lockstep import LOCKSTEP_QOS

TABLIS = load_tablis()
NAMES = list(TABLIS.joint_names)
MS = 1_000_000
STATE_PERIOD_NS = 2 * MS  # master_state_period_s default: the controller's MasterState grid


def _setup(ros, **params):
    values = {"operator_every": 1, "intent": "stand", **params}
    node = ros.add(TablisSimNode,
                   parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])  # fmt: skip
    io = {
        "cmd": ros.publisher(JointState, COMMAND_TOPIC, LOCKSTEP_QOS),
        "master": ros.publisher(MasterState, MASTER_STATE_TOPIC, LOCKSTEP_QOS),
        "states": ros.collect(JointState, JOINT_STATE_TOPIC, LOCKSTEP_QOS),
        "clock": ros.collect(Clock, CLOCK_TOPIC, LOCKSTEP_QOS),
        "operator": ros.collect(VirtualOperatorState, OPERATOR_TOPIC, STREAM_QOS),
    }
    assert ros.spin_until(lambda: io["cmd"].get_subscription_count() >= 1, 5.0)
    assert ros.spin_until(lambda: io["master"].get_subscription_count() >= 1, 5.0)
    # Transient local: the probe gets the t = 0 sample though it joined after it was sent.
    assert ros.spin_until(lambda: io["states"] and io["clock"], 5.0)
    return node, io


@pytest.fixture
def sim(ros):
    return _setup(ros)


def _command(stamp_ns, tau):
    msg = JointState(header=header(stamp_ns), name=NAMES)
    msg.effort = [float(x) for x in tau]
    return msg


def _master_state(stamp_ns, left_m=0.0, right_m=0.0):
    msg = MasterState(left_floor_height_m=left_m, right_floor_height_m=right_m)
    msg.header = header(stamp_ns)
    return msg


def _gravity():
    import pinocchio as pin

    m = TABLIS.master
    return 0.9 * pin.computeGeneralizedGravity(m.model, m.model.createData(), m.q_home_rad)


def _stamps(messages):
    return [ns_from_time(m.header.stamp) for m in messages]


def _step(ros, node, io, tau, master_state=True):
    """Answer the current step as the controller does: its command (and MasterState on the grid)."""
    steps, stamp = node.world.steps, node.world.steps * MS
    if master_state and stamp % STATE_PERIOD_NS == 0:
        io["master"].publish(_master_state(stamp))
    io["cmd"].publish(_command(stamp, tau))
    assert ros.spin_until(lambda: node.world.steps == steps + 1, 10.0)


def test_lockstep_steps_on_the_command_and_the_master_state_of_the_step(ros, sim):
    node, io = sim
    ros.spin_for(0.3)
    assert node.world.steps == 0  # no command yet: time stands still at t = 0
    assert _stamps(io["states"]) == [0]  # once: the reliable stream is not re-offered
    assert [ns_from_time(c.clock) for c in io["clock"]] == [0]
    tau = _gravity()
    # The command of t = 0 alone is not enough: the step also needs the MasterState of 0.
    io["cmd"].publish(_command(0, tau))
    assert ros.spin_until(lambda: node.pump.inbox.waiting == Waiting("master_state", 0), 5.0)
    ros.spin_for(0.3)
    assert node.world.steps == 0
    io["master"].publish(_master_state(0))
    assert ros.spin_until(lambda: node.world.steps == 1, 10.0)
    # The odd steps are covered by the MasterState of the even one before them (its grid).
    for k in range(1, 20):
        _step(ros, node, io, tau)
        assert ros.spin_until(lambda k=k: _stamps(io["states"])[-1] == (k + 1) * MS, 5.0)
    # Reliable: every step's joint state and clock once, in order.
    assert _stamps(io["states"]) == [k * MS for k in range(21)]
    assert ros.spin_until(lambda: ns_from_time(io["clock"][-1].clock) == 20 * MS, 5.0)
    assert [ns_from_time(c.clock) for c in io["clock"]] == [k * MS for k in range(21)]
    assert node._commands_seen == 20 and node.rejections.count == 0
    io["cmd"].publish(_command(5 * MS, tau))  # a late command of an old step steps nothing
    ros.spin_for(0.3)
    assert node.world.steps == 20
    last = io["states"][-1]
    assert len(last.position) == 27 and np.all(np.isfinite(last.velocity))
    assert ros.spin_until(lambda: len(io["operator"]) > 5, 5.0)
    op = from_msg(io["operator"][-1])
    assert op.intent == "stand" and op.felt_wrench.shape == (4, 6)


def test_the_floor_of_a_step_is_that_of_its_master_state_not_the_newest(ros, sim):
    node, io = sim
    tau = _gravity()
    # The controller ran ahead: the MasterStates of 0 and 2 ms are both here at once.
    io["master"].publish(_master_state(0, 0.0, 0.0))
    io["master"].publish(_master_state(2 * MS, 0.07, 0.0))
    io["master"].publish(_master_state(4 * MS, math.nan, 0.02))
    for _ in range(2):  # the steps from 0 and 1 ms: the floor of the state of 0
        _step(ros, node, io, tau, master_state=False)
        np.testing.assert_array_equal(node._floor_m, [0.0, 0.0])
    for _ in range(2):  # from 2 and 3 ms: the state of 2 ms
        _step(ros, node, io, tau, master_state=False)
        np.testing.assert_array_equal(node._floor_m, [0.07, 0.0])
    assert node.floor_rejections.count == 0
    for _ in range(2):  # from 4 and 5 ms: a non-finite height is ignored, counted once
        _step(ros, node, io, tau, master_state=False)
        np.testing.assert_array_equal(node._floor_m, [0.07, 0.02])
    assert node.floor_rejections.count == 1
    assert node.floor_rejections.by_field == {"floor_height_m": 1}


def test_start_up_is_not_guarded(ros):
    node, io = _setup(ros, **{"lockstep.deadlock_guard_s": 1.0})
    # Before the first command the sim waits at t = 0 as long as it takes (the chain
    # coming up is the orchestrator's readiness timeout), and does not re-offer t = 0.
    ros.spin_for(2.5)
    assert node.world.steps == 0 and _stamps(io["states"]) == [0]
    _step(ros, node, io, _gravity())


@pytest.mark.timeout(60)
def test_without_the_command_of_the_step_the_sim_does_not_step_and_stalls(ros):
    node, io = _setup(ros, **{"lockstep.deadlock_guard_s": 1.0})
    tau = _gravity()
    _step(ros, node, io, tau)
    _step(ros, node, io, tau)
    io["master"].publish(_master_state(2 * MS))  # only the command of 2 ms is missing
    stall = ros.spin_until_stall(timeout_s=15.0)
    assert stall.stage == "tablis_sim" and stall.topic == COMMAND_TOPIC
    assert stall.stamp_ns == 2 * MS and stall.waited_s > 1.0
    assert f"{COMMAND_TOPIC} stamped 0.002 s" in str(stall)
    assert node.world.steps == 2 and max(_stamps(io["states"])) == 2 * MS  # never stepped on


@pytest.mark.timeout(60)
def test_without_the_master_state_of_the_step_the_sim_does_not_step_and_stalls(ros):
    node, io = _setup(ros, **{"lockstep.deadlock_guard_s": 1.0})
    tau = _gravity()
    _step(ros, node, io, tau)
    _step(ros, node, io, tau)
    ros.spin_for(0.6)  # the command comes late, then its MasterState does not come
    io["cmd"].publish(_command(2 * MS, tau))
    assert ros.spin_until(lambda: node.pump.inbox.waiting == Waiting("master_state", 2 * MS), 5.0)
    stall = ros.spin_until_stall(timeout_s=15.0)
    assert stall.stage == "tablis_sim" and stall.topic == MASTER_STATE_TOPIC
    assert stall.stamp_ns == 2 * MS and stall.waited_s > 1.0
    assert node.world.steps == 2


def test_bad_commands_are_rejected(ros, sim):
    node, io = sim
    tau = _gravity()
    tau[2] = math.nan
    io["master"].publish(_master_state(0))
    io["cmd"].publish(_command(0, tau))
    assert ros.spin_until(lambda: node.rejections.count == 1, 5.0)
    # The bad answer to step 0 still advances the step (the command of the step came),
    # with the held command - zero torque here - never with the bad values.
    assert ros.spin_until(lambda: node.world.steps == 1, 5.0)
    assert np.all(node.world.applied_tau_nm == 0.0)
    short = JointState(header=header(1 * MS), name=NAMES[:3], effort=[0.0, 0.0, 0.0])
    io["cmd"].publish(short)
    assert ros.spin_until(lambda: node.world.steps == 2, 5.0)
    assert node.rejections.count == 2
    assert node.rejections.by_field == {"effort": 1, "name": 1}
    assert np.all(node._held == 0.0) and node._commands_seen == 0


def test_the_wall_time_fallbacks_are_gone(ros):
    node = ros.add(TablisSimNode)
    for name in ("step_timeout_s", "first_command_timeout_s"):
        assert not node.has_parameter(name), name
    assert node.get_parameter("lockstep.deadlock_guard_s").value == 60.0
    assert node.get_parameter("master_state_period_s").value == 0.002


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
    # Per-host runs (wall-time link): paced on the slave's clock; the MasterState is the
    # newest (master_state_period_s 0), so the command of the step is all it waits for.
    node = ros.add(TablisSimNode, parameter_overrides=[
        Parameter("intent", value="stand"), Parameter("master_state_period_s", value=0.0),
        Parameter("clock_topic", value="/master/clock"),
        Parameter("pace_clock_topic", value="/slave/clock"), Parameter("max_lead_s", value=0.005),
        Parameter("pace_timeout_s", value=1.5),
    ])  # fmt: skip
    cmd = ros.publisher(JointState, COMMAND_TOPIC, LOCKSTEP_QOS)
    slave = ros.publisher(Clock, "/slave/clock", STREAM_QOS)
    states = ros.collect(JointState, JOINT_STATE_TOPIC, LOCKSTEP_QOS)
    master_clock = ros.collect(Clock, "/master/clock", LOCKSTEP_QOS)
    assert ros.spin_until(lambda: slave.get_subscription_count() > 0, 3.0)
    assert ros.spin_until(lambda: cmd.get_subscription_count() > 0, 3.0)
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

    def every_step_on_its_command():
        return node._commands_seen == node.world.steps

    # The slave clock has not been heard: the master publishes nothing and does not step.
    answer_steps(0.4)
    assert node.world.steps == 0
    assert not states and not master_clock
    # The slave is at 10 ms: the master starts there, steps to 15 ms (lead 5 ms) and waits.
    slave.publish(Clock(clock=time_from_ns(10_000_000)))
    assert ros.spin_until(lambda: len(states) > 0, 3.0)
    assert ns_from_time(states[0].header.stamp) == 10_000_000
    answer_steps(0.6)
    assert node.world.steps == 5 and every_step_on_its_command() and node.pace_waits >= 1
    assert ns_from_time(master_clock[-1].clock) == 15_000_000
    # The slave moves on: so does the master, by the same amount.
    slave.publish(Clock(clock=time_from_ns(30_000_000)))
    answer_steps(0.6)
    assert node.world.steps == 25 and every_step_on_its_command()
    assert ns_from_time(states[-1].header.stamp) == 35_000_000
    # The slave goes silent for longer than pace_timeout_s: the master runs on unpaced.
    answer_steps(2.5)
    assert node.pace_timeouts == 1 and node.world.steps > 40 and every_step_on_its_command()
    # The slave restarted at 0: pacing resumes relative to it, the master time never goes back.
    slave.publish(Clock(clock=time_from_ns(0)))
    assert ros.spin_until(lambda: not node._pace_suspended, 2.0)
    held_steps = node.world.steps
    answer_steps(0.5)
    assert held_steps <= node.world.steps <= held_steps + 6  # at most the lead (5 ms) + 1
    slave.publish(Clock(clock=time_from_ns(10_000_000)))
    answer_steps(0.5)
    assert node.world.steps >= held_steps + 10
    stamps = _stamps(states)
    assert np.all(np.diff(stamps) > 0)  # reliable: each step's state once, in order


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
