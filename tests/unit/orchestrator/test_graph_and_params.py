"""Malformed graph and params files fail with file, key and value named."""

import textwrap

import pytest

from tablis_teleop.core.errors import ConfigError
from tablis_teleop.orchestrator.graph import available_graphs, load_graph
from tablis_teleop.orchestrator.params import parse_set, resolve_params
from tablis_teleop.orchestrator.run import RunOptions, make_plan

PROBER = "tablis_teleop.nodes.delay_prober"


def _graph(tmp_path, body, name="g.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(body))
    return path


def _expect(path, key, reason):
    with pytest.raises(ConfigError) as err:
        make_plan(RunOptions(graph=str(path)))
    assert err.value.source.endswith(path.name) or str(path) in err.value.source
    assert err.value.key == key, err.value
    assert reason in err.value.reason, err.value
    return err.value


def test_shipped_graphs_load_and_plan():
    assert {"delay_probe", "delay_probe_local"} <= set(available_graphs())
    for name in available_graphs():
        plan = make_plan(RunOptions(graph=name))
        assert plan.nodes
        assert all(m.module.endswith("graph_monitor") for m in plan.monitors)


@pytest.mark.parametrize(("body", "key", "reason"), [
    ("nodes: []\n", "nodes", "at least one node"),
    ("nodez: []\n", "nodez", "unknown key"),
    (f"nodes: [{{name: a, executable: {PROBER}, colour: red}}]\n", "nodes[0].colour", "unknown key"),
    ("nodes: [{name: a, executable: tablis_teleop.nodes.no_such_node}]\n", "nodes[0].executable",
     "no such Python module"),
    (f"nodes: [{{name: 1a, executable: {PROBER}}}]\n", "nodes[0].name", "valid ROS node name"),
    (f"nodes: [{{name: a, executable: {PROBER}}}, {{name: a, executable: {PROBER}}}]\n",
     "nodes[1].name", "duplicate"),
    (f"nodes: [{{name: a, executable: {PROBER}, restart: {{policy: sometimes}}}}]\n",
     "nodes[0].restart.policy", "not one of"),
    (f"nodes: [{{name: a, executable: {PROBER}, params_files: [nope.yaml]}}]\n",
     "nodes[0].params_files[0]", "file not found"),
    (f"clock: sundial\nnodes: [{{name: a, executable: {PROBER}}}]\n", "clock", "not one of"),
    (f"hosts: {{a: {{address: 10.231.9.1/24}}}}\nnodes: [{{name: a, executable: {PROBER}, host: a}}]\n",
     "hosts", "exactly two hosts"),
    (f"hosts: {{a: {{address: 10.231.9.1/24}}, b: {{address: 10.231.9.2/24}}}}\n"
     f"nodes: [{{name: a, executable: {PROBER}, host: c}}]\n", "nodes[0].host", "unknown host"),
    (f"hosts: {{a: {{address: 10.231.9.1}}, b: {{address: 10.231.9.2/24}}}}\n"
     f"nodes: [{{name: a, executable: {PROBER}, host: a}}]\n", "hosts.a.address", "prefix"),
    (f"link: {{profile: nominal}}\nnodes: [{{name: a, executable: {PROBER}}}]\n", "link.profile",
     "needs two hosts"),
])  # fmt: skip
def test_malformed_graph(tmp_path, body, key, reason):
    _expect(_graph(tmp_path, body), key, reason)


def test_invalid_yaml_names_the_line(tmp_path):
    path = _graph(tmp_path, "nodes:\n\t- name: a\n")  # a tab: YAML forbids it
    with pytest.raises(ConfigError) as err:
        make_plan(RunOptions(graph=str(path)))
    assert err.value.key == "line 2" and "invalid YAML" in err.value.reason
    assert "g.yaml" in str(err.value)


def test_unknown_graph_lists_known_ones():
    with pytest.raises(ConfigError) as err:
        make_plan(RunOptions(graph="no_such_graph"))
    assert "delay_probe" in err.value.reason


def test_bad_param_value_names_params_file(tmp_path):
    params = tmp_path / "p.yaml"
    params.write_text("delay_prober:\n  ros__parameters:\n    probe_rate_hz: 5000.0\n")
    path = _graph(
        tmp_path, f"nodes: [{{name: a, executable: {PROBER}, params_files: [{params}]}}]\n"
    )
    with pytest.raises(ConfigError) as err:
        make_plan(RunOptions(graph=str(path)))
    assert err.value.source == str(params)
    assert err.value.key == "a.probe_rate_hz" and err.value.value == 5000.0
    assert "maximum" in err.value.reason


def test_unknown_param_key_in_graph(tmp_path):
    path = _graph(tmp_path, f"nodes: [{{name: a, executable: {PROBER}, params: {{rate: 3}}}}]\n")
    with pytest.raises(ConfigError) as err:
        make_plan(RunOptions(graph=str(path)))
    assert err.value.key == "a.rate" and "unknown key" in err.value.reason
    assert "nodes[a].params" in err.value.source


def test_layers_override_in_order(tmp_path):
    params = tmp_path / "p.yaml"
    params.write_text(
        "/**:\n  ros__parameters: {stats_period_s: 3.0}\n"
        "delay_prober:\n  ros__parameters: {probe_rate_hz: 50.0, loss_timeout_s: 2.0}\n"
    )
    path = _graph(tmp_path, f"nodes: [{{name: a, executable: {PROBER}, params_files: [{params}], "
                  "params: {probe_rate_hz: 20.0}}]\n")  # fmt: skip
    graph = load_graph(str(path))
    resolved = resolve_params(graph, graph.nodes[0], sets=("a.loss_timeout_s=4.5",))
    assert resolved == {"stats_period_s": 3.0, "probe_rate_hz": 20.0, "loss_timeout_s": 4.5}


def test_set_must_target_a_node():
    with pytest.raises(ConfigError) as err:
        make_plan(RunOptions(graph="delay_probe_local", sets=("nobody.x=1",)))
    assert "unknown node" in err.value.reason
    with pytest.raises(ConfigError):
        parse_set("no_equals_sign")
    assert parse_set("a.b.c=[1, 2]") == ("a", "b.c", [1, 2])


def test_bad_link_profile_file(tmp_path):
    bad = tmp_path / "bad_profile.yaml"
    bad.write_text("name: x\ndelay_ms: {forward: -1.0, reverse: 1.0}\n")
    with pytest.raises(ConfigError) as err:
        make_plan(RunOptions(graph="delay_probe", link=str(bad)))
    assert "bad_profile.yaml" in err.value.source


def test_link_on_single_host_graph_is_refused():
    with pytest.raises(ConfigError) as err:
        make_plan(RunOptions(graph="delay_probe_local", link="nominal"))
    assert err.value.key == "--link"


def test_two_host_plan_isolates_dds():
    plan = make_plan(RunOptions(graph="delay_probe", link="interference"))
    assert plan.profile.name == "interference"
    for p in plan.nodes:
        assert p.env["FASTDDS_BUILTIN_TRANSPORTS"] == "UDPv4"  # no shared memory across hosts
        assert p.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"  # inside the namespaces only
    local = make_plan(RunOptions(graph="delay_probe_local"))
    assert all(p.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST" for p in local.nodes)
