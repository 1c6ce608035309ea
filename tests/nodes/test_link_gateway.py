"""link_gateway: what crosses the link is signed; nothing unsigned, forged or replayed gets in.

Two gateways (master, slave) in one test context: each host's local topics are
kept apart by remapping them under /m or /s (as the hosts' own DDS would be),
the link topics /link/<host>/* are shared.
"""

from __future__ import annotations

import array
import functools

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from tablis_interfaces.msg import DelayProbe, LinkFrame, LinkGatewayStatus, TeleopMode
from tablis_interfaces.srv import SetTeleopMode

from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.network.signing import Signer, channel_of
from tablis_teleop.link_key import read_key, write_new_key
from tablis_teleop.nodes.link_gateway import (
    LINK_TOPIC_QOS,
    QOS_CLASSES,
    STATUS_TOPIC,
    LinkGateway,
    now_ticks,
    stream_link_id,
)

PROBE = "/delay/probe/slave/out"
MODE = "/teleop/mode"
ROUTES_M2S = [f"{PROBE} tablis_interfaces/msg/DelayProbe probe"]
ROUTES_S2M = [f"{MODE} tablis_interfaces/msg/TeleopMode mode"]
SET_MODE = "/teleop/set_mode"
SERVICES = [f"{SET_MODE} tablis_interfaces/srv/SetTeleopMode"]


def _gateway(ros, host, peer, key, send, receive, prefix, **more):
    values = {
        "host": host,
        "peer": peer,
        "key_file": str(key),
        "send": send,
        "receive": receive,
        "status_period_s": 0.2,
        **more,
    }
    params = [Parameter(k, value=v) for k, v in values.items() if v != []]  # fmt: skip
    remaps = ["--ros-args", "-r", f"__node:={host}_gateway"]
    for topic in (PROBE, MODE, STATUS_TOPIC, SET_MODE):
        remaps += ["-r", f"{topic}:={prefix}{topic}"]
    local = ros.add(functools.partial(Node, f"{host}_gateway"), parameter_overrides=params,
                    cli_args=remaps)  # fmt: skip
    link = ros.add(functools.partial(Node, f"{host}_gateway_link"))
    return LinkGateway(local, link)


@pytest.fixture
def pair(ros, tmp_path):
    key = tmp_path / "link.key"
    write_new_key(key)
    master = _gateway(ros, "master", "slave", key, ROUTES_M2S, ROUTES_S2M, "/m")
    slave = _gateway(ros, "slave", "master", key, ROUTES_S2M, ROUTES_M2S, "/s")
    ros.spin_for(0.5)  # discovery
    return master, slave, key


def test_messages_cross_signed_and_arrive_unchanged(ros, pair):
    master, slave, _ = pair
    at_slave = ros.collect(DelayProbe, "/s" + PROBE, QOS_CLASSES["probe"])
    at_master = ros.collect(TeleopMode, "/m" + MODE, QOS_CLASSES["mode"])
    send = ros.publisher(DelayProbe, "/m" + PROBE, QOS_CLASSES["probe"])
    mode = ros.publisher(TeleopMode, "/s" + MODE, QOS_CLASSES["mode"])
    assert ros.spin_until(lambda: send.get_subscription_count() >= 1, 5.0)
    for seq in range(20):
        send.publish(DelayProbe(seq=seq, segment="slave", sent_wall_ns=123 + seq))
        ros.spin_for(0.01)
    mode.publish(TeleopMode(state=TeleopMode.ESTOP, reason="test"))
    assert ros.spin_until(lambda: len(at_slave) >= 20 and at_master, 5.0)
    assert [p.seq for p in at_slave[:20]] == list(range(20))
    assert at_slave[3].sent_wall_ns == 126 and at_master[-1].state == TeleopMode.ESTOP
    status = master.status()
    assert status.peer_verified and status.accepted >= 1
    rejected = [getattr(status, f"rejected_{r}") for r in
                ("unsigned", "forged", "unknown_link", "replayed", "too_old")]  # fmt: skip
    assert rejected == [0] * 5
    # The latched mode is sent again with each hello: a late subscriber gets it.
    late = ros.collect(TeleopMode, "/m" + MODE, QOS_CLASSES["mode"])
    assert ros.spin_until(lambda: late, 3.0)
    assert late[-1].state == TeleopMode.ESTOP
    # ... and it is sent again every hello period (0.5 s) on the reliable stream, for a
    # peer that started after it (no new mode sample is published meanwhile).
    before = slave.sent["reliable"]
    assert ros.spin_until(lambda: slave.sent["reliable"] - before >= 2, 5.0)


def test_unsigned_forged_and_replayed_frames_are_counted_and_dropped(ros, pair, tmp_path):
    _master, slave, _key = pair
    at_slave = ros.collect(DelayProbe, "/s" + PROBE, QOS_CLASSES["probe"])
    rogue = ros.publisher(LinkFrame, "/link/master/best_effort", LINK_TOPIC_QOS["best_effort"])
    captured = ros.collect(LinkFrame, "/link/master/best_effort", LINK_TOPIC_QOS["best_effort"])
    assert ros.spin_until(lambda: rogue.get_subscription_count() >= 1, 5.0)
    other_key = tmp_path / "other.key"
    write_new_key(other_key)
    other = Signer(read_key(other_key), stream_link_id("master", "best_effort"))
    payload = b"\x00\x01\x00\x00" + bytes(40)
    rogue.publish(LinkFrame(frame=array.array("B", payload)))  # a raw message, no frame
    forged = other.sign(channel_of(PROBE), payload, now_ticks())
    rogue.publish(LinkFrame(frame=array.array("B", forged)))
    assert ros.spin_until(lambda: captured, 5.0)  # the master's own hello, seen on the link
    hello = bytes(captured[0].frame)
    rogue.publish(LinkFrame(frame=array.array("B", hello)))  # replayed
    ros.spin_for(0.5)

    def counts():
        s = slave.status()
        return s.rejected_unsigned, s.rejected_forged, s.rejected_replayed

    assert ros.spin_until(lambda: counts() >= (1, 1, 1), 5.0), counts()
    assert not at_slave  # nothing reached the slave's topic
    status_seen = ros.collect(LinkGatewayStatus, "/s" + STATUS_TOPIC)
    assert ros.spin_until(lambda: status_seen, 3.0)
    assert status_seen[-1].key_fingerprint == slave.fingerprint


