"""teleop_mode node: the set_mode service, /teleop/mode, the carrying guard, balance_assist."""

from __future__ import annotations

import json
import time

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from tablis_interfaces.msg import SlaveSensors, TeleopMode
from tablis_interfaces.srv import SetTeleopMode

from tablis_teleop.conversions import time_from_ns
from tablis_teleop.core.modes import ModeRequest
from tablis_teleop.nodes.balance_assist import BalanceAssistNode
from tablis_teleop.nodes.base import STREAM_QOS
from tablis_teleop.nodes.teleop_mode import MODE_QOS, TeleopModeNode

R = ModeRequest


def setup(ros, **params):
    node = ros.add(TeleopModeNode,
                   parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])  # fmt: skip
    client = ros.probe.create_client(SetTeleopMode, "/teleop/set_mode")
    assert ros.spin_until(client.service_is_ready, timeout_s=5.0)
    modes = ros.collect(TeleopMode, "/teleop/mode", MODE_QOS)
    sensors = ros.publisher(SlaveSensors, "/slave/sensors", STREAM_QOS)
    return node, client, modes, sensors


def call(ros, client, mode, enable=False):
    future = client.call_async(SetTeleopMode.Request(mode=int(mode), enable=enable))
    assert ros.spin_until(future.done, timeout_s=5.0)
    return future.result()


def hands(ros, node, sensors, load_n, stamp_ns=None):
    """Publish one sensor sample (stamped now, as a realtime sim does) and wait for it."""
    msg = SlaveSensors()
    msg.header.stamp = time_from_ns(time.time_ns() if stamp_ns is None else stamp_ns)
    msg.left_hand.world.force.z = -load_n
    msg.right_hand.world.force.z = -load_n
    sensors.publish(msg)
    assert ros.spin_until(
        lambda: node.hand_loads() is not None and node.hand_loads()[0] == load_n, timeout_s=3.0
    )


def test_states_through_the_service_and_the_latched_mode_topic(ros):
    _, client, modes, _ = setup(ros, balance_node="")
    assert ros.spin_until(lambda: modes, timeout_s=3.0)  # transient local: the start mode
    assert modes[-1].state == TeleopMode.SYNC and modes[-1].reason == "start in SYNC"
    answer = call(ros, client, R.HOLD)
    assert (
        answer.accepted and answer.reason == "" and answer.active_mode == SetTeleopMode.Request.HOLD
    )
    answer = call(ros, client, R.ESTOP)
    assert answer.accepted and answer.active_mode == TeleopMode.ESTOP
    refused = call(ros, client, R.SYNC)
    assert not refused.accepted and "go through HOLD or IDLE" in refused.reason
    assert refused.active_mode == TeleopMode.ESTOP
    assert ros.spin_until(lambda: modes[-1].last_request_refused, timeout_s=3.0)
    last = modes[-1]
    assert last.state == TeleopMode.ESTOP and "ESTOP -> SYNC" in last.reason
    assert (last.accepted_changes, last.refused_requests) == (2, 1)
    unknown = call(ros, client, 42)
    assert not unknown.accepted and unknown.reason.startswith("unknown mode 42")
    # A subscriber that joins late still gets the current mode.
    late = ros.collect(TeleopMode, "/teleop/mode", MODE_QOS)
    assert ros.spin_until(lambda: late, timeout_s=3.0)
    assert late[-1].state == TeleopMode.ESTOP and late[-1].refused_requests == 2


def test_options_only_in_sync_and_published(ros):
    node, client, modes, sensors = setup(ros, balance_node="", initial_state="HOLD")
    refused = call(ros, client, R.DUAL_ARM, True)
    assert not refused.accepted and "only be switched on in SYNC (now HOLD)" in refused.reason
    assert call(ros, client, R.SYNC).accepted
    answer = call(ros, client, R.DUAL_ARM, True)
    assert answer.accepted and answer.dual_arm and not answer.unknown_terrain
    assert ros.spin_until(lambda: modes and modes[-1].dual_arm, timeout_s=3.0)
    assert modes[-1].reason == "DUAL_ARM on"
    hands(ros, node, sensors, 0.0)
    assert call(ros, client, R.DUAL_ARM, False).accepted


