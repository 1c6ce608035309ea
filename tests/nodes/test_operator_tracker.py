"""operator_tracker node: realtime rate, lockstep on /clock, calibration, sources, bad files, link."""

from __future__ import annotations

import itertools
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger
from tablis_interfaces.msg import WholeBodyTargets

from tablis_teleop.conversions import from_msg, ns_from_time, time_from_ns, to_msg
from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.lockstep import Waiting
from tablis_teleop.core.operator.replay import load_recording, write_csv
from tablis_teleop.core.operator.sample import LEFT_HAND, RIGHT_HAND, OperatorSample
from tablis_teleop.core.operator.scenarios import make_scenario
from tablis_teleop.nodes.base import STREAM_QOS
from tablis_teleop.nodes.lockstep import LINK_QOS, LOCKSTEP_QOS
from tablis_teleop.nodes.operator_tracker import (
    STATUS_TOPIC,
    TARGETS_TOPIC,
    OperatorTrackerNode,
)

PERIOD_NS = 2_000_000
T0_NS = 1_000_000_000  # the sim clock of the first control period


def _params(**values) -> list[Parameter]:
    return [Parameter(name, value=value) for name, value in values.items()]


def _status(msg: DiagnosticArray) -> dict[str, str]:
    return {kv.key: kv.value for kv in msg.status[0].values}


@pytest.fixture
def lockstep(ros):
    """A lockstep tracker factory: returns (node, drive(times_ns), targets, statuses)."""

    def make(**values):
        node = ros.add(OperatorTrackerNode,
                       parameter_overrides=_params(use_sim_time=True, **values))  # fmt: skip
        # Lockstep streams are reliable and transient local (as the sim's /clock).
        clock = ros.publisher(Clock, "/clock", LOCKSTEP_QOS)
        targets = ros.collect(WholeBodyTargets, TARGETS_TOPIC, LOCKSTEP_QOS)
        statuses = ros.collect(DiagnosticArray, STATUS_TOPIC)
        # The tracker's own /clock subscription only: rclpy's time source is
        # released (nodes/lockstep.release_sim_clock), the cycles come from this one.
        # (Counted on the node itself: the DDS graph count can still hold a
        # participant of an earlier test in this process for a moment.)
        assert ros.spin_until(lambda: clock.get_subscription_count() >= 1, 5.0)
        ros.spin_for(0.3)
        assert [sub.topic_name for sub in node.subscriptions].count("/clock") == 1

        def drive(times_ns, expect_output=True):
            for t_ns in times_ns:
                count = len(targets)
                clock.publish(Clock(clock=time_from_ns(t_ns)))
                if expect_output:
                    assert ros.spin_until(lambda c=count: len(targets) > c, 5.0), t_ns

        return node, drive, targets, statuses

    return make


def test_realtime_publishes_on_its_own_timer(ros):
    ros.add(OperatorTrackerNode, parameter_overrides=_params(rate_hz=500.0))
    targets = ros.collect(WholeBodyTargets, TARGETS_TOPIC, STREAM_QOS)
    statuses = ros.collect(DiagnosticArray, STATUS_TOPIC)
    assert ros.spin_until(lambda: len(targets) > 0, 5.0)
    # Realtime: it keeps publishing with no clock to drive it. How close to 500 Hz it
    # gets is a load question (498 Hz as its own process; 146 Hz in a loaded CI run),
    # not asserted here.
    start = len(targets)
    assert ros.spin_until(lambda: len(targets) > start + 50, 30.0), len(targets)
    data = [from_msg(m) for m in targets]
    assert np.all(np.diff([d.seq for d in data]) >= 1)  # best effort: gaps possible, no repeats
    assert np.all(np.diff([d.stamp_ns for d in data]) > 0)
    assert abs(data[-1].stamp_ns - time.time_ns()) < 1e9  # stamped with (wall) ROS time
    first = data[-1].trace[0]
    assert first.stage == "operator_tracker" and first.received_wall_ns == 0
    assert first.sim_time_ns == data[-1].stamp_ns
    assert ros.spin_until(lambda: len(statuses) > 0, 2.0)
    status = _status(statuses[-1])
    assert status["phase"] == "countdown" and float(status["countdown_remaining_s"]) > 2.0
    assert "scenario standing_idle" in status["source"]


