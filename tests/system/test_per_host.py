"""Per-host runs (--only-host): two orchestrators, one per (namespaced) machine."""

from __future__ import annotations

import json
import shutil
import subprocess

import pytest
from system_helpers import TELEOP, link_part_ms, requires_root, shared_link_key, teleop_env

from tablis_teleop.analysis.delay import load_delay_samples
from tablis_teleop.core.network.profiles import load_profile
from tablis_teleop.link_key import read_key, write_new_key
from tablis_teleop.orchestrator.graph import CONFIG_DIR
from tablis_teleop.orchestrator.netns import EmulatedHosts
from tablis_teleop.orchestrator.peers import interfaces_share_dir

pytestmark = [pytest.mark.slow, pytest.mark.netns, pytest.mark.wallclock, requires_root]

# The graph's own host addresses: each orchestrator finds its address on its "machine".
HOSTS = {"master": "10.231.0.1/24", "slave": "10.231.0.2/24"}


def _start(net, host, *args, key=None, **env):
    key = key or shared_link_key()
    return subprocess.Popen(
        [*net.exec_prefix(host), str(TELEOP), "run", "--graph", "delay_probe", "--only-host", host,
         "--key", str(key), *args],
        env=teleop_env(**env), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip


def test_two_orchestrators_meet_and_measure(tmp_path):
    profile = load_profile(CONFIG_DIR / "netem" / "nominal.yaml")
    with EmulatedHosts("ph1", HOSTS, profile, seed=0) as net:
        # The slave side outlives the master's 8 s, so every probe has a reflector to answer it.
        slave = _start(net, "slave", "--duration", "16", "--record", str(tmp_path / "slave_bag"))
        master = _start(net, "master", "--duration", "8", "--record", str(tmp_path / "master_bag"))
        out_m, _ = master.communicate(timeout=120)
        out_s, _ = slave.communicate(timeout=120)
    assert master.returncode == 0, out_m
    assert slave.returncode == 0, out_s
    assert "peer slave answered: same graph" in out_m
    assert "peer master answered: same graph" in out_s
    samples = load_delay_samples(tmp_path / "master_bag")
    master_seg, slave_seg = samples["master"].summary(), samples["slave"].summary()
    assert master_seg["count"] > 200 and slave_seg["count"] > 200  # 8 s at 100 Hz, after discovery
    assert slave_seg["loss"] < 0.1
    # The link, twice, and its gateways (as in test_two_hosts' nominal test).
    assert 1.0 < link_part_ms(master_seg, slave_seg) < 6.0, (master_seg, slave_seg)
    # A sanity bound only (a probe not back in 1 s counts as lost): the maximum is host
    # scheduling on a shared machine (130 ms once while another graph started beside it).
    assert slave_seg["max_ms"] < 1000.0


def test_interface_mismatch_is_reported_before_start(tmp_path):
    # A peer built from another commit: one message definition (and so its hash) differs.
    other = tmp_path / "share"
    shutil.copytree(interfaces_share_dir(), other)
    description = other / "msg" / "WholeBodyTargets.json"
    data = json.loads(description.read_text())
    data["type_hashes"][0]["hash_string"] = "RIHS01_" + "0" * 64
    description.write_text(json.dumps(data))
    with EmulatedHosts("ph2", HOSTS, None, seed=0) as net:
        slave = _start(net, "slave", "--duration", "5", TABLIS_INTERFACES_SHARE=str(other))
        master = _start(net, "master", "--duration", "5")
        out_m, _ = master.communicate(timeout=90)
        out_s, _ = slave.communicate(timeout=90)
    for code, out in ((master.returncode, out_m), (slave.returncode, out_s)):
        assert code == 2, out
        assert "message definitions differ" in out
        assert "tablis_interfaces/msg/WholeBodyTargets: definitions differ" in out
        assert "graph 'delay_probe' ready" not in out  # no node was started


def test_hosts_with_different_link_keys_refuse_each_other_before_start(tmp_path):
    keys = tmp_path / "a.key", tmp_path / "b.key"
    fingerprints = [write_new_key(k) for k in keys]
    with EmulatedHosts("ph4", HOSTS, None, seed=0) as net:
        slave = _start(net, "slave", "--duration", "5", key=keys[1])
        master = _start(net, "master", "--duration", "5", key=keys[0])
        out_m, _ = master.communicate(timeout=90)
        out_s, _ = slave.communicate(timeout=90)
    for code, out in ((master.returncode, out_m), (slave.returncode, out_s)):
        assert code == 2, out
        assert "the hosts have different link keys" in out
        assert all(f in out for f in fingerprints)
        assert "graph 'delay_probe' ready" not in out  # no node was started
        assert read_key(keys[0]).hex() not in out and read_key(keys[1]).hex() not in out


def test_unreachable_peer_stops_with_a_clear_message():
    with EmulatedHosts("ph3", HOSTS, None, seed=0) as net:
        master = _start(net, "master", "--peer-timeout", "2")
        out, _ = master.communicate(timeout=60)
    assert master.returncode == 2, out
    assert "peer 10.231.0.2:17900 did not answer within 2 s" in out
    assert "[boundary_prober]" not in out


def test_wrong_host_name_is_a_config_error():
    result = subprocess.run([str(TELEOP), "run", "--graph", "delay_probe", "--only-host", "robot"],
                            env=teleop_env(), capture_output=True, text=True, timeout=60)  # fmt: skip
    assert result.returncode == 2
    assert "--only-host" in result.stderr and "unknown host" in result.stderr
