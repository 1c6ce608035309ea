"""balance_assist node: stamp-matched assisted targets, held on bad input, safe stance on silence.

Realtime (wall stamps, best effort, the watchdog) and lockstep (``use_sim_time``:
the cycle of t waits for the sensors of t and the feedback of t - P).
"""

import dataclasses
import time

import numpy as np
import pytest
from rclpy.parameter import Parameter
from robot_targets import initial_targets
from tablis_interfaces.msg import (
    BalanceState,
    FootState,
    SlaveSensors,
    StabilizerState,
    WholeBodyCommand,
    WholeBodyTargets,
)

from tablis_teleop.conversions import from_msg, header, ns_from_time, point, to_msg
from tablis_teleop.core import types as ct
from tablis_teleop.core.kinematics.robot_names import DEFAULT_ROBOT
from tablis_teleop.core.lockstep import Waiting
from tablis_teleop.nodes.balance_assist import (
    ASSISTED_TOPIC,
    COMMAND_TOPIC,
    OPERATOR_TOPIC,
    SENSORS_TOPIC,
    STABILIZER_TOPIC,
    STATE_TOPIC,
    BalanceAssistNode,
    BalanceAssistNodeConfig,
)
from tablis_teleop.nodes.base import STREAM_QOS
from tablis_teleop.nodes.lockstep import LOCKSTEP_QOS
from tablis_teleop.orchestrator.params import robot_values

P = 2_000_000  # the control period at rate_hz 500
T0 = 10**9  # the first cycle (on the period grid)

# The robot's sole, as the orchestrator gives it (derived from config/robots/).
ROBOT_SOLE = [Parameter(k, value=v)
              for k, v in robot_values(DEFAULT_ROBOT, BalanceAssistNodeConfig).items()
              if k.startswith("balance.sole_")]  # fmt: skip


def _realtime_chain(ros, **params):
    overrides = [*ROBOT_SOLE, *(Parameter(k, value=v) for k, v in params.items())]
    node = ros.add(BalanceAssistNode, parameter_overrides=overrides)
    pub = ros.publisher(WholeBodyTargets, OPERATOR_TOPIC, STREAM_QOS)
    out = ros.collect(WholeBodyTargets, ASSISTED_TOPIC, STREAM_QOS)
    states = ros.collect(BalanceState, STATE_TOPIC, STREAM_QOS)
    ros.spin_for(0.3)
    return node, pub, out, states


@pytest.fixture
def chain(ros):
    """A realtime node whose watchdog stays out of the way (2 s of silence).

    On a loaded machine two wall-stamped samples can be more than the default
    watchdog (50 ms) apart; its no-input cycle would then make the next sample
    out of order. Only the silence test is about the watchdog.
    """
    return _realtime_chain(ros, watchdog_periods=1000.0)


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


def _lifting_right_foot(stamp_ns: int, seq: int, over_left: float) -> ct.WholeBodyTargets:
    """The operator over the left foot (COM shifted by ``over_left``), right foot 0.1 m up."""
    sample = initial_targets(stamp_ns, seq, (0.0, over_left, 0.0))
    foot = sample.right_foot
    return dataclasses.replace(
        sample,
        right_foot=ct.Pose.of(foot.position_m + np.array([0.0, 0.0, 0.1]), foot.quaternion_xyzw),
        right_foot_force_n=0.0,
        right_contact_intent=ct.ContactIntent.LIFTED,
        left_contact_intent=ct.ContactIntent.LANDED,
    )


def _feet(state: BalanceState) -> str:
    return ", ".join(
        f"{name} foot state {f.state} at {f.height_above_floor_m:.3f} m"
        for name, f in (("left", state.left_foot), ("right", state.right_foot))
    )


