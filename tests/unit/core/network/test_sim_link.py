"""core.network.sim_link: profile delays in sim time, reproducible, conservative lookahead."""

import numpy as np
import pytest

from tablis_teleop.core.network.profiles import (
    Direction,
    LinkModel,
    LinkProfile,
    Outage,
    PerDirection,
    Spikes,
    load_profile,
)
from tablis_teleop.core.network.sim_link import SimLink, stream_id
from tablis_teleop.orchestrator.graph import CONFIG_DIR

P = 2_000_000


def _profile(**kwargs) -> LinkProfile:
    return LinkProfile(name="t", **kwargs)


def _deliveries(link: SimLink, n: int) -> list:
    return [link.receive(k * P) for k in range(n)]


def test_a_fixed_delay_is_exact_in_sim_time():
    link = SimLink(_profile(delay_ms=PerDirection(150.0, 150.0), distribution="none"), 0,
                   Direction.FORWARD, "/master/state", P)  # fmt: skip
    due = _deliveries(link, 100)
    assert due == [k * P + 150_000_000 for k in range(100)]
    assert link.counters()["max_delay_ns"] == 150_000_000


def test_lookahead_is_the_profile_lower_bound():
    fixed = SimLink(_profile(delay_ms=PerDirection(150.0, 150.0), distribution="none"), 0,
                    Direction.FORWARD, "/a", P)  # fmt: skip
    assert fixed.min_delay_ns == 150_000_000 - 1_000
    # Nothing received yet: cycles before the lower bound need no sample.
    assert fixed.complete_through(149_000_000) and not fixed.complete_through(150_000_000)
    normal = SimLink(_profile(delay_ms=PerDirection(1.0, 1.0), jitter_ms=0.2), 0,
                     Direction.FORWARD, "/a", P)  # fmt: skip
    assert normal.min_delay_ns == 0  # a normal jitter has no lower bound
    uniform = LinkModel(_profile(delay_ms=PerDirection(1.0, 1.0), jitter_ms=0.2,
                                 distribution="uniform"), 0)  # fmt: skip
    assert uniform.min_delay_s(Direction.FORWARD) == pytest.approx(1e-3 - 0.2e-3 * np.sqrt(3))


@pytest.mark.parametrize("name", ["nominal", "loaded", "interference", "outage_2s"])
def test_no_delivery_ever_beats_the_bound_or_overtakes(name):
    profile = load_profile(CONFIG_DIR / "netem" / f"{name}.yaml")
    for direction in Direction:
        link = SimLink(profile, 7, direction, "/s", P)
        previous = -1
        for k in range(20000):  # 40 s of 500 Hz
            stamp = k * P
            due = link.receive(stamp)
            if due is None:
                continue
            assert due >= stamp + link.min_delay_ns
            assert due >= previous  # FIFO
            previous = due


def test_the_same_seed_gives_the_same_deliveries_other_streams_other_jitter():
    profile = _profile(delay_ms=PerDirection(5.0, 5.0), jitter_ms=2.0, loss_pct=5.0)
    a = _deliveries(SimLink(profile, 11, Direction.REVERSE, "/slave/limb_wrenches", P), 2000)
    b = _deliveries(SimLink(profile, 11, Direction.REVERSE, "/slave/limb_wrenches", P), 2000)
    c = _deliveries(SimLink(profile, 11, Direction.REVERSE, "/slave/floor_heights", P), 2000)
    assert a == b
    assert a != c
    assert stream_id("/a") == stream_id("/a") != stream_id("/b")


def test_stalls_and_outages_belong_to_the_link_not_the_stream():
    profile = _profile(delay_ms=PerDirection(1.0, 1.0), distribution="none",
                       spikes=Spikes(rate_hz=0.5, min_ms=100.0, max_ms=100.0),
                       outages=(Outage(start_s=3.0, duration_s=1.0),))  # fmt: skip
    links = [SimLink(profile, 5, Direction.FORWARD, s, P) for s in ("/a", "/b")]
    runs = [_deliveries(link, 5000) for link in links]
    assert runs[0] == runs[1]  # no jitter: only the shared stalls and outage shape them
    lost = [k for k, due in enumerate(runs[0]) if due is None]
    # Every send inside the outage [3, 4) s is lost; a send up to one stall (100 ms)
    # before it may be too (its delivery falls into the outage); none after it.
    assert all(runs[0][k] is None for k in range(3_000_000_000 // P, 4_000_000_000 // P))
    assert all(2_900_000_000 <= k * P < 4_000_000_000 for k in lost), lost[:3]
    delays = [due - k * P for k, due in enumerate(runs[0]) if due is not None]
    assert max(delays) > 90_000_000  # a stall delays samples by up to its length


def test_off_grid_and_backward_stamps_are_errors():
    link = SimLink(_profile(), 0, Direction.FORWARD, "/x", P)
    link.receive(0)
    with pytest.raises(ValueError, match="off the sender's grid"):
        link.receive(P + 1)
    with pytest.raises(ValueError, match="not after"):
        link.receive(0)
    link.receive(3 * P)
    assert link.gaps == 2