def test_hosts_with_different_keys_say_so(ros, tmp_path):
    keys = tmp_path / "a.key", tmp_path / "b.key"
    fingerprints = [write_new_key(k) for k in keys]
    master = _gateway(ros, "master", "slave", keys[0], ROUTES_M2S, ROUTES_S2M, "/m")
    slave = _gateway(ros, "slave", "master", keys[1], ROUTES_S2M, ROUTES_M2S, "/s")
    assert ros.spin_until(lambda: master.key_mismatch and slave.key_mismatch, 5.0)
    assert fingerprints[0] in master.key_mismatch and fingerprints[1] in master.key_mismatch
    assert "different link keys" in slave.key_mismatch
    assert read_key(keys[0]).hex() not in master.key_mismatch


def test_bad_parameters_are_refused(ros, tmp_path):
    key = tmp_path / "link.key"
    write_new_key(key)
    with pytest.raises(ConfigError, match="QoS class"):
        _gateway(ros, "master", "slave", key, ["/x std_msgs/msg/String fast"], [], "/m")
    with pytest.raises(ConfigError, match="unknown message type"):
        _gateway(ros, "master", "slave", key, ["/x nope/msg/Nothing link"], [], "/m")


def _services_pair(ros, tmp_path, slave_too=True):
    key = tmp_path / "link.key"
    write_new_key(key)
    master = _gateway(ros, "master", "slave", key, ROUTES_M2S, ROUTES_S2M, "/m",
                      serve=SERVICES, service_timeout_s=1.0)  # fmt: skip
    slave = None
    if slave_too:
        slave = _gateway(ros, "slave", "master", key, ROUTES_S2M, ROUTES_M2S, "/s", call=SERVICES)
    assert ros.spin_until(lambda: slave is None or master.status().peer_verified, 5.0)
    return master, slave


def _call(ros, mode: int, timeout_s: float = 5.0):
    client = ros.probe.create_client(SetTeleopMode, "/m" + SET_MODE)
    assert client.wait_for_service(timeout_sec=5.0)
    future = client.call_async(SetTeleopMode.Request(mode=mode, enable=True))
    assert ros.spin_until(future.done, timeout_s)
    return future.result()


def _mode_server(ros, seen: list):
    def answer(request, response):
        seen.append(request.mode)
        response.accepted, response.active_mode = True, request.mode
        return response

    server = ros.add(functools.partial(Node, "teleop_mode"))
    server.create_service(SetTeleopMode, "/s" + SET_MODE, answer)


def test_a_mode_request_from_the_master_host_gets_the_slave_answer(ros, tmp_path):
    master, slave = _services_pair(ros, tmp_path)
    seen: list[int] = []
    _mode_server(ros, seen)
    frames = ros.collect(LinkFrame, "/link/master/reliable", LINK_TOPIC_QOS["reliable"])
    answer = _call(ros, SetTeleopMode.Request.ESTOP)
    assert answer.accepted and answer.active_mode == SetTeleopMode.Request.ESTOP
    assert seen == [SetTeleopMode.Request.ESTOP]  # exactly once, on the slave host
    # The request crossed as a signed frame; played again it is refused, not obeyed.
    assert ros.spin_until(lambda: frames, 2.0)
    rogue = ros.publisher(LinkFrame, "/link/master/reliable", LINK_TOPIC_QOS["reliable"])
    replayed_before = slave.status().rejected_replayed
    rogue.publish(frames[-1])
    assert ros.spin_until(lambda: slave.status().rejected_replayed > replayed_before, 5.0)
    ros.spin_for(0.3)
    assert seen == [SetTeleopMode.Request.ESTOP]
    assert master.services.counts["forwarded"] == 1 and slave.services.counts["answered"] == 1


def test_no_server_on_the_slave_host_is_a_refusal_with_the_reason(ros, tmp_path):
    _services_pair(ros, tmp_path)
    answer = _call(ros, SetTeleopMode.Request.SYNC)
    assert not answer.accepted
    assert f"no {SET_MODE} server" in answer.reason


def test_no_peer_gateway_is_a_refusal_after_the_timeout(ros, tmp_path):
    master, _ = _services_pair(ros, tmp_path, slave_too=False)
    answer = _call(ros, SetTeleopMode.Request.HOLD)
    assert not answer.accepted and "no answer from the peer" in answer.reason
    assert master.services.counts["timed_out"] == 1


def test_bad_service_entries_are_refused(ros, tmp_path):
    key = tmp_path / "link.key"
    write_new_key(key)
    with pytest.raises(ConfigError, match="unknown service type"):
        _gateway(ros, "master", "slave", key, [], [], "/m", serve=["/x nope/srv/Nothing"])
    with pytest.raises(ConfigError, match="expected"):
        _gateway(ros, "master", "slave", key, [], [], "/m", call=["teleop/set_mode"])