def test_silence_brings_both_feet_down(ros):
    # The watchdog stays out of the way while the samples come (see ``chain``) ...
    node, pub, out, states = _realtime_chain(ros, watchdog_periods=1000.0)
    # Samples at least 10 ms apart (the longest cycle the stage counts, so the COM moves in
    # few samples and every cycle is as long), never stamped behind the node clock.
    stamps = [time.time_ns()]

    def next_stamp() -> int:
        stamps.append(max(stamps[-1] + 10_000_000, time.time_ns()))
        return stamps[-1]

    target = initial_targets(0)
    over_left = target.left_foot.position_m[1] - target.com.position_m[1]
    # The COM over the left foot: with no ZMP feedback the assist takes its own LIPM ZMP of
    # the COM, which must be inside the left sole for the right foot to lift off.
    for i in range(150):
        _send(ros, pub, out, initial_targets(next_stamp(), i, (0.0, over_left, 0.0)))
    for i in range(150, 190):  # the operator lifts the right foot
        lifted = _send(ros, pub, out, _lifting_right_foot(next_stamp(), i, over_left))
    assert ros.spin_until(lambda: len(states) >= len(out), timeout_s=5.0)
    # The assist has the right foot in the air: out of support, lifted, left foot carrying.
    state = states[-1]
    assert state.right_foot.state == FootState.SWING, _feet(state)
    assert state.right_foot.height_above_floor_m > 0.05
    assert state.left_foot.state == FootState.SUPPORT
    assert lifted.right_contact_intent == ct.ContactIntent.LIFTED
    assert lifted.left_contact_intent == ct.ContactIntent.LANDED
    assert lifted.right_foot.position_m[2] > 0.05
    assert node.rejections.count == 0
    # ... and runs the no-input cycle at its default (25 periods) once the samples stop.
    assert node.set_parameters([Parameter("watchdog_periods", value=25.0)])[0].successful
    n_input = len(out)

    def both_down() -> bool:
        if len(states) <= n_input:
            return False
        s = states[-1]
        return all(
            foot.state == FootState.SUPPORT and foot.height_above_floor_m < 0.006
            for foot in (s.left_foot, s.right_foot)
        )

    assert ros.spin_until(both_down, timeout_s=60.0), _feet(states[-1])
    assert _stamps(states[n_input:])[0] > _stamps(out[:n_input])[-1]  # watchdog cycles
    landed = from_msg(out[-1])
    assert landed.stamp_ns > lifted.stamp_ns
    assert landed.right_contact_intent == landed.left_contact_intent == ct.ContactIntent.LANDED
    assert landed.right_foot.position_m[2] < 0.006  # within the contact height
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


# --- lockstep ---------------------------------------------------------------------
def _lockstep(ros, prefix="", **params):
    """A balance_assist on sim time and the probe's ends of its five topics.

    ``prefix`` remaps every topic under it (a second node in the same test).
    """
    overrides = [*ROBOT_SOLE, Parameter("use_sim_time", value=True)]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    inputs = {
        "targets": (WholeBodyTargets, OPERATOR_TOPIC),
        "sensors": (SlaveSensors, SENSORS_TOPIC),
        "command": (WholeBodyCommand, COMMAND_TOPIC),
        "stabilizer": (StabilizerState, STABILIZER_TOPIC),
    }
    topics = [topic for _, topic in inputs.values()] + [ASSISTED_TOPIC, STATE_TOPIC]
    cli_args = None
    if prefix:
        cli_args = ["--ros-args", "-r", f"__node:=balance_assist_{prefix.strip('/')}"]
        cli_args += [arg for topic in topics for arg in ("-r", f"{topic}:={prefix}{topic}")]
    node = ros.add(BalanceAssistNode, parameter_overrides=overrides, cli_args=cli_args)
    io = {
        name: ros.publisher(kind, prefix + topic, LOCKSTEP_QOS)
        for name, (kind, topic) in inputs.items()
    }
    io["out"] = ros.collect(WholeBodyTargets, prefix + ASSISTED_TOPIC, LOCKSTEP_QOS)
    io["state"] = ros.collect(BalanceState, prefix + STATE_TOPIC, LOCKSTEP_QOS)
    for name in inputs:
        assert ros.spin_until(lambda n=name: io[n].get_subscription_count() >= 1, 5.0), name
    ros.spin_for(0.3)
    return node, io


