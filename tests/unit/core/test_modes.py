"""Teleoperation mode state machine: transitions, options, refusals with reasons."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.modes import (
    ModeConfig,
    ModeMachine,
    ModeRequest,
    ModeStatus,
    hand_loads_n,
    status_from_mapping,
    status_to_mapping,
)
from tablis_teleop.core.types import TeleopState

FREE = (0.0, 0.0)  # hands carry nothing
CARRY = (20.0, 20.0)  # e.g. a 4 kg box held with both hands
S = TeleopState
R = ModeRequest


def machine(state=S.SYNC, dual_arm=False, unknown_terrain=False):
    return ModeMachine(ModeConfig(), ModeStatus(state, dual_arm, unknown_terrain))


ALLOWED = {
    (S.IDLE, S.SYNC), (S.IDLE, S.HOLD), (S.SYNC, S.HOLD), (S.SYNC, S.IDLE), (S.HOLD, S.SYNC),
    (S.HOLD, S.IDLE), (S.ESTOP, S.HOLD), (S.ESTOP, S.IDLE),
} | {(s, S.ESTOP) for s in S if s != S.ESTOP}  # fmt: skip


@pytest.mark.parametrize(("start", "target"), list(itertools.product(S, S)))
def test_state_transitions(start, target):
    m = machine(start)
    decision = m.request(int(target), False, FREE)
    if start == target:
        assert decision.accepted and not decision.changed and "already" in decision.reason
    elif (start, target) in ALLOWED:
        assert decision.accepted and decision.changed
        assert m.status.state == target
        assert decision.reason == f"{target.name} from {start.name}"
    else:
        assert not decision.accepted and not decision.changed
        assert m.status.state == start
        assert f"{start.name} -> {target.name} is not allowed" in decision.reason


def test_estop_cannot_go_straight_back_to_sync():
    m = machine(S.SYNC)
    assert m.request(R.ESTOP, False, FREE).accepted
    refused = m.request(R.SYNC, False, FREE)
    assert not refused.accepted and "HOLD or IDLE" in refused.reason
    assert m.request(R.HOLD, False, FREE).accepted
    assert m.request(R.SYNC, False, FREE).accepted and m.status.state == S.SYNC


def test_estop_keeps_the_options_and_is_accepted_even_while_carrying():
    m = machine(S.SYNC, dual_arm=True, unknown_terrain=True)
    assert m.request(R.ESTOP, False, CARRY).accepted
    assert m.status == ModeStatus(S.ESTOP, True, True)


@pytest.mark.parametrize("option", [R.DUAL_ARM, R.UNKNOWN_TERRAIN])
@pytest.mark.parametrize("state", [S.IDLE, S.HOLD, S.ESTOP])
def test_options_are_enabled_only_in_sync(option, state):
    m = machine(state)
    decision = m.request(option, True, FREE)
    assert not decision.accepted
    assert decision.reason == f"{option.name} can only be switched on in SYNC (now {state.name})"
    assert m.status == ModeStatus(state)


def test_options_switch_on_and_off_in_sync():
    m = machine(S.SYNC)
    assert m.request(R.UNKNOWN_TERRAIN, True, FREE).changed
    assert m.request(R.DUAL_ARM, True, CARRY).changed  # grasping: switching on is the safe way
    assert m.status == ModeStatus(S.SYNC, True, True)
    again = m.request(R.DUAL_ARM, True, FREE)
    assert again.accepted and not again.changed and again.reason == "DUAL_ARM already on"
    assert m.request(R.UNKNOWN_TERRAIN, False, CARRY).changed  # not carry-guarded
    assert m.request(R.DUAL_ARM, False, FREE).changed
    assert m.status == ModeStatus(S.SYNC)


def test_options_can_be_switched_off_outside_sync():
    m = machine(S.HOLD, dual_arm=True, unknown_terrain=True)
    assert m.request(R.UNKNOWN_TERRAIN, False, FREE).changed
    assert m.request(R.DUAL_ARM, False, FREE).changed
    assert m.status == ModeStatus(S.HOLD)


def test_dual_arm_stays_on_while_both_hands_carry():
    m = machine(S.SYNC, dual_arm=True)
    refused = m.request(R.DUAL_ARM, False, CARRY)
    assert not refused.accepted
    assert "both hands carry a load (20.0 N, 20.0 N > 8 N)" in refused.reason
    assert m.status.dual_arm
    idle = m.request(R.IDLE, False, CARRY)  # IDLE would drop DUAL_ARM
    assert not idle.accepted and "IDLE (drops DUAL_ARM)" in idle.reason
    # One hand free (e.g. pushing with one hand only): not carrying.
    assert m.request(R.DUAL_ARM, False, (20.0, 2.0)).accepted and not m.status.dual_arm


@pytest.mark.parametrize("loads", [None, (np.nan, 0.0), (0.0,)])
def test_unknown_hand_loads_keep_dual_arm_on(loads):
    m = machine(S.SYNC, dual_arm=True)
    refused = m.request(R.DUAL_ARM, False, loads)
    assert not refused.accepted and "hand loads unknown" in refused.reason
    assert m.status.dual_arm


def test_the_threshold_is_config():
    m = ModeMachine(ModeConfig(hand_load_threshold_n=30.0), ModeStatus(S.SYNC, dual_arm=True))
    assert m.request(R.DUAL_ARM, False, CARRY).accepted


def test_idle_drops_the_options():
    m = machine(S.SYNC, dual_arm=True, unknown_terrain=True)
    assert m.request(R.IDLE, False, FREE).accepted
    assert m.status == ModeStatus(S.IDLE)


def test_unknown_mode_is_refused():
    m = machine(S.SYNC)
    decision = m.request(9, True, FREE)
    assert not decision.accepted and decision.reason.startswith("unknown mode 9")
    assert m.status == ModeStatus(S.SYNC)


def test_decide_does_not_apply():
    m = machine(S.SYNC)
    assert m.decide(R.HOLD, False, FREE).status.state == S.HOLD
    assert m.status.state == S.SYNC


def test_hand_loads_from_world_forces():
    loads = hand_loads_n([1.0, 0.0, -12.0], [0.0, 2.0, 5.0])
    np.testing.assert_array_equal(loads, [12.0, 0.0])


@pytest.mark.parametrize("status", [ModeStatus(S.ESTOP), ModeStatus(S.HOLD), ModeStatus(S.IDLE),
                                    ModeStatus(S.SYNC, dual_arm=True, unknown_terrain=True)])  # fmt: skip
def test_a_kept_status_reads_back_the_same(status):
    assert status_from_mapping(status_to_mapping(status), "kept.json") == status


@pytest.mark.parametrize(
    ("data", "key"),
    [
        ([], "<root>"),
        ({"state": "ESTOP", "dual_arm": False}, "<root>"),
        ({"state": "ESTOP", "dual_arm": False, "unknown_terrain": False, "x": 1}, "<root>"),
        ({"state": "RUN", "dual_arm": False, "unknown_terrain": False}, "state"),
        ({"state": "SYNC", "dual_arm": "yes", "unknown_terrain": False}, "dual_arm"),
        ({"state": "SYNC", "dual_arm": False, "unknown_terrain": 1}, "unknown_terrain"),
        ({"state": "HOLD", "dual_arm": True, "unknown_terrain": False}, "state"),
    ],
)
def test_a_kept_status_that_is_not_one_is_an_error_naming_the_key(data, key):
    with pytest.raises(ConfigError) as error:
        status_from_mapping(data, "kept.json")
    assert (error.value.source, error.value.key) == ("kept.json", key)