def test_dual_arm_cannot_be_released_while_carrying(ros):
    node, client, _, sensors = setup(ros, balance_node="", sensor_timeout_s=60.0)
    assert call(ros, client, R.DUAL_ARM, True).accepted
    refused = call(ros, client, R.DUAL_ARM, False)  # no sensor sample yet
    assert not refused.accepted and "hand loads unknown" in refused.reason
    hands(ros, node, sensors, 25.0)
    refused = call(ros, client, R.DUAL_ARM, False)
    assert not refused.accepted and refused.dual_arm
    assert "both hands carry a load (25.0 N, 25.0 N > 8 N)" in refused.reason
    assert not call(ros, client, R.IDLE).accepted
    assert call(ros, client, R.ESTOP).accepted  # never refused
    assert call(ros, client, R.HOLD).accepted
    hands(ros, node, sensors, 1.0)  # put down
    answer = call(ros, client, R.DUAL_ARM, False)
    assert answer.accepted and not answer.dual_arm


def test_old_hand_loads_are_unknown(ros):
    node, client, _, sensors = setup(ros, balance_node="", sensor_timeout_s=0.5)
    assert call(ros, client, R.DUAL_ARM, True).accepted
    old_ns = time.time_ns() - 2_000_000_000
    sensors.publish(SlaveSensors(header=SlaveSensors().header))  # stamp 0: far too old
    msg = SlaveSensors()
    msg.header.stamp = time_from_ns(old_ns)
    sensors.publish(msg)
    ros.spin_for(0.3)
    refused = call(ros, client, R.DUAL_ARM, False)
    assert not refused.accepted and "hand loads unknown" in refused.reason
    hands(ros, node, sensors, 1.0)  # fresh and light: released
    assert call(ros, client, R.DUAL_ARM, False).accepted


def test_lockstep_node_time_is_the_newest_clock_sample_read_on_demand(ros):
    node, client, modes, sensors = setup(ros, balance_node="", sensor_timeout_s=0.5,
                                         use_sim_time=True)  # fmt: skip
    # rclpy's per-sample /clock subscription is gone: the node reads /clock when it needs it.
    assert not [s for s in node.subscriptions if s.topic_name == "/clock"]
    clock = ros.publisher(Clock, "/clock", STREAM_QOS)
    assert ros.spin_until(lambda: clock.get_subscription_count() >= 1, 5.0)
    clock.publish(Clock(clock=time_from_ns(10_000_000_000)))
    assert ros.spin_until(lambda: node.now_ns() == 10_000_000_000, 3.0)
    assert call(ros, client, R.DUAL_ARM, True).accepted
    assert modes[-1].header.stamp.sec == 10  # stamped with sim time
    msg = SlaveSensors()
    msg.header.stamp = time_from_ns(9_000_000_000)  # 1 s of sim time old
    msg.left_hand.world.force.z = msg.right_hand.world.force.z = -25.0
    sensors.publish(msg)
    ros.spin_for(0.3)
    assert node.hand_loads() is None
    hands(ros, node, sensors, 25.0, stamp_ns=9_800_000_000)
    refused = call(ros, client, R.DUAL_ARM, False)
    assert not refused.accepted and "both hands carry a load" in refused.reason


def test_unknown_terrain_sets_the_balance_assist_parameters(ros):
    balance = ros.add(BalanceAssistNode)
    _, client, modes, _ = setup(ros)
    assert not balance.assist.unknown_terrain_mode
    answer = call(ros, client, R.UNKNOWN_TERRAIN, True)
    assert answer.accepted and answer.unknown_terrain, answer.reason
    assert balance.get_parameter("unknown_terrain").value is True
    assert balance.assist.unknown_terrain_mode
    cfg = balance.params.config.balance
    assert (cfg.unknown_terrain_landing_speed_mps, cfg.unknown_terrain_com_cutoff_hz) == (0.1, 0.4)
    assert (cfg.max_landing_speed_mps, cfg.com_cutoff_hz) == (0.4, 1.0)
    assert ros.spin_until(lambda: modes and modes[-1].unknown_terrain, timeout_s=3.0)
    # IDLE drops the option, in balance_assist too.
    assert call(ros, client, R.IDLE).accepted
    assert balance.get_parameter("unknown_terrain").value is False
    assert not balance.assist.unknown_terrain_mode