def _sensors(stamp_ns: int, left=True, right=True) -> SlaveSensors:
    msg = SlaveSensors(header=header(stamp_ns))
    msg.left_foot.in_contact, msg.right_foot.in_contact = left, right
    return msg


def _command(stamp_ns: int, zmp_ref_xy) -> WholeBodyCommand:
    return WholeBodyCommand(header=header(stamp_ns), zmp_ref=point((*zmp_ref_xy, 0.0)))


def _stabilizer(stamp_ns: int, zmp_measured_xy) -> StabilizerState:
    valid = zmp_measured_xy is not None
    zmp = point((*zmp_measured_xy, 0.0)) if valid else point((0.0, 0.0, 0.0))
    return StabilizerState(header=header(stamp_ns), zmp_measured=zmp, zmp_measured_valid=valid)


def _stamps(messages) -> list[int]:
    return [ns_from_time(m.header.stamp) for m in messages]


def test_lockstep_cycle_waits_for_the_sensors_of_t_and_the_feedback_of_t_minus_p(ros):
    node, io = _lockstep(ros)
    assert node.lockstep
    io["targets"].publish(to_msg(initial_targets(T0, 0)))
    assert ros.spin_until(lambda: node.inbox.waiting == Waiting("sensors", T0), 5.0)
    io["sensors"].publish(_sensors(T0))
    # The first cycle has no previous one: no feedback to wait for.
    assert ros.spin_until(lambda: len(io["out"]) == 1, timeout_s=10.0)
    io["targets"].publish(to_msg(initial_targets(T0 + P, 1)))
    io["sensors"].publish(_sensors(T0 + P))
    assert ros.spin_until(lambda: node.inbox.waiting == Waiting("command", T0), 5.0)
    io["command"].publish(_command(T0, (0.02, 0.01)))
    assert ros.spin_until(lambda: node.inbox.waiting == Waiting("stabilizer", T0), 5.0)
    ros.spin_for(0.3)
    assert len(io["out"]) == 1  # no cycle of T0 + P without the stabilizer state of T0
    io["stabilizer"].publish(_stabilizer(T0, (0.01, 0.05)))
    assert ros.spin_until(lambda: len(io["out"]) == 2 and len(io["state"]) == 2, 10.0)
    assert _stamps(io["out"]) == _stamps(io["state"]) == [T0, T0 + P]
    # The cycle of T0 + P used the feedback of T0: the IK's ZMP reference and the
    # stabilizer's measured ZMP (the sole wrenches at the commanded soles).
    state = io["state"][-1]
    assert (state.zmp_ref.x, state.zmp_ref.y) == (0.02, 0.01)
    assert state.zmp_measured_valid
    assert (state.zmp_measured.x, state.zmp_measured.y) == (0.01, 0.05)
    # No loaded sole at T0 + P: no measured ZMP for the landing decision of T0 + 2P.
    io["targets"].publish(to_msg(initial_targets(T0 + 2 * P, 2)))
    io["sensors"].publish(_sensors(T0 + 2 * P))
    io["command"].publish(_command(T0 + P, (0.03, 0.0)))
    io["stabilizer"].publish(_stabilizer(T0 + P, None))
    assert ros.spin_until(lambda: len(io["state"]) == 3, timeout_s=10.0)
    assert not io["state"][-1].zmp_measured_valid
    assert (io["state"][-1].zmp_ref.x, io["state"][-1].zmp_ref.y) == (0.03, 0.0)
    assert node.rejections.count == 0


def test_lockstep_with_floor_heights_the_cycle_waits_for_the_floors_of_t(ros):
    from tablis_interfaces.msg import FloorHeights

    from tablis_teleop.nodes.balance_assist import FLOOR_TOPIC

    node, io = _lockstep(ros, use_floor_heights=True)
    floors = ros.publisher(FloorHeights, FLOOR_TOPIC, LOCKSTEP_QOS)
    assert ros.spin_until(lambda: floors.get_subscription_count() >= 1, 5.0)
    io["targets"].publish(to_msg(initial_targets(T0, 0)))
    io["sensors"].publish(_sensors(T0))
    assert ros.spin_until(lambda: node.inbox.waiting == Waiting("floors", T0), 5.0)
    ros.spin_for(0.3)
    assert not io["out"]
    msg = FloorHeights(header=header(T0), left_floor_height_m=0.05, right_floor_height_m=0.0)
    floors.publish(msg)
    assert ros.spin_until(lambda: len(io["state"]) == 1, timeout_s=10.0)
    state = io["state"][0]
    assert (state.left_foot.floor_height_m, state.right_foot.floor_height_m) == (0.05, 0.0)


