import pytest
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from tablis_interfaces.msg import DelayProbe, DelayStatistics

from tablis_teleop.conversions import time_from_ns
from tablis_teleop.nodes.delay_prober import COMPLETED_TOPIC, STATISTICS_TOPIC, DelayProber
from tablis_teleop.nodes.lockstep import LOCKSTEP_QOS
from tablis_teleop.nodes.probe_reflector import PROBE_QOS as STREAM_QOS
from tablis_teleop.orchestrator.graph import CONFIG_DIR


def _params(**values):
    return [Parameter(k, value=v) for k, v in values.items()]


@pytest.mark.wallclock  # real-time nodes: bounds on wall delays
def test_boundary_and_reflectors_measure_both_segments(ros):
    ros.add(DelayProber, parameter_overrides=_params(probe_rate_hz=200.0, stats_period_s=0.5))
    ros.add(
        DelayProber,
        namespace="m",
        parameter_overrides=_params(role="reflector", segments=["master"]),
    )
    ros.add(
        DelayProber,
        namespace="s",
        parameter_overrides=_params(role="reflector", segments=["slave"]),
    )
    stats = ros.collect(DelayStatistics, STATISTICS_TOPIC)
    completed = ros.collect(DelayProbe, COMPLETED_TOPIC, STREAM_QOS)

    def both_segments_received():
        seen = {s.segment for s in stats if s.received > 10}
        return seen == {"master", "slave"}

    assert ros.spin_until(both_segments_received, timeout_s=10.0), [
        (s.segment, s.received, s.lost) for s in stats
    ]
    good = [s for s in stats if s.received > 10]
    for s in good:
        assert 0.0 < s.min_s <= s.p50_s <= s.p99_s <= s.max_s < 0.5, s
        assert s.window_s > 0.3, s
    reflectors = {c.reflected_by for c in completed}
    assert reflectors == {"/m/delay_prober", "/s/delay_prober"}, reflectors
    disordered = [
        c for c in completed if not c.sent_wall_ns <= c.reflected_wall_ns <= c.returned_wall_ns
    ]
    assert not disordered, disordered[:3]


def test_missing_reflector_counts_losses(ros):
    ros.add(
        DelayProber,
        parameter_overrides=_params(
            segments=["slave"], probe_rate_hz=100.0, stats_period_s=0.3, loss_timeout_s=0.1
        ),
    )
    stats = ros.collect(DelayStatistics, STATISTICS_TOPIC)
    assert ros.spin_until(lambda: any(s.lost > 5 for s in stats), timeout_s=10.0)
    lossy = [s for s in stats if s.lost > 5]
    assert lossy[0].received == 0
    assert lossy[0].loss_ratio == 1.0
    assert lossy[0].mean_s == 0.0  # no NaN when nothing came back


def test_foreign_echo_is_ignored_not_counted(ros):
    prober = ros.add(DelayProber, parameter_overrides=_params(segments=["slave"]))
    back = ros.publisher(DelayProbe, "/delay/probe/slave/back", STREAM_QOS)
    ros.spin_for(0.3)
    back.publish(DelayProbe(seq=999999, segment="slave", sent_wall_ns=1, reflected_wall_ns=2))
    back.publish(DelayProbe(seq=1, segment="master", sent_wall_ns=1, reflected_wall_ns=2))
    assert ros.spin_until(lambda: prober.ignored_echoes >= 2, timeout_s=5.0)


@pytest.mark.timeout(60)
def test_sim_time_link_gives_round_trips_in_sim_time_beside_wall_time(ros):
    """link_mode sim: round trips in sim time, wall time beside.

    The slave segment's round trip is the profile's two one-way delays, the local master
    segment's only its reflector's cycle.
    """
    profile = CONFIG_DIR / "netem" / "delay_150ms.yaml"
    boundary = ros.add(
        DelayProber,
        parameter_overrides=_params(
            use_sim_time=True,
            link_segments=["slave"],
            probe_rate_hz=100.0,
            stats_period_s=0.5,
            **{"lockstep.link_mode": "sim", "lockstep.link_profile": str(profile)},
        ),
    )
    ros.add(
        DelayProber,
        namespace="m",
        parameter_overrides=_params(
            role="reflector", segments=["master"], reflector_period_s=0.001
        ),
    )
    ros.add(
        DelayProber,
        namespace="s",
        parameter_overrides=_params(role="reflector", segments=["slave"], reflector_period_s=0.002),
    )
    clock = ros.publisher(Clock, "/clock", LOCKSTEP_QOS)
    stats = ros.collect(DelayStatistics, STATISTICS_TOPIC)
    completed = ros.collect(DelayProbe, COMPLETED_TOPIC, STREAM_QOS)
    assert ros.spin_until(lambda: clock.get_subscription_count() >= 1, 5.0)
    assert ros.spin_until(
        lambda: all(p.get_subscription_count() >= 1 for p in boundary._out.values()), 5.0
    )
    # 1.6 s of sim time in 5 ms steps, slowly enough that every echo is back (in wall
    # time) before the boundary's clock needs it: the result must not depend on that.
    for k in range(321):
        clock.publish(Clock(clock=time_from_ns(k * 5_000_000)))
        ros.spin_for(0.005)
    assert ros.spin_until(lambda: sum(s.clock == "sim" for s in stats) >= 6, 10.0)
    by_segment = {}
    for probe in completed:
        assert probe.sim_time
        by_segment.setdefault(probe.segment, []).append(probe)
    slave = by_segment["slave"]
    master = by_segment["master"]
    # Sent every 10 ms from the timer's first tick (10 ms); completed in sim time once the
    # clock passed sent + 300 ms.
    assert [p.sent_sim_ns for p in slave] == [(k + 1) * 10_000_000 for k in range(len(slave))]
    assert len(slave) >= 125
    assert {p.returned_sim_ns - p.sent_sim_ns for p in slave} == {300_000_000}
    assert {p.due_sim_ns - p.sent_sim_ns for p in slave} == {150_000_000}
    assert {p.returned_sim_ns - p.sent_sim_ns for p in master} == {0}  # 10 ms grid on 1 ms cycles
    assert all(0 < p.returned_wall_ns - p.sent_wall_ns < 500_000_000 for p in slave + master)
    sim_slave = [s for s in stats if s.clock == "sim" and s.segment == "slave" and s.received]
    assert sim_slave and all(s.min_s == pytest.approx(0.3) == s.max_s for s in sim_slave)
    assert all(s.lost == 0 for s in stats if s.clock == "sim")
    wall = [s for s in stats if s.clock == "wall" and s.received]
    assert wall and all(s.max_s < 0.5 for s in wall)  # the unimpaired DDS crossing
