"""core.network.sim_probe: the delay prober's round trips in sim time over the sim-time link."""

import pytest

from tablis_teleop.core.network.profiles import LinkProfile, Outage, PerDirection, load_profile
from tablis_teleop.core.network.sim_probe import LOST, SimProbePath, reflect_time_ns
from tablis_teleop.orchestrator.graph import CONFIG_DIR

PROBE_NS = 10_000_000  # 100 Hz
CYCLE_NS = 2_000_000  # the slave stabilizer's 500 Hz


def _round_trips(path: SimProbePath, n: int, start_ns: int = 0) -> list[int]:
    out = []
    for k in range(n):
        sent = start_ns + k * PROBE_NS
        back = path.inbound(reflect_time_ns(path.outbound(sent), CYCLE_NS))
        out.append(LOST if back == LOST else back - sent)
    return out


def test_reflection_is_the_first_cycle_at_or_after_the_due_time():
    assert reflect_time_ns(0, CYCLE_NS) == 0
    assert reflect_time_ns(1, CYCLE_NS) == CYCLE_NS
    assert reflect_time_ns(CYCLE_NS, CYCLE_NS) == CYCLE_NS
    assert reflect_time_ns(LOST, CYCLE_NS) == LOST
    with pytest.raises(ValueError, match="cycle_period_ns"):
        reflect_time_ns(5, 0)


def test_delay_150ms_round_trip_is_twice_the_one_way_delay():
    profile = load_profile(CONFIG_DIR / "netem" / "delay_150ms.yaml")
    path = SimProbePath("slave", profile, 0, PROBE_NS, 0)
    assert path.crosses_link
    # 150 ms out lands on the 2 ms cycle grid exactly, 150 ms back: 300 ms of sim time.
    assert _round_trips(path, 200) == [300_000_000] * 200


def test_a_segment_that_does_not_cross_the_link_sees_only_its_cycle():
    path = SimProbePath("master", None, 0, 3_000_000, 1_000_000)
    assert not path.crosses_link
    sent = [1_000_000 + k * 3_000_000 for k in range(5)]
    back = [path.inbound(reflect_time_ns(path.outbound(s), CYCLE_NS)) for s in sent]
    # Sent at 1, 4, 7, 10, 13 ms: seen by the 2 ms cycles at 2, 4, 8, 10, 14 ms.
    rtts = [b - s for b, s in zip(back, sent, strict=True)]
    assert rtts == [1_000_000, 0, 1_000_000, 0, 1_000_000]


def test_an_outage_loses_the_probes_sent_into_it_and_the_echoes_caught_in_it():
    profile = LinkProfile(
        name="t",
        delay_ms=PerDirection(20.0, 20.0),
        distribution="none",
        outages=(Outage(start_s=0.5, duration_s=0.3),),
    )
    rtts = _round_trips(SimProbePath("slave", profile, 0, PROBE_NS, 0), 150)
    lost = [k for k, r in enumerate(rtts) if r == LOST]
    # Sent in [0.5, 0.8) s: lost entering the link; sent in [0.48, 0.5): delivered into
    # the outage; sent in [0.46, 0.48): their echoes are delivered into it.
    assert lost == list(range(46, 80))
    assert set(r for r in rtts if r != LOST) == {40_000_000}


def test_interference_round_trips_are_reproducible_and_never_below_the_delay():
    profile = load_profile(CONFIG_DIR / "netem" / "interference.yaml")
    first = _round_trips(SimProbePath("slave", profile, 3, PROBE_NS, 0), 2000)
    again = _round_trips(SimProbePath("slave", profile, 3, PROBE_NS, 0), 2000)
    other_seed = _round_trips(SimProbePath("slave", profile, 4, PROBE_NS, 0), 2000)
    assert first == again
    assert first != other_seed
    got = [r for r in first if r != LOST]
    floor_ns = 2 * round(SimProbePath("slave", profile, 3, PROBE_NS, 0)._out.min_delay_ns)
    assert min(got) >= floor_ns
    # The profile's stalls reach the probes: some round trips are tens of ms above the median.
    got.sort()
    assert got[-1] - got[len(got) // 2] > 20_000_000


def test_an_echo_reflected_out_of_order_enters_the_reverse_link_in_fifo_order():
    profile = LinkProfile(name="t", delay_ms=PerDirection(5.0, 5.0), distribution="none")
    path = SimProbePath("slave", profile, 0, PROBE_NS, 0)
    assert path.inbound(20_000_000) == 25_000_000
    # An echo stamped before the previous one enters after it (no ValueError, no overtaking).
    assert path.inbound(18_000_000) == 25_000_000
    assert path.inbound(LOST) == LOST
