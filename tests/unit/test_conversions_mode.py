"""msg <-> core round trip of TeleopMode, and its constants match SetTeleopMode."""

import pytest
from tablis_interfaces.msg import TeleopMode
from tablis_interfaces.srv import SetTeleopMode

from tablis_teleop.conversions import from_msg, to_msg
from tablis_teleop.core.types import TeleopMode as TeleopModeData
from tablis_teleop.core.types import TeleopState


@pytest.mark.parametrize("state", list(TeleopState))
def test_teleop_mode_round_trip(state):
    d = TeleopModeData(
        stamp_ns=3_000_000_123, state=state, dual_arm=True, unknown_terrain=state == TeleopState.SYNC,
        reason="SYNC from HOLD", last_request_refused=True, accepted_changes=4, refused_requests=7,
    )  # fmt: skip
    msg = to_msg(d)
    assert isinstance(msg, TeleopMode)
    assert msg.state == int(state) and msg.header.stamp.sec == 3 and msg.header.stamp.nanosec == 123
    back = from_msg(msg)
    assert back == d
    assert isinstance(back.state, TeleopState)


def test_state_values_match_the_message_and_service_constants():
    for state in TeleopState:
        assert getattr(TeleopMode, state.name) == state.value
        assert getattr(SetTeleopMode.Request, state.name) == state.value
