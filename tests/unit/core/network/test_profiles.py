"""Link profiles: validation, shipped YAML files, and the LinkModel semantics."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.network.profiles import (
    BurstLoss,
    Direction,
    LinkModel,
    LinkProfile,
    Load,
    Outage,
    PerDirection,
    Spikes,
    expected_loss_fraction,
    expected_one_way_stats,
    expected_rtt_stats,
    ideal_profile,
    load_profile,
    profile_from_mapping,
)

REPO = Path(__file__).resolve().parents[4]
NETEM_DIR = REPO / "config" / "netem"
SHIPPED = ("nominal", "loaded", "interference", "ideal", "test_20ms", "outage_2s")

FWD = Direction.FORWARD
REV = Direction.REVERSE


def _deliveries(model: LinkModel, times_s: np.ndarray, direction: Direction, size: int = 100):
    return [model.delivery_time_s(float(t), size, direction) for t in times_s]


def _delays_s(model: LinkModel, times_s: np.ndarray, direction: Direction = FWD) -> np.ndarray:
    out = _deliveries(model, times_s, direction)
    return np.array([np.nan if d is None else d - t for d, t in zip(out, times_s, strict=True)])


# --------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("mapping", "key"),
    [
        ({"name": "x", "jitter_ms": -1.0}, "jitter_ms"),
        ({"name": "x", "distribution": "gauss"}, "distribution"),
        ({"name": "x", "distribution": "none", "jitter_ms": 1.0}, "jitter_ms"),
        ({"name": "x", "loss_pct": 101.0}, "loss_pct"),
        ({"name": "x", "bandwidth_mbit": -5.0}, "bandwidth_mbit"),
        ({"name": "x", "queue_limit_frames": 0}, "queue_limit_frames"),
        ({"name": ""}, "name"),
        ({"name": "x", "delay_ms": {"forward": -1.0}}, "delay_ms.forward"),
        ({"name": "x", "delay_ms": {"sideways": 1.0}}, "delay_ms.sideways"),
        (
            {"name": "x", "spikes": {"rate_hz": 1.0, "min_ms": 50.0, "max_ms": 10.0}},
            "spikes.max_ms",
        ),
        ({"name": "x", "spikes": {"rate_hz": 1.0, "max_ms": 2000.0}}, "spikes.max_ms"),
        ({"name": "x", "spikes": {"rate_hz": 10.0, "max_ms": 100.0}}, "spikes.rate_hz"),
        ({"name": "x", "burst": {"exit_pct": 0.0}}, "burst.exit_pct"),
        ({"name": "x", "load": {"duty": 1.5}}, "load.duty"),
        ({"name": "x", "load": {"direction": "up"}}, "load.direction"),
        ({"name": "x", "load": {"load_mbit": 5.0}}, "load.load_mbit"),
        ({"name": "x", "delay": 3.0}, "delay"),
        ({"name": "x", "jitter_ms": "big"}, "jitter_ms"),
        ({"description": "no name"}, "name"),
        ({"name": "x", "outages": [{"start_s": 1.0, "duration_s": 0.0}]}, "outages[0].duration_s"),
        ({"name": "x", "outages": [{"start_s": -1.0, "duration_s": 1.0}]}, "outages[0].start_s"),
        ({"name": "x", "outages": [{"start_s": 1.0, "length_s": 1.0}]}, "outages[0].length_s"),
        ({"name": "x", "outages": {"start_s": 1.0, "duration_s": 1.0}}, "outages"),
        (
            {
                "name": "x",
                "outages": [
                    {"start_s": 5.0, "duration_s": 2.0},
                    {"start_s": 6.0, "duration_s": 1.0},
                ],
            },
            "outages[1].start_s",
        ),
    ],
)
def test_invalid_profile_names_the_key(mapping, key):
    with pytest.raises(ConfigError) as info:
        profile_from_mapping(mapping, "test.yaml")
    assert info.value.source == "test.yaml"
    assert info.value.key == key


def test_direct_construction_validates():
    with pytest.raises(ConfigError) as info:
        LinkProfile(name="x", loss_pct=-1.0)
    assert info.value.key == "loss_pct"


def test_load_profile_names_file_on_bad_yaml(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(ConfigError) as info:
        load_profile(bad)
    assert info.value.source == str(bad)

    missing = tmp_path / "missing.yaml"
    with pytest.raises(ConfigError) as info:
        load_profile(missing)
    assert info.value.source == str(missing)

    scalar = tmp_path / "scalar.yaml"
    scalar.write_text("42\n")
    with pytest.raises(ConfigError) as info:
        load_profile(scalar)
    assert info.value.source == str(scalar)

    typo = tmp_path / "typo.yaml"
    typo.write_text("name: t\njiter_ms: 1.0\n")
    with pytest.raises(ConfigError) as info:
        load_profile(typo)
    assert (info.value.source, info.value.key) == (str(typo), "jiter_ms")


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_profile_loads(name):
    path = NETEM_DIR / f"{name}.yaml"
    profile = load_profile(path)
    assert profile.name == name
    assert profile.description
    assert path.read_text().startswith("#"), "each profile starts with a comment header"
    # The plain form round-trips (it is how the emulator receives a profile).
    assert profile_from_mapping(profile.to_mapping(), "roundtrip") == profile


def test_shipped_profiles_have_their_thesis_numbers():
    nominal = load_profile(NETEM_DIR / "nominal.yaml")
    assert 1.5 <= expected_rtt_stats(nominal).mean_ms <= 2.5  # ping ~2 ms
    assert not nominal.spikes.active and not nominal.load.active
    interference = load_profile(NETEM_DIR / "interference.yaml")
    assert interference.spikes.active and interference.spikes.max_ms == 120.0
    loaded = load_profile(NETEM_DIR / "loaded.yaml")
    assert loaded.load.active and loaded.load.direction == "forward"
    test20 = expected_rtt_stats(load_profile(NETEM_DIR / "test_20ms.yaml"))
    assert test20.mean_ms == pytest.approx(20.0)
    assert test20.std_ms == pytest.approx(5.0, rel=1e-3)
    ideal = load_profile(NETEM_DIR / "ideal.yaml")
    assert ideal == LinkProfile(name="ideal", description=ideal.description, distribution="none")


# --------------------------------------------------------------------------- model


def _jittery(distribution: str = "normal") -> LinkProfile:
    return LinkProfile(
        name="j",
        delay_ms=PerDirection(5.0, 7.0),
        jitter_ms=2.0,
        distribution=distribution,
        loss_pct=5.0,
        spikes=Spikes(rate_hz=1.0, min_ms=10.0, max_ms=50.0),
    )


def test_model_is_deterministic_per_seed():
    times_s = np.arange(0.0, 5.0, 0.003)
    a = _deliveries(LinkModel(_jittery(), seed=7), times_s, FWD)
    b = _deliveries(LinkModel(_jittery(), seed=7), times_s, FWD)
    c = _deliveries(LinkModel(_jittery(), seed=8), times_s, FWD)
    assert a == b
    assert a != c


def test_model_reset_replays():
    model = LinkModel(_jittery(), seed=3)
    times_s = np.arange(0.0, 2.0, 0.01)
    first = _deliveries(model, times_s, FWD)
    model.reset()
    assert _deliveries(model, times_s, FWD) == first


def test_directions_do_not_disturb_each_other():
    times_s = np.arange(0.0, 3.0, 0.004)
    alone = _deliveries(LinkModel(_jittery(), seed=1), times_s, FWD)
    mixed_model = LinkModel(_jittery(), seed=1)
    mixed = []
    for t in times_s:
        mixed.append(mixed_model.delivery_time_s(float(t), 100, FWD))
        mixed_model.delivery_time_s(float(t) + 0.001, 60, REV)
    assert mixed == alone


@pytest.mark.parametrize("distribution", ["normal", "uniform", "pareto", "paretonormal"])
def test_model_keeps_fifo_order(distribution):
    # Dense traffic (gap 0.5 ms << jitter 2 ms) would reorder under netem.
    model = LinkModel(_jittery(distribution), seed=11)
    times_s = np.arange(0.0, 4.0, 0.0005)
    delivered = [d for d in _deliveries(model, times_s, REV) if d is not None]
    assert np.all(np.diff(delivered) >= 0.0)
    forward = _deliveries(LinkModel(_jittery(distribution), seed=2), times_s, FWD)
    assert all(d >= t for d, t in zip(forward, times_s, strict=True) if d is not None)


def test_arrivals_must_not_go_back():
    model = LinkModel(ideal_profile(), seed=0)
    model.delivery_time_s(1.0, 10, FWD)
    model.delivery_time_s(0.5, 10, REV)  # another direction: fine
    with pytest.raises(ValueError, match="earlier"):
        model.delivery_time_s(0.9, 10, FWD)
    with pytest.raises(ValueError):
        model.delivery_time_s(-1.0, 10, REV)
    with pytest.raises(ValueError):
        model.delivery_time_s(math.nan, 10, REV)


def test_ideal_forwards_at_once():
    model = LinkModel(ideal_profile(), seed=0)
    times_s = np.linspace(0.0, 1.0, 101)
    assert _deliveries(model, times_s, FWD) == list(times_s)


@pytest.mark.parametrize("distribution", ["normal", "uniform", "pareto", "paretonormal"])
def test_jitter_std_matches_profile(distribution):
    profile = LinkProfile(
        name="d", delay_ms=PerDirection(20.0, 20.0), jitter_ms=2.0, distribution=distribution
    )
    model = LinkModel(profile, seed=5)
    # Sparse frames (gap 50 ms >> jitter): FIFO coupling does not bias them.
    delays_ms = _delays_s(model, np.arange(20000) * 0.05) * 1e3
    assert np.mean(delays_ms) == pytest.approx(20.0, abs=0.1)
    # Pareto's sample std converges slowly (heavy tail): wider tolerance.
    rel = 0.05 if distribution in ("normal", "uniform") else 0.1
    assert np.std(delays_ms) == pytest.approx(2.0, rel=rel)


def test_loss_rate_within_tolerance():
    profile = LinkProfile(name="l", loss_pct=10.0, distribution="none")
    model = LinkModel(profile, seed=2)
    n = 20000
    out = _deliveries(model, np.arange(n) * 1e-3, FWD)
    lost = sum(d is None for d in out) / n
    sigma = math.sqrt(0.1 * 0.9 / n)
    assert abs(lost - 0.1) < 4 * sigma
    counts = model.counters()["forward"]
    assert counts["dropped_loss"] == sum(d is None for d in out)
    assert counts["delivered"] + counts["dropped_loss"] == n


def test_burst_loss_rate_and_burst_length():
    burst = BurstLoss(enter_pct=1.0, exit_pct=20.0, loss_pct=100.0)
    profile = LinkProfile(name="b", burst=burst, distribution="none")
    expected = expected_loss_fraction(profile)
    assert expected == pytest.approx(0.01 / 0.21)
    model = LinkModel(profile, seed=9)
    n = 100000
    lost = np.array([d is None for d in _deliveries(model, np.arange(n) * 1e-4, FWD)])
    assert lost.mean() == pytest.approx(expected, rel=0.15)
    # Runs of losses: mean length 1 / exit probability = 5 frames.
    edges = np.diff(np.concatenate(([0], lost.astype(int), [0])))
    runs = np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)
    assert runs.mean() == pytest.approx(5.0, rel=0.15)


def test_spikes_produce_sawtooth_up_to_spike_size():
    spikes = Spikes(rate_hz=2.0, min_ms=60.0, max_ms=120.0)
    profile = LinkProfile(
        name="s", delay_ms=PerDirection(1.0, 1.0), distribution="none", spikes=spikes
    )
    model = LinkModel(profile, seed=4)
    step_s = 0.001
    times_s = np.arange(0.0, 20.0, step_s)
    delays_s = _delays_s(model, times_s)
    stalls = model.stalls_between(0.0, 20.0)
    assert 20 <= len(stalls) <= 60  # ~40 expected
    in_any = np.zeros(len(times_s), dtype=bool)
    for start_s, end_s in stalls:
        inside = (times_s >= start_s) & (times_s < end_s)
        in_any |= inside
        release_s = model.stall_release_time_s(start_s)
        # Sawtooth: the delay falls with slope -1 to the stall's (chain's) end.
        expected_s = release_s - times_s[inside] + 1e-3
        assert np.allclose(delays_s[inside], expected_s, atol=1e-9)
    assert np.allclose(delays_s[~in_any], 1e-3)
    assert delays_s.max() <= 2 * spikes.max_ms * 1e-3 + 1e-3  # overlapping pair at most
    # Some frame meets a stall right at its start: the delay reaches its size.
    first_start, first_end = stalls[0]
    assert delays_s.max() >= (first_end - first_start) + 1e-3 - step_s


def test_stalls_block_both_directions():
    profile = LinkProfile(
        name="s", distribution="none", spikes=Spikes(rate_hz=1.0, min_ms=100.0, max_ms=100.0)
    )
    model = LinkModel(profile, seed=1)
    start_s, end_s = model.stalls_between(0.0, 30.0)[0]
    t = start_s + 0.01
    assert model.delivery_time_s(t, 100, FWD) == pytest.approx(end_s)
    assert model.delivery_time_s(t, 100, REV) == pytest.approx(end_s)


def test_load_raises_delay_only_while_on():
    load = Load(period_s=4.0, duty=0.25, start_s=1.0, extra_delay_ms=8.0, direction="forward")
    profile = LinkProfile(name="l", delay_ms=PerDirection(1.0, 1.0), distribution="none", load=load)
    model = LinkModel(profile, seed=0)
    # Sparse frames so a loaded frame's FIFO tail cannot reach the next one.
    times_s = np.arange(0.0, 12.0, 0.02)
    fwd_ms = _delays_s(model, times_s, FWD) * 1e3
    rev_ms = _delays_s(model, times_s + 0.001, REV) * 1e3
    on = np.array([load.is_on(t) for t in times_s])
    assert on.sum() == pytest.approx(0.25 * len(times_s) * 11 / 12, rel=0.1)
    assert np.allclose(fwd_ms[on], 9.0)
    assert np.allclose(fwd_ms[~on], 1.0)
    assert np.allclose(rev_ms, 1.0)  # iperf master -> slave leaves slave -> master alone
    assert not load.is_on(0.5) and load.is_on(1.5) and not load.is_on(2.5) and load.is_on(5.2)


def test_load_bandwidth_share_slows_serialisation():
    load = Load(period_s=2.0, duty=0.5, load_mbit=6.0, direction="both")
    profile = LinkProfile(name="b", bandwidth_mbit=12.0, distribution="none", load=load)
    model = LinkModel(profile, seed=0)
    on = model.delivery_time_s(0.5, 1500, FWD)
    off = model.delivery_time_s(1.5, 1500, FWD)
    assert on == pytest.approx(0.5 + 2e-3)  # 12 kbit at 6 Mbit/s left
    assert off == pytest.approx(1.5 + 1e-3)  # 12 kbit at 12 Mbit/s


def test_bandwidth_queue_and_tail_drop():
    profile = LinkProfile(name="q", bandwidth_mbit=12.0, queue_limit_frames=5, distribution="none")
    model = LinkModel(profile, seed=0)
    # Ten 1500-byte frames at once: 1 ms serialisation each, FIFO queue of 5.
    out = [model.delivery_time_s(0.0, 1500, FWD) for _ in range(10)]
    assert out[:5] == pytest.approx([1e-3, 2e-3, 3e-3, 4e-3, 5e-3])
    assert out[5:] == [None] * 5
    assert model.counters()["forward"]["dropped_queue"] == 5
    # Once the queue has drained, frames pass again.
    assert model.delivery_time_s(0.01, 1500, FWD) == pytest.approx(0.011)


def test_nominal_never_exceeds_a_few_ms():
    model = LinkModel(load_profile(NETEM_DIR / "nominal.yaml"), seed=123)
    times_s = np.arange(0.0, 60.0, 0.002)  # 500 Hz for a minute
    for direction in (FWD, REV):
        delays_ms = _delays_s(model, times_s + 0.0005 * direction, direction) * 1e3
        assert not np.isnan(delays_ms).any()
        assert delays_ms.max() < 3.0
        assert delays_ms.mean() == pytest.approx(1.0, abs=0.05)


SPIKY = LinkProfile(
    name="spiky",
    delay_ms=PerDirection(1.0, 2.0),
    jitter_ms=0.3,
    spikes=Spikes(rate_hz=1.0, min_ms=20.0, max_ms=120.0),
)


@pytest.mark.parametrize("name", ["test_20ms", "interference", "loaded", "nominal", "spiky"])
def test_expected_rtt_matches_monte_carlo(name):
    # interference.yaml has too few stalls for a quick run to pin its std;
    # "spiky" has the same stall sizes twenty times as often.
    profile = SPIKY if name == "spiky" else load_profile(NETEM_DIR / f"{name}.yaml")
    model = LinkModel(profile, seed=77)
    # Sparse, randomly phased round trips (a reply leaves when the request lands).
    rng = np.random.default_rng(0)
    n = 20000
    send_s = np.cumsum(rng.uniform(0.1, 0.3, n))
    rtt_ms = []
    for t in send_s:
        there = model.delivery_time_s(float(t), 100, FWD)
        back = model.delivery_time_s(there, 100, REV)
        rtt_ms.append((back - t) * 1e3)
    expected = expected_rtt_stats(profile, 100)
    assert np.mean(rtt_ms) == pytest.approx(expected.mean_ms, rel=0.05, abs=0.05)
    rel = 0.3 if name == "interference" else 0.1
    assert np.std(rtt_ms) == pytest.approx(expected.std_ms, rel=rel, abs=0.02)


def test_expected_one_way_includes_serialisation():
    profile = LinkProfile(name="s", bandwidth_mbit=8.0, distribution="none")
    assert expected_one_way_stats(profile, FWD, 1000).mean_ms == pytest.approx(1.0)


# --------------------------------------------------------------------------- outages


def test_outage_profile_parses_with_the_nominal_link_around_it():
    profile = load_profile(NETEM_DIR / "outage_2s.yaml")
    nominal = load_profile(NETEM_DIR / "nominal.yaml")
    assert profile.outages == (Outage(start_s=12.0, duration_s=2.0),)
    assert profile.outages[0].end_s == 14.0
    for key in ("delay_ms", "jitter_ms", "distribution", "loss_pct", "spikes", "load", "burst"):
        assert getattr(profile, key) == getattr(nominal, key), key


def test_outage_drops_every_frame_both_ways_and_nothing_outside():
    profile = LinkProfile(
        name="cut", delay_ms=PerDirection(1.0, 1.0), distribution="none",
        outages=(Outage(start_s=2.0, duration_s=1.0),),
    )  # fmt: skip
    model = LinkModel(profile, seed=3)
    times_s = np.arange(0.0, 4.0, 0.01)
    for direction in (FWD, REV):
        out = _deliveries(model, times_s, direction)
        lost = np.array([d is None for d in out])
        # Entering during [2, 3), or in flight (1 ms) at 2.0: dropped. All else delivered.
        expected = (times_s >= 2.0 - 1e-3) & (times_s < 3.0)
        np.testing.assert_array_equal(lost, expected)
        delivered = [d for d in out if d is not None]
        assert all(not 2.0 <= d < 3.0 for d in delivered)
    counts = model.counters()
    assert counts["forward"]["dropped_outage"] == counts["reverse"]["dropped_outage"] == 100
    assert counts["forward"]["dropped_loss"] == 0


def test_outage_is_counted_from_the_schedule_origin():
    profile = LinkProfile(name="cut", distribution="none", outages=(Outage(1.0, 0.5),))
    model = LinkModel(profile, seed=0)
    assert model.outage_at(1.2) is not None
    model.schedule_origin_s = 10.0
    assert model.outage_at(1.2) is None
    assert model.outage_at(11.2) == profile.outages[0]
    assert model.outage_at(11.5) is None  # the end is exclusive
    assert model.outage_windows_s() == [(11.0, 11.5)]
    assert model.delivery_time_s(11.0, 100, FWD) is None
    assert model.delivery_time_s(11.6, 100, FWD) == pytest.approx(11.6)


def test_stalls_count_from_the_schedule_origin():
    profile = load_profile(NETEM_DIR / "interference.yaml")
    base = LinkModel(profile, seed=3)
    armed = LinkModel(profile, seed=3)
    armed.schedule_origin_s = 20.0
    stalls = base.stalls_between(0.0, 300.0)
    assert stalls  # sporadic, but some in 5 minutes
    assert armed.stalls_between(20.0, 320.0) == [(a + 20.0, b + 20.0) for a, b in stalls]
    assert armed.stalls_between(0.0, 20.0) == []  # none before the arm
    start, end = stalls[0]
    assert armed.stall_release_time_s(start + 20.0 + 1e-6) == pytest.approx(end + 20.0)
