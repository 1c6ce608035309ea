"""The docker files agree with the graphs and the set-up (no docker engine needed)."""

import re
import subprocess
from pathlib import Path

import yaml

from tablis_teleop.core.network.profiles import load_profile
from tablis_teleop.orchestrator.graph import CONFIG_DIR, load_graph
from tablis_teleop.orchestrator.tc_netem import netem_args

DOCKER = Path(__file__).resolve().parents[2] / "docker"


def _compose():
    return yaml.safe_load((DOCKER / "compose.yaml").read_text())


def test_compose_services_match_the_graph_hosts():
    compose = _compose()
    graph = load_graph("delay_probe")
    hosts = {h.name: h.address.split("/")[0] for h in graph.hosts}
    assert set(compose["services"]) == set(hosts)
    for name, service in compose["services"].items():
        assert service["environment"]["TABLIS_HOST"] == name
        assert service["networks"]["teleop"]["ipv4_address"] == hosts[name]
        assert service["environment"]["TABLIS_MASTER_ADDR"] == hosts["master"]
        assert service["environment"]["TABLIS_SLAVE_ADDR"] == hosts["slave"]
        assert "NET_ADMIN" in service["cap_add"]
    subnet = compose["networks"]["teleop"]["ipam"]["config"][0]["subnet"]
    assert subnet == str(__import__("ipaddress").ip_interface(graph.hosts[0].address).network)


def test_image_uses_official_jazzy_and_the_pinned_setup():
    dockerfile = (DOCKER / "Dockerfile").read_text()
    assert re.search(r"^FROM ros:jazzy", dockerfile, re.M)
    assert "source /opt/ros/jazzy/setup.bash && ./bringup_scripts/setup" in dockerfile
    assert "pip install" not in dockerfile  # versions come only from the pinned requirements
    for line in (DOCKER.parent / "bringup_scripts" / "requirements.txt").read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            assert "==" in line, f"unpinned requirement: {line}"
    assert 'ENTRYPOINT ["/opt/tablis/docker/entrypoint.sh"]' in dockerfile


def test_entrypoint_is_valid_bash():
    result = subprocess.run(["bash", "-n", str(DOCKER / "entrypoint.sh")], capture_output=True,
                            text=True)  # fmt: skip
    assert result.returncode == 0, result.stderr


def test_netem_translation_of_the_shipped_profiles():
    nominal = load_profile(CONFIG_DIR / "netem" / "nominal.yaml")
    args, dropped = netem_args(nominal)
    assert args[:4] == ["netem", "delay", "1ms", "0.2ms"] and "normal" in args
    assert dropped == []
    interference = load_profile(CONFIG_DIR / "netem" / "interference.yaml")
    try:
        netem_args(interference)
    except Exception as exc:
        assert "spikes" in str(exc)
        assert type(exc).__name__ == "ConfigError"
    else:
        raise AssertionError("stalls must not be silently dropped")
    _args, dropped = netem_args(interference, allow_partial=True)
    assert dropped == ["spikes (interference stalls)"]


def test_tc_apply_dry_run_and_errors(tmp_path):
    from tablis_teleop.orchestrator import tc_netem

    code = tc_netem.main(["eth9", "nominal", "--dry-run"])
    assert code == 0
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nbogus: 1\n")
    assert tc_netem.main(["eth9", str(bad), "--dry-run"]) == 2
