import numpy as np
import pytest

from tablis_teleop.analysis.signals import compare


def test_known_lag_and_error_are_recovered():
    t = np.arange(0.0, 20.0, 0.002)
    ref = np.stack([0.1 * np.sin(2 * np.pi * 0.3 * t), 0.05 * np.cos(2 * np.pi * 0.7 * t)], axis=1)
    t_resp = np.arange(0.0, 20.0, 0.005)  # another rate, as recorded topics have
    lag = 0.37
    resp = np.stack([0.1 * np.sin(2 * np.pi * 0.3 * (t_resp - lag)),
                     0.05 * np.cos(2 * np.pi * 0.7 * (t_resp - lag))], axis=1) + 0.002  # fmt: skip
    c = compare(t, ref, t_resp, resp)
    assert c.lag_s == pytest.approx(lag, abs=0.011)
    assert c.rms_error == pytest.approx(0.002 * np.sqrt(2), abs=1e-3)
    assert c.rms_error_unshifted > c.rms_error
    assert c.correlation > 0.99


def test_leading_response_has_negative_lag():
    t = np.arange(0.0, 10.0, 0.01)
    c = compare(t, np.sin(t * 2.0), t, np.sin((t + 0.2) * 2.0))
    assert c.lag_s == pytest.approx(-0.2, abs=0.011)


def test_no_overlap_or_no_motion_gives_none():
    t = np.arange(0.0, 10.0, 0.01)
    assert compare(t, np.zeros_like(t), t, np.zeros_like(t)) is None
    assert compare(t, np.sin(t), t + 9.5, np.sin(t)) is None


def test_hop_latencies_from_traces():
    from types import SimpleNamespace as S

    from tablis_teleop.analysis.latency import hop_latencies

    traces = [[S(stage="a", received_wall_ns=0, published_wall_ns=1_000_000 * i),
               S(stage="b", received_wall_ns=1_000_000 * i + 300_000,
                 published_wall_ns=1_000_000 * i + 500_000)] for i in range(1, 20)]  # fmt: skip
    result = hop_latencies(traces)
    assert result["hops"]["a -> b"]["p50_ms"] == pytest.approx(0.3)
    assert result["stages"]["b"]["p99_ms"] == pytest.approx(0.2)
    assert "a" not in result["stages"]  # a source has no processing time
    assert result["end_to_end"]["a -> b"]["max_ms"] == pytest.approx(0.5)
