import numpy as np
import pytest

from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.network.delay_stats import DelayWindow, DelayWindowConfig


def test_statistics_of_known_delays():
    w = DelayWindow("slave")
    delays = np.linspace(0.001, 0.100, 100)
    for i, d in enumerate(delays):
        w.on_sent(i, i * 0.01)
        assert w.on_returned(i, i * 0.01 + d) == pytest.approx(d)
    s = w.summary(1.2, 0)
    assert (s.sent, s.received, s.lost) == (100, 100, 0)
    assert s.mean_s == pytest.approx(delays.mean())
    assert s.p50_s == pytest.approx(np.median(delays))
    assert s.max_s == pytest.approx(0.1) and s.min_s == pytest.approx(0.001)
    assert s.window_s == pytest.approx(1.2)


def test_loss_and_late_returns_are_counted_once():
    w = DelayWindow("slave", DelayWindowConfig(loss_timeout_s=0.5))
    w.on_sent(1, 0.0)
    w.on_sent(2, 0.0)
    assert w.on_returned(2, 0.7) is None  # late: lost, not received
    s = w.summary(1.0, 0)
    assert (s.received, s.lost, s.loss_ratio) == (0, 2, 1.0)
    assert w.on_returned(1, 1.1) is None  # already expired
    assert w.summary(2.0, 0).lost == 0  # new window, nothing double counted


def test_pending_probes_are_not_lost_before_timeout():
    w = DelayWindow("master", DelayWindowConfig(loss_timeout_s=1.0))
    w.on_sent(1, 0.9)
    s = w.summary(1.0, 0)
    assert s.lost == 0 and s.loss_ratio == 0.0 and s.mean_s == 0.0
    assert w.on_returned(1, 1.05) == pytest.approx(0.15)


def test_bad_config():
    with pytest.raises(ConfigError):
        DelayWindowConfig(loss_timeout_s=0.0)


def test_probes_sent_before_the_reflector_first_answered_are_not_link_loss():
    w = DelayWindow("master", DelayWindowConfig(loss_timeout_s=0.5))
    for seq in range(1, 21):
        w.on_sent(seq, seq * 0.01)
    # The reflector is discovered after probe 16: 17 is the first echo, 18 is lost later.
    assert w.on_returned(17, 0.18) == pytest.approx(0.01)
    assert w.unanswered_at_start == 16
    assert w.on_returned(19, 0.2) == pytest.approx(0.01)
    assert w.on_returned(20, 0.21) == pytest.approx(0.01)
    s = w.summary(1.0, 0)
    assert (s.received, s.lost) == (3, 1)  # probe 18: sent after the first answer, never back
    assert w.on_returned(3, 1.0) is None  # a start-up probe is no longer pending