def test_lockstep_publishes_one_sample_per_clock_period(ros, lockstep):
    node, drive, targets, statuses = lockstep(**{"tracker.countdown_s": 0.05})
    assert node.lockstep
    ticks = [T0_NS + k * PERIOD_NS for k in range(100)]
    for t_ns in ticks:
        drive([t_ns])
        drive([t_ns + PERIOD_NS // 2], expect_output=False)  # a 1 ms physics sub-step
        drive([t_ns + PERIOD_NS // 2], expect_output=False)  # and a repeat of it
    data = [from_msg(m) for m in targets]
    assert [d.stamp_ns for d in data] == ticks  # exactly one per period, stamped with its time
    assert [d.seq for d in data] == list(range(1, 101))
    assert all(d.trace[0].sim_time_ns == d.stamp_ns for d in data)
    assert ros.spin_until(lambda: len(statuses) >= 2, 5.0)  # at 10 Hz of sim time
    assert ros_status_phases(statuses) == {"countdown", "sync"}
    # A clock a little off the period grid (floating-point sim time) still counts.
    drive([T0_NS + 100 * PERIOD_NS - 1_000])
    assert len(targets) == 101
    # A clock that goes back (the sim restarted) restarts the tracker: a new countdown.
    drive([T0_NS])
    assert from_msg(targets[-1]).stamp_ns == T0_NS
    assert node.tracker.phase.name == "COUNTDOWN"


def ros_status_phases(statuses) -> set[str]:
    return {_status(m)["phase"] for m in statuses}


def test_calibration_service(ros, lockstep):
    node, drive, _targets, _statuses = lockstep(**{"tracker.countdown_s": 0.0})
    client = ros.probe.create_client(Trigger, "/operator_tracker/calibrate")
    assert client.wait_for_service(timeout_sec=5.0)

    def call():
        future = client.call_async(Trigger.Request())
        assert ros.spin_until(future.done, 5.0)
        return future.result()

    refused = call()
    assert not refused.success and "no control cycle" in refused.message
    drive([T0_NS + k * PERIOD_NS for k in range(20)])
    done = call()
    assert done.success and "operator initial pose" in done.message
    assert node.tracker.operator_initial is not None


def test_mode_hook_maps_teleop_modes(lockstep):
    from tablis_interfaces.srv import SetTeleopMode

    node, drive, _targets, _statuses = lockstep(**{"tracker.countdown_s": 0.0})
    assert not node.apply_teleop_mode(SetTeleopMode.Request.HOLD)  # no cycle yet
    drive([T0_NS, T0_NS + PERIOD_NS])
    assert node.apply_teleop_mode(SetTeleopMode.Request.ESTOP)
    drive([T0_NS + 2 * PERIOD_NS])
    assert node.tracker.phase.name == "HOLD"
    assert not node.apply_teleop_mode(SetTeleopMode.Request.DUAL_ARM)  # not the tracker's


def _bad_recording(path):
    """90 Hz tracker data with every bad input of the issue in it."""
    scenario = make_scenario("walk_forward", {"start_s": 0.0})
    samples, t = [], 0.0
    for k in range(180):  # 2 s
        t = k / 90.0
        if 0.5 <= t < 1.0:
            continue  # a 0.5 s dropout
        s = scenario.sample(t)
        poses = s.poses.copy()
        if 0.3 <= t < 0.35:
            poses[RIGHT_HAND, 0] += 1.0  # teleports 1 m
        if 0.4 <= t < 0.45:
            poses[:, :] = np.nan  # lost tracking
        if t >= 1.5:
            poses[[LEFT_HAND, RIGHT_HAND]] = poses[[RIGHT_HAND, LEFT_HAND]]  # IDs swapped
        recorded_t = t - 20.0 if t >= 1.2 else t  # the recorder's clock jumped back
        samples.append(OperatorSample(recorded_t, poses, s.left_foot_force_n, s.right_foot_force_n))
    return write_csv(path, samples)


def test_replay_of_bad_tracker_data_is_held_and_recovered(ros, lockstep, tmp_path):
    path = _bad_recording(tmp_path / "bad_session.csv")
    assert len(load_recording(path).clock_jumps) == 1
    node, drive, targets, statuses = lockstep(
        source="replay", replay_file=str(path), status_rate_hz=100.0,
        **{"tracker.countdown_s": 0.0, "tracker.blend_s": 0.2},
    )  # fmt: skip
    drive([T0_NS + k * PERIOD_NS for k in range(1000)])  # 2 s of sim time
    ros.spin_until(lambda: len(statuses) >= 200, 5.0)
    data = [from_msg(m) for m in targets]
    assert len(data) == 1000 and all(d.validated() for d in data)  # finite, unit quaternions
    steps = [np.linalg.norm(b.right_hand.position_m - a.right_hand.position_m)
             for a, b in itertools.pairwise(data)]  # fmt: skip
    assert max(steps) < 0.02  # no 1 m (or 0.96 m) jump ever reaches the robot
    seen = [_status(m) for m in statuses]
    assert any(s["dropout"] == "true" for s in seen)
    assert int(seen[-1]["rejected_teleport"]) > 0 and int(seen[-1]["rejected_invalid"]) > 0
    # A clean replay on the tracker's time line: nothing out of order, nothing from the future.
    assert seen[-1]["rejected_stale"] == "0" and seen[-1]["rejected_future"] == "0"
    assert seen[-1]["hands_swapped"] == "true" and seen[-1]["dropout"] == "false"
    # The robot's left hand stays on the left although the tracker IDs are swapped.
    assert data[-1].left_hand.position_m[1] > data[-1].right_hand.position_m[1] + 0.5
    assert node.tracker.phase.name == "SYNC"


def test_bad_sources_are_config_errors_at_start(ros, tmp_path):
    path = write_csv(tmp_path / "rec.csv", [make_scenario("standing_idle").sample(t) for t in
                                            (0.0, 0.01, 0.02)])  # fmt: skip
    lines = path.read_text().splitlines()
    lines[2] = lines[2].replace(",", ";", 3)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ConfigError) as err:
        ros.add(OperatorTrackerNode,
                parameter_overrides=_params(source="replay", replay_file=str(path)))  # fmt: skip
    assert "rec.csv" in str(err.value) and "line 3" in str(err.value)
    with pytest.raises(ConfigError) as err:
        ros.add(OperatorTrackerNode, parameter_overrides=_params(**{"tablis.waist_height_m": 9.0}))
    assert "tablis.waist_height_m" in str(err.value)
    with pytest.raises(ConfigError, match="no such scenario file"):
        ros.add(OperatorTrackerNode, parameter_overrides=_params(scenario="moonwalk"))
    with pytest.raises(ConfigError) as err:
        ros.add(OperatorTrackerNode, parameter_overrides=_params(**{"tracker.scale": -1.0}))
    assert "tracker.scale" in str(err.value)


def test_replay_of_a_recorded_whole_body_targets_bag(tmp_path):
    """A rosbag2 MCAP of WholeBodyTargets (as `--record` writes it) replays as tracker data."""
    from rclpy.serialization import serialize_message

    from tablis_teleop.core import types as ct
    from tablis_teleop.orchestrator.recorder import BagRecorder

    scenario = make_scenario("reach_and_lift", {"start_s": 0.0})
    bag = BagRecorder(tmp_path / "bag")
    assert bag.add_topic("/operator/targets", "tablis_interfaces/msg/WholeBodyTargets")
    originals = []
    for k in range(30):
        s = scenario.sample(1.0 + 0.02 * k)
        poses = {name: s.pose(tracker) for name, tracker in (
            ("com", "waist"), ("head", "head"), ("left_hand", "left_hand"),
            ("right_hand", "right_hand"), ("left_foot", "left_foot"), ("right_foot", "right_foot"))}  # fmt: skip
        data = ct.WholeBodyTargets(stamp_ns=5 * 10**9 + k * 20_000_000, seq=k,
                                   left_foot_force_n=s.left_foot_force_n,
                                   right_foot_force_n=s.right_foot_force_n, **poses)  # fmt: skip
        bag.write("/operator/targets", data.stamp_ns, serialize_message(to_msg(data)))
        originals.append(s)
    bag.close()
    recording = load_recording(tmp_path / "bag")
    assert len(recording) == 30
    np.testing.assert_allclose(recording.times_s, 5.0 + 0.02 * np.arange(30), atol=1e-9)
    np.testing.assert_array_equal(recording.poses, [s.poses for s in originals])
    assert recording.forces_n[3, 0] == originals[3].left_foot_force_n


def _master_state_msg(stamp_ns: int, odometry_x_m: float, contact=(True, True)):
    """A MasterState message: feet 0.2 m apart, hands ahead, all shifted by the odometry."""
    from tablis_teleop.core.haptics.types import MasterState
    from tablis_teleop.core.types import Pose

    master = (Pose.of((0.35, 0.25, 0.95)), Pose.of((0.35, -0.25, 0.95)),
              Pose.of((0.0, 0.1, 0.0)), Pose.of((0.0, -0.1, 0.0)))  # fmt: skip
    shift = np.array([odometry_x_m, 0.0, 0.0])
    world = tuple(Pose.of(p.position_m + shift) for p in master)
    forces = tuple(150.0 if c else 0.0 for c in contact)
    return to_msg(MasterState(stamp_ns, master, np.zeros((4, 6)), world, Pose.of(shift),
                              odometry_x_m, contact, forces, (0.0, 0.0)))  # fmt: skip


def test_tablis_source_follows_the_master_odometry_on_the_slave_clock(ros, lockstep):
    node, drive, targets, statuses = lockstep(
        source="tablis",
        status_rate_hz=100.0,
        **{"tracker.countdown_s": 0.1, "tracker.blend_s": 0.05},
    )
    master = ros.publisher(type(_master_state_msg(0, 0.0)), "/master/state", LINK_QOS)
    assert ros.spin_until(lambda: master.get_subscription_count() >= 1, 5.0)
    # No master state yet: the tracker waits with the robot's initial pose.
    drive([T0_NS + k * PERIOD_NS for k in range(5)])
    assert node.tracker.phase.name == "WAITING"
    initial = from_msg(targets[-1])
    # The master walks 0.2 m forward over 0.4 s of slave time; its states lag 20 ms.
    lag_ns = 20_000_000
    for k in range(5, 400):
        t_ns = T0_NS + k * PERIOD_NS
        x = 0.0 if k < 150 else min(0.2, (k - 150) * 0.001)
        count, pushed = node.master_states_received, node.source.pushed
        master.publish(_master_state_msg(t_ns - lag_ns, x))
        assert ros.spin_until(lambda c=count: node.master_states_received > c, 5.0)
        assert node.source.pushed == pushed  # received, but pushed only in the cycle ...
        drive([t_ns])
        assert node.source.pushed == pushed + 1  # ... of the next clock period
    assert node.tracker.phase.name == "SYNC"
    last = from_msg(targets[-1])
    for limb in ("left_foot", "right_foot", "left_hand", "com"):
        dx = getattr(last, limb).position_m[0] - getattr(initial, limb).position_m[0]
        assert dx == pytest.approx(0.2 * 0.96, abs=0.01), limb  # scale 0.96
    assert ros.spin_until(lambda: len(statuses) > 30, 5.0)
    status = _status(statuses[-1])
    assert status["source"] == "tablis master" and status["dropout"] == "false"
    assert float(status["master_sample_age_s"]) == pytest.approx(0.02, abs=1e-6)
    assert node.source.pushed == 395  # every state (the status is a few cycles old)
    assert 390 <= int(status["master_states_received"]) <= 395
    # The master stream stops: the slave clock goes on, the tracker drops out and holds.
    drive([T0_NS + k * PERIOD_NS for k in range(400, 500)])
    assert ros.spin_until(lambda: _status(statuses[-1])["dropout"] == "true", 5.0)
    held = from_msg(targets[-1])
    assert held.left_contact_intent.name == "LANDED" and held.right_contact_intent.name == "LANDED"
    assert float(_status(statuses[-1])["master_sample_age_s"]) > 0.2


@pytest.mark.timeout(60)
def test_tablis_source_over_the_sim_time_link_sees_the_profile_delay(ros, lockstep, tmp_path):
    """link_mode sim: cycle t uses the newest master state the link delivered by t."""
    profile = tmp_path / "fixed_10ms.yaml"
    profile.write_text(
        "name: fixed_10ms\ndelay_ms: {forward: 10.0, reverse: 10.0}\njitter_ms: 0.0\n"
        "distribution: none\nloss_pct: 0.0\nbandwidth_mbit: 0.0\n"
    )
    node, drive, targets, statuses = lockstep(
        source="tablis",
        status_rate_hz=100.0,
        **{
            "lockstep.link_mode": "sim",
            "lockstep.link_profile": str(profile),
            "lockstep.deadlock_guard_s": 2.0,
        },
    )
    master = ros.publisher(type(_master_state_msg(0, 0.0)), "/master/state", LINK_QOS)
    assert ros.spin_until(lambda: master.get_subscription_count() >= 1, 5.0)
    # The master runs 80 ms ahead of the slave (a burst): arrival time must not matter.
    for k in range(40):
        master.publish(_master_state_msg(k * PERIOD_NS, 0.001 * k))
    assert ros.spin_until(lambda: node.master_states_received == 40, 5.0)
    # The slave's run starts at sim time 0, like the master's.
    drive([k * PERIOD_NS for k in range(45)])  # to 88 ms: the states sent by 78 ms suffice
    # At 90 ms the state stamped 80 ms (not received yet) could be due: the cycle waits.
    drive([45 * PERIOD_NS], expect_output=False)
    wanted = Waiting("master_state", 40 * PERIOD_NS)
    assert ros.spin_until(lambda: node.pump.inbox.waiting == wanted, 5.0)
    ros.spin_for(0.3)
    assert len(targets) == 45
    master.publish(_master_state_msg(40 * PERIOD_NS, 0.04))
    assert ros.spin_until(lambda: len(targets) == 46, 5.0)
    assert [from_msg(m).stamp_ns for m in targets] == [k * PERIOD_NS for k in range(46)]
    assert ros.spin_until(lambda: len(statuses) == 10, 5.0)
    ages = {ns_from_time(m.header.stamp): _status(m)["master_sample_age_s"] for m in statuses}
    # Before 10 ms nothing was delivered; from then on the state of t - 10 ms, exactly.
    assert sorted(ages) == [k * 5 * PERIOD_NS for k in range(10)]  # every 5th cycle
    assert ages[0] == "nan"
    assert all(age == "0.0100" for stamp, age in ages.items() if stamp >= 10_000_000)
    assert node.source.pushed == 41  # one per cycle from 10 ms on (stamps 0 ... 80 ms)
    # The master stream stops for good: the slave does not run on without it.
    drive([46 * PERIOD_NS], expect_output=False)
    stall = ros.spin_until_stall(timeout_s=20.0)
    assert stall.stage == "operator_tracker" and stall.topic == "/master/state"
    assert stall.stamp_ns == 41 * PERIOD_NS and stall.waited_s > 2.0
    assert len(targets) == 46
