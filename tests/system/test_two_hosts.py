"""The delay-prober graph on two emulated hosts: each link profile shows in the statistics."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest
from system_helpers import link_part_ms, requires_root, run_teleop

from tablis_teleop.analysis.delay import load_delay_samples
from tablis_teleop.demo import scheduled_stalls, seed_with_stall

pytestmark = [pytest.mark.slow, pytest.mark.netns, pytest.mark.wallclock, requires_root]


def _run(tmp_path, link: str, duration_s: float, seed: int = 0):
    bag = tmp_path / f"bag-{link}"
    result = run_teleop("run", "--graph", "delay_probe", "--link", link, "--duration",
                        str(duration_s), "--record", str(bag), "--seed", str(seed), timeout_s=180)  # fmt: skip
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr
    namespaces = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    pid_tag = [line for line in result.stdout.splitlines() if "hosts up:" in line]
    assert pid_tag, result.stdout
    ns = pid_tag[0].split("(")[1].split(",")[0]  # e.g. tt1234-master
    assert ns not in namespaces, "namespaces must be removed on exit"
    return load_delay_samples(bag), bag


def test_nominal_link_adds_about_a_ping_and_no_spikes(tmp_path):
    samples, bag = _run(tmp_path, "nominal", 5)
    master, slave = samples["master"].summary(), samples["slave"].summary()
    assert master["count"] > 300 and slave["count"] > 300
    # The link part of the slave segment (system_helpers.link_part_ms): two crossings
    # of 1 ms (profile) and four gateway passes (sign or verify, one DDS hop more;
    # 0.3-0.8 ms each measured on an idle 2-core machine). Medians: one scheduler stall of this wall-clock run
    # moves a 5 s mean by milliseconds (CI saw a local master segment at 8.0 ms mean).
    assert 1.0 < link_part_ms(master, slave) < 6.0, (master, slave)
    # No interference-sized delays: at most a stray scheduler stall of this
    # 2-core machine (one probe in 200), never a stall's sawtooth.
    rtt_ms = samples["slave"].rtt_s * 1e3
    assert np.mean(rtt_ms >= 100.0) < 0.005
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
    samples, _ = _run(tmp_path, "interference", 14, seed=seed)
    slave = samples["slave"]
    # The first probe through the two gateways pays their first-sample costs (one
    # round trip of ~0.3 s once, then a few ms): left out of the bound below.
    rtt_ms = slave.rtt_s[slave.t_s >= slave.t_s[0] + 0.5] * 1e3
    assert rtt_ms.max() >= 100.0, slave.summary()
    # The stall's sawtooth: the probes queued behind it (100 Hz) come back with
    # delays falling ~10 ms apart from the stall length down.
    assert np.sum(rtt_ms >= 0.5 * longest_ms) >= 4
    # A stall plus host noise, never more than the run's longest stall and that noise.
    assert rtt_ms.max() < longest_in_run_ms + 150.0
    master_ms = samples["master"].rtt_s * 1e3
    assert np.mean(master_ms >= 100.0) < 0.005  # the master segment never crosses the link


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