@pytest.mark.timeout(60)
def test_lockstep_feedback_that_never_comes_stops_the_run(ros):
    _node, io = _lockstep(ros, **{"lockstep.deadlock_guard_s": 1.0})
    io["targets"].publish(to_msg(initial_targets(T0, 0)))
    io["sensors"].publish(_sensors(T0))
    assert ros.spin_until(lambda: len(io["out"]) == 1, timeout_s=10.0)
    io["targets"].publish(to_msg(initial_targets(T0 + P, 1)))
    io["sensors"].publish(_sensors(T0 + P))
    io["command"].publish(_command(T0, (0.0, 0.0)))
    stall = ros.spin_until_stall(timeout_s=15.0)
    assert stall.stage == "balance_assist" and stall.topic == STABILIZER_TOPIC
    assert stall.stamp_ns == T0 and stall.waited_s > 1.0
    assert f"{STABILIZER_TOPIC} stamped 1.000 s" in str(stall)
    # Lockstep has no watchdog: nothing was published while it waited.
    assert _stamps(io["out"]) == [T0]


def _inputs(k: int) -> dict:
    """The inputs of cycle k: targets and sensors of t, feedback of t - P (varied per stamp)."""
    t = T0 + k * P
    return {
        "targets": to_msg(initial_targets(t, k, (0.0, 0.01 * k, 0.0))),
        "sensors": _sensors(t),
        "command": _command(t - P, (0.002 * k, 0.001 * k)),
        "stabilizer": _stabilizer(t - P, (0.001 * k, -0.002 * k) if k % 3 else None),
    }


def _run_in_order(ros, prefix: str, order: str, cycles: int = 8):
    node, io = _lockstep(ros, prefix)
    if order == "per_cycle":
        for k in range(cycles):
            for name, msg in _inputs(k).items():
                if k > 0 or name in ("targets", "sensors"):  # no feedback before the first
                    io[name].publish(msg)
            assert ros.spin_until(lambda n=k: len(io["out"]) > n, timeout_s=10.0)
    else:  # every stream at once, one after the other, the targets first
        # What the node waits for after each stream, and the cycles run by then.
        expected = {
            "targets": (Waiting("sensors", T0), 0),
            "sensors": (Waiting("command", T0), 1),
            "stabilizer": (Waiting("command", T0), 1),
        }
        for name in ("targets", "sensors", "stabilizer", "command"):
            for k in range(cycles):
                if k > 0 or name in ("targets", "sensors"):
                    io[name].publish(_inputs(k)[name])
            if name in expected:
                waiting, ran = expected[name]
                assert ros.spin_until(
                    lambda w=waiting, r=ran: node.inbox.waiting == w and len(io["out"]) == r,
                    timeout_s=10.0,
                ), name
    assert ros.spin_until(lambda: len(io["out"]) == cycles and len(io["state"]) == cycles, 10.0)
    assert _stamps(io["out"]) == [T0 + k * P for k in range(cycles)]
    for msg in [*io["out"], *io["state"]]:
        msg.trace = []  # wall times differ between the runs
    return io["out"], io["state"]


def test_lockstep_arrival_order_of_the_inputs_does_not_change_the_outputs(ros):
    out_a, state_a = _run_in_order(ros, "/a", "per_cycle")
    out_b, state_b = _run_in_order(ros, "/b", "stream_by_stream")
    assert out_a == out_b
    assert state_a == state_b
    # The feedback differs per stamp, so a cycle paired with another stamp's would show.
    assert len({(s.zmp_ref.x, s.zmp_measured_valid) for s in state_a}) > 2