def test_unknown_terrain_is_refused_without_balance_assist(ros):
    node, client, _, _ = setup(ros, balance_node="no_such_balance_node")
    answer = call(ros, client, R.UNKNOWN_TERRAIN, True)
    assert not answer.accepted and not answer.unknown_terrain
    assert answer.reason == "no_such_balance_node parameter service not available; mode unchanged"
    assert not node.machine.status.unknown_terrain


def test_unknown_terrain_is_refused_when_balance_assist_does_not_answer(ros):
    mute = Node("mute_balance", context=ros.context)  # never spun: its services never answer
    try:
        node, client, _, _ = setup(ros, balance_node="mute_balance", parameter_timeout_s=0.3)
        assert ros.spin_until(node._balance.services_are_ready, timeout_s=5.0)
        answer = call(ros, client, R.UNKNOWN_TERRAIN, True)
        assert not answer.accepted
        assert answer.reason == "mute_balance did not answer within 0.3 s; mode unchanged"
        assert call(ros, client, R.HOLD).accepted  # the service is free again
    finally:
        mute.destroy_node()


@pytest.mark.parametrize("bad", [("initial_state", "ESTOP"), ("modes.hand_load_threshold_n", -1.0)])
def test_bad_parameters_fail_at_start(ros, bad):
    from tablis_teleop.core.errors import ConfigError

    with pytest.raises(ConfigError):
        ros.add(TeleopModeNode, parameter_overrides=[Parameter(bad[0], value=bad[1])])


def _restart(ros, node, **params):
    """Destroy ``node`` (as a crash would end it) and start a new one with ``params``."""
    ros.remove(node)
    return setup(ros, **params)


def test_a_restart_resumes_the_kept_mode_an_estop_stays_one(ros, tmp_path):
    kept = tmp_path / "state" / "teleop_mode.json"
    node, client, _, _ = setup(ros, balance_node="", state_file=str(kept))
    assert json.loads(kept.read_text())["state"] == "SYNC"  # kept from the start
    assert call(ros, client, R.ESTOP).accepted
    assert json.loads(kept.read_text())["state"] == "ESTOP"
    node, client, modes, _ = _restart(ros, node, balance_node="", state_file=str(kept))
    assert ros.spin_until(lambda: modes and modes[-1].reason.startswith("restored"), 3.0)
    assert modes[-1].state == TeleopMode.ESTOP and modes[-1].reason == "restored ESTOP (restart)"
    refused = call(ros, client, R.SYNC)  # leaving ESTOP still needs HOLD or IDLE first
    assert not refused.accepted and refused.active_mode == TeleopMode.ESTOP
    assert call(ros, client, R.HOLD).accepted and call(ros, client, R.SYNC).accepted
    assert json.loads(kept.read_text())["state"] == "SYNC"


def test_an_unreadable_kept_mode_restores_estop(ros, tmp_path):
    kept = tmp_path / "teleop_mode.json"
    kept.write_text('{"state": "SY')  # cut off mid-write (a crash of an older writer)
    node, _client, modes, _ = setup(ros, balance_node="", state_file=str(kept))
    assert ros.spin_until(lambda: modes, timeout_s=3.0)
    assert modes[-1].state == TeleopMode.ESTOP
    assert modes[-1].reason == "restored ESTOP (kept mode unreadable)"
    assert json.loads(kept.read_text())["state"] == "ESTOP"  # and kept as such
    assert node.keep_failures == 0


def test_a_mode_that_cannot_be_kept_still_changes_and_is_counted(ros, tmp_path):
    blocker = tmp_path / "not_a_dir"
    blocker.write_text("")
    node, client, _modes, _ = setup(ros, balance_node="", state_file=str(blocker / "m.json"))
    assert node.keep_failures == 1  # at start
    assert call(ros, client, R.HOLD).accepted and node.machine.status.state.name == "HOLD"
    assert node.keep_failures == 2
