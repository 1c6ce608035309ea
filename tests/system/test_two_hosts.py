"""The delay-prober graph on two emulated hosts: each link profile shows in the statistics."""

from __future__ import annotations

import json
import os
import subprocess

import numpy as np
import pytest
from machine_stalls import (
    StallWitness,
    describe,
    link_part_of_round_trips_ms,
    stall_windows,
    stalled_fraction,
)
from system_helpers import link_part_ms, requires_root, run_teleop

from tablis_teleop.analysis.delay import load_delay_samples
from tablis_teleop.demo import scheduled_stalls, seed_with_stall

pytestmark = [pytest.mark.slow, pytest.mark.netns, pytest.mark.wallclock, requires_root]


def _run(tmp_path, link: str, duration_s: float, seed: int = 0):
    bag = tmp_path / f"bag-{link}"
    os.sync()  # earlier tests' bags written back now, not as disk stalls during the probing
    result = run_teleop("run", "--graph", "delay_probe", "--link", link, "--duration",
                        str(duration_s), "--record", str(bag), "--seed", str(seed), timeout_s=180)  # fmt: skip
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr
    namespaces = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    pid_tag = [line for line in result.stdout.splitlines() if "hosts up:" in line]
    assert pid_tag, result.stdout
    ns = pid_tag[0].split("(")[1].split(",")[0]  # e.g. tt1234-master
    assert ns not in namespaces, "namespaces must be removed on exit"
    return load_delay_samples(bag), bag


def _link_ms(samples, bag, witness: StallWitness):
    """The slave segment's round trips less the machine's witnessed stalls (machine_stalls)."""
    stats = json.loads((bag / "link_stats.json").read_text())
    windows = stall_windows(witness, stats, samples["master"])
    slave = samples["slave"]
    why = describe(windows, slave, 100.0)
    # A run stalled this much measured the machine, not the link: it says so and fails.
    assert stalled_fraction(windows, slave) < 0.1, why
    return link_part_of_round_trips_ms(slave, windows), why


def test_nominal_link_adds_about_a_ping_and_no_spikes(tmp_path):
    with StallWitness() as witness:
        samples, bag = _run(tmp_path, "nominal", 5)
    master, slave = samples["master"].summary(), samples["slave"].summary()
    assert master["count"] > 300 and slave["count"] > 300
    # The link part of the slave segment (system_helpers.link_part_ms): two crossings
    # of 1 ms (profile) and four gateway passes (sign or verify, one DDS hop more;
    # 0.3-0.8 ms each measured on an idle 2-core machine). Medians: one scheduler stall of this wall-clock run
    # moves a 5 s mean by milliseconds (CI saw a local master segment at 8.0 ms mean).
    assert 1.0 < link_part_ms(master, slave) < 6.0, (master, slave)
    # No interference-sized delays in the link's part of the round trips: what a
    # stall of the machine added is taken off (machine_stalls); one probe in 200
    # may still meet a stall no witness saw, never a stall's sawtooth.
    link_ms, why = _link_ms(samples, bag, witness)
    assert np.mean(link_ms >= 100.0) < 0.005, why
    assert slave["loss"] < 0.05
    assert (bag / "link_stats.json").is_file()
    assert (bag / "master" / "metadata.yaml").is_file() and (
        bag / "slave" / "metadata.yaml"
    ).is_file()


def test_loaded_link_raises_slave_delay_only_while_loaded(tmp_path):
    samples, _ = _run(tmp_path, "loaded", 10)
    slave, master = samples["slave"], samples["master"]
    # Load runs 5-15 s after the emulator starts (+8 ms master->slave).
    assert slave.summary()["p99_ms"] > master.summary()["p99_ms"] + 5.0
    rtt = slave.rtt_s * 1e3
    assert np.percentile(rtt, 90) - np.percentile(rtt, 10) > 4.0  # on and off phases both seen
    assert master.summary()["p99_ms"] < 30.0  # the master segment does not cross the link


def test_interference_shows_stalls_of_100_ms(tmp_path):
    # Stalls count from readiness (the run arms the link's schedule then), so a stall
    # 2-12 s into the schedule falls inside the 14 s of probing.
    seed = seed_with_stall("interference", 2.0, 12.0)
    stalls = scheduled_stalls("interference", seed, 12.0)
    longest_ms = max(ms for t, ms in stalls if 2.0 <= t < 12.0)
    assert longest_ms >= 100.0
    longest_in_run_ms = max(ms for t, ms in scheduled_stalls("interference", seed, 16.0))
    with StallWitness() as witness:
        samples, bag = _run(tmp_path, "interference", 14, seed=seed)
    slave = samples["slave"]
    # The link's part (the machine's witnessed stalls taken off): the link's own
    # stall is seen by no witness, so it must be there in full.
    link_ms, why = _link_ms(samples, bag, witness)
    # The first probe through the two gateways pays their first-sample costs (one
    # round trip of ~0.3 s once, then a few ms): left out of the bound below.
    link_ms = link_ms[slave.t_s >= slave.t_s[0] + 0.5]
    assert link_ms.max() >= 100.0, (slave.summary(), why)
    # The stall's sawtooth: the probes queued behind it (100 Hz) come back with
    # delays falling ~10 ms apart from the stall length down.
    assert np.sum(link_ms >= 0.5 * longest_ms) >= 4, why
    # A stall plus host noise, never more than the run's longest stall and that noise.
    assert link_ms.max() < longest_in_run_ms + 150.0, why
    # The master segment never crosses the link (judged with the thread's and the
    # emulator's witness only, not its own).
    stats = json.loads((bag / "link_stats.json").read_text())
    machine = stall_windows(witness, stats, None)
    master_ms = link_part_of_round_trips_ms(samples["master"], machine)
    assert np.mean(master_ms >= 100.0) < 0.005, describe(machine, samples["master"], 100.0)


def test_outage_profile_is_armed_at_readiness_and_drops_frames(tmp_path):
    # outage_2s: nominal + 2 s without any frame, 12 s after readiness (not after the
    # emulator's start, which is before the nodes are up).
    samples, bag = _run(tmp_path, "outage_2s", 16.0)
    stats = json.loads((bag / "link_stats.json").read_text())
    assert stats["arms"] == 1 and len(stats["outages"]) == 1, stats
    window = stats["outages"][0]
    assert window["end_s"] - window["start_s"] == pytest.approx(2.0)
    dropped = {d: v["dropped_outage"] for d, v in stats["directions"].items()}
    # The boundary sends 100 probes/s to the slave: ~200 fall into the window. The
    # slave only answers probes, so in the window it sends nothing of its own but
    # DDS discovery announcements (one every few seconds): its direction may drop
    # none (the emulator drops both directions: tests/unit/core/network/test_profiles.py).
    assert dropped["master->slave"] >= 100, dropped
    # The slave segment crosses the link: its probes sent during the outage were lost.
    slave = samples["slave"].summary()
    assert slave["loss"] > 0.0, slave
