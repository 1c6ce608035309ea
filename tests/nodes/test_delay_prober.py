from rclpy.parameter import Parameter
from tablis_interfaces.msg import DelayProbe, DelayStatistics

from tablis_teleop.nodes.delay_prober import COMPLETED_TOPIC, STATISTICS_TOPIC, DelayProber
from tablis_teleop.nodes.probe_reflector import PROBE_QOS as STREAM_QOS


def _params(**values):
    return [Parameter(k, value=v) for k, v in values.items()]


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

    assert ros.spin_until(both_segments_received, timeout_s=10.0)
    good = [s for s in stats if s.received > 10]
    for s in good:
        assert 0.0 < s.min_s <= s.p50_s <= s.p99_s <= s.max_s < 0.5
        assert s.window_s > 0.3
    assert {c.reflected_by for c in completed} == {"/m/delay_prober", "/s/delay_prober"}
    assert all(c.sent_wall_ns <= c.reflected_wall_ns <= c.returned_wall_ns for c in completed)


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
