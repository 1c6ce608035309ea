"""Malformed graph and params files fail with file, key and value named."""

import textwrap

import numpy as np
import pytest

from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.kinematics.robot_model import load_robot
from tablis_teleop.link_key import write_new_key
from tablis_teleop.orchestrator.graph import available_graphs, load_graph
from tablis_teleop.orchestrator.params import parse_set, resolve_params
from tablis_teleop.orchestrator.run import (
    GATEWAY_MODULE,
    RUN_KEY_NAME,
    RUN_STATE_DIR,
    RunOptions,
    make_plan,
    prepare_run_dir,
)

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
    (f"hosts: {{a: {{address: 10.231.9.1/24, clock_topic: clock}}, b: {{address: 10.231.9.2/24}}}}\n"
     f"nodes: [{{name: a, executable: {PROBER}, host: a}}]\n", "hosts.a.clock_topic",
     "absolute topic name"),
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
    assert err.value.key == "--link" and "has no link" in err.value.reason


def test_two_host_plan_isolates_dds():
    plan = make_plan(RunOptions(graph="delay_probe", link="interference"))
    assert plan.profile.name == "interference"
    for p in plan.nodes:
        assert p.env["FASTDDS_BUILTIN_TRANSPORTS"] == "UDPv4"  # no shared memory across hosts
        # Every node stays on its host; only the gateways' link side crosses.
        assert p.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
        gateway = p.module == GATEWAY_MODULE
        assert (p.env.get("TABLIS_LINK_DISCOVERY_RANGE") == "SUBNET") == gateway, p.name
        if gateway:
            assert p.params["key_file"] == str(plan.run_dir / RUN_KEY_NAME)
    assert {p.name for p in plan.nodes if p.module == GATEWAY_MODULE} == {
        "master_gateway",
        "slave_gateway",
    }
    local = make_plan(RunOptions(graph="delay_probe_local"))
    assert all(p.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST" for p in local.nodes)


def test_link_key_of_two_host_runs(tmp_path):
    # A per-host run must be given the key both machines share, and names the peer for
    # the gateway's unicast discovery only.
    with pytest.raises(ConfigError, match="--key") as err:
        make_plan(RunOptions(graph="delay_probe", only_host="master"))
    assert err.value.key == "--key"
    key = tmp_path / "link.key"
    fingerprint = write_new_key(key)
    plan = make_plan(RunOptions(graph="delay_probe", only_host="master", key=key))
    assert plan.key_fingerprint == fingerprint
    (gateway,) = [p for p in plan.nodes if p.module == GATEWAY_MODULE]
    assert gateway.params["key_file"] == str(key.resolve())
    assert gateway.env["TABLIS_LINK_STATIC_PEERS"] == "10.231.0.2"
    assert all("ROS_STATIC_PEERS" not in p.env for p in plan.nodes)
    key.chmod(0o644)
    with pytest.raises(ConfigError, match="chmod 600"):
        make_plan(RunOptions(graph="delay_probe", key=key))


def test_host_clock_topic_remaps_every_node_and_the_monitor_of_that_host(tmp_path):
    path = _graph(
        tmp_path,
        f"""\
        clock: lockstep
        hosts:
          a: {{address: 10.231.9.1/24, clock_topic: /a/clock}}
          b: {{address: 10.231.9.2/24}}
        nodes:
          - {{name: x, executable: {PROBER}, host: a, remaps: {{/in: /a/in}}}}
          - {{name: y, executable: {PROBER}, host: a, remaps: {{/clock: /own/clock}}}}
          - {{name: z, executable: {PROBER}, host: b}}
        """,
    )
    graph = load_graph(str(path))
    assert graph.clock_topic("a") == "/a/clock" and graph.clock_topic("b") == "/clock"
    plan = make_plan(RunOptions(graph=str(path)))
    remaps = {p.name: p.remaps for p in [*plan.nodes, *plan.monitors]}
    assert remaps["x"] == {"/in": "/a/in", "/clock": "/a/clock"}
    assert remaps["y"] == {"/clock": "/own/clock"}  # the node's own remap wins
    assert remaps["z"] == {}
    assert remaps["graph_monitor_a"] == {"/clock": "/a/clock"}  # counts host a's sim time
    assert remaps["graph_monitor_b"] == {}
    one = make_plan(RunOptions(graph=str(path), only_host="a", addresses=()))
    assert [p.name for p in one.nodes] == ["x", "y"]
    assert one.monitors[0].remaps == {"/clock": "/a/clock"}


def test_bilateral_graphs_give_each_sim_its_own_clock():
    plan = make_plan(RunOptions(graph="bilateral_two_host", link="nominal"))
    by_name = {p.name: p for p in [*plan.nodes, *plan.monitors]}
    master = [p for p in by_name.values() if p.host == "master"]
    slave = [p for p in by_name.values() if p.host == "slave"]
    assert master and slave
    assert all(p.remaps.get("/clock") == "/master/clock" for p in master)
    assert all(p.remaps.get("/clock") == "/slave/clock" for p in slave)
    # Emulated hosts: the link is in sim time, so the graph's pacing is switched off.
    assert by_name["tablis_sim"].params["pace_clock_topic"] == ""
    assert by_name["operator_tracker"].params["source"] == "tablis"
    local = make_plan(RunOptions(graph="bilateral_local"))
    by_name = {p.name: p for p in local.nodes}
    assert by_name["tablis_sim"].params["clock_topic"] == "/master/clock"
    assert by_name["tablis_sim"].params["pace_clock_topic"] == ""  # no pacing: the link's time
    assert by_name["tablis_controller"].remaps == {"/clock": "/master/clock"}
    assert by_name["humanoid_sim"].remaps == {}


def _link_params(plan):
    return {p.name: {k: v for k, v in p.params.items() if k.startswith("lockstep.link_")}
            for p in plan.nodes}  # fmt: skip


def test_emulated_hosts_apply_the_link_in_sim_time_in_the_receiving_stages():
    plan = make_plan(RunOptions(graph="bilateral_two_host", link="nominal", seed=7))
    assert plan.link_time == "sim"
    nominal = str(plan.profile_path)
    assert nominal.endswith("nominal.yaml")
    sim_link = {"lockstep.link_mode": "sim", "lockstep.link_profile": nominal,
                "lockstep.link_seed": 7}  # fmt: skip
    links = _link_params(plan)
    # Every lockstep stage (the receivers of the link's streams among them) gets the run's
    # link; nodes without the lockstep group get nothing.
    # The delay prober takes it too: its probes follow the link in sim time.
    for name in (
        "tablis_controller",
        "operator_tracker",
        "tablis_sim",
        "humanoid_sim",
        "boundary_prober",
    ):
        assert links[name] == sim_link, name
    assert links["teleop_mode"] == {}
    link = plan.to_dict()["link"]
    assert (link["profile"], link["time"], link["seed"]) == ("nominal", "sim", 7)
    assert "receiving stages" in link["applied_by"]
    # The run layer sits under the command line: --set still wins.
    over = make_plan(RunOptions(graph="bilateral_two_host", link="nominal",
                                sets=("tablis_controller.lockstep.link_seed=3",)))  # fmt: skip
    assert _link_params(over)["tablis_controller"]["lockstep.link_seed"] == 3


def test_a_one_host_lockstep_graph_with_a_link_runs_it_in_sim_time():
    plan = make_plan(RunOptions(graph="bilateral_local"))
    assert plan.link_time == "sim" and plan.profile.name == "ideal"  # the graph's default
    delayed = make_plan(RunOptions(graph="bilateral_local", link="nominal"))
    assert delayed.link_time == "sim"
    assert _link_params(delayed)["tablis_controller"]["lockstep.link_profile"].endswith(
        "nominal.yaml"
    )


def test_a_per_host_run_keeps_wall_time_and_pacing(tmp_path):
    write_new_key(tmp_path / "k")
    plan = make_plan(RunOptions(graph="bilateral_two_host", only_host="master", addresses=(),
                                key=tmp_path / "k"))  # fmt: skip
    assert plan.link_time == "wall" and plan.profile is None
    by_name = {p.name: p for p in plan.nodes}
    assert by_name["tablis_sim"].params["pace_clock_topic"] == "/slave/clock"  # the graph's
    assert _link_params(plan)["tablis_controller"] == {"lockstep.link_mode": "wall"}


def test_link_time_of_realtime_and_linkless_graphs():
    emulated = make_plan(RunOptions(graph="delay_probe", link="nominal"))
    assert emulated.link_time == "emulator"  # realtime: the emulator delays in wall time
    assert emulated.to_dict()["link"]["time"] == "emulator"
    plain = make_plan(RunOptions(graph="unilateral"))
    assert plain.link_time == "none" and plain.to_dict()["link"] is None
    assert all(not v for v in _link_params(plain).values())


def test_lockstep_duration_counts_the_slowest_hosts_clock():
    from tablis_teleop.orchestrator.run import _Readiness

    readiness = _Readiness()
    assert readiness.sim_elapsed_s({}) == 0.0
    readiness.on_line("graph_monitor_slave", '{"monitor": {"nodes": [], "outputs_seen": [], '
                      '"sim_time_s": 12.0}}')  # fmt: skip
    readiness.on_line("graph_monitor_master", '{"monitor": {"nodes": [], "outputs_seen": [], '
                      '"sim_time_s": 11.5}}')  # fmt: skip
    assert readiness.sim_elapsed_s({"slave": 2.0, "master": 0.0}) == pytest.approx(10.0)
    assert readiness.sim_elapsed_s({"slave": 0.0, "master": 0.0}) == pytest.approx(11.5)


def test_preflight_stops_the_plan_on_a_malformed_replay_file(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,head_x\n0.0,oops\n")
    with pytest.raises(ConfigError) as err:
        make_plan(RunOptions(graph="unilateral", sets=(
            "operator_tracker.source=replay", f"operator_tracker.replay_file={bad}")))  # fmt: skip
    assert str(bad) in err.value.source, err.value
    assert "line" in str(err.value), err.value


def test_preflight_passes_for_the_shipped_scenarios():
    plan = make_plan(RunOptions(graph="unilateral", scenario="walk_forward"))
    assert any(p.name == "operator_tracker" for p in plan.nodes)


def test_a_robot_without_a_description_is_refused_listing_the_robots():
    for robot in ("nosuch", "../robots/talos"):
        with pytest.raises(ConfigError) as err:
            make_plan(RunOptions(graph="unilateral", robot=robot))
        assert (err.value.source, err.value.key, err.value.value) == (
            "command line",
            "--robot",
            robot,
        )
        assert "robots: g1, romeo, talos" in err.value.reason


@pytest.mark.parametrize("robot", ["talos", "g1"])
def test_the_robot_reaches_every_node_and_the_assist_gets_its_sole_rectangle(robot):
    """--robot NAME: every node with a robot parameter drives NAME.

    The balance assist's sole rectangle is the bounding box of NAME's right sole
    polygon (config/robots/).
    """
    plan = make_plan(RunOptions(graph="unilateral", robot=robot))
    with_robot = [p for p in plan.nodes if "robot" in p.params]
    assert {p.name for p in with_robot} >= {"humanoid_sim", "ik_smoother", "slave_stabilizer"}
    assert {p.params["robot"] for p in with_robot} == {robot}
    sole = np.asarray(load_robot(robot).sole_polygons_m["right_foot"])
    assist = next(p for p in plan.nodes if p.name == "balance_assist").params
    assert [assist[f"balance.sole_{k}"] for k in ("x_min_m", "x_max_m", "y_min_m", "y_max_m")] == [
        sole[:, 0].min(),
        sole[:, 0].max(),
        sole[:, 1].min(),
        sole[:, 1].max(),
    ]


def test_talos_keeps_its_tuned_values_and_its_sole_rectangle():
    """The derived rectangle is the one the Talos layer used to write (x ±0.105, y ±0.065 m)."""
    assist = next(
        p
        for p in make_plan(RunOptions(graph="unilateral", robot="talos")).nodes
        if p.name == "balance_assist"
    ).params
    assert (assist["balance.sole_x_min_m"], assist["balance.sole_x_max_m"]) == (-0.105, 0.105)
    assert (assist["balance.sole_y_min_m"], assist["balance.sole_y_max_m"]) == (-0.065, 0.065)
    assert assist["balance.safe_inset_outer_m"] == 0.04  # config/params/robots/talos.yaml


def test_the_mode_manager_keeps_its_mode_in_the_run_directory(tmp_path):
    plan = make_plan(RunOptions(graph="bilateral_local", run_dir=tmp_path / "run"))
    kept = {p.name: p.params["state_file"] for p in plan.nodes if "state_file" in p.params}
    assert kept == {"teleop_mode": str(tmp_path / "run" / RUN_STATE_DIR / "teleop_mode.json")}
    (mode,) = [n for n in plan.graph.nodes if n.name == "teleop_mode"]
    assert mode.restart.policy == "on-failure"  # restarted, it reads the file back


def test_a_reused_run_directory_loses_the_last_runs_kept_modes(tmp_path):
    stale = tmp_path / RUN_STATE_DIR / "teleop_mode.json"
    stale.parent.mkdir(parents=True)
    stale.write_text('{"state": "ESTOP", "dual_arm": false, "unknown_terrain": false}')
    (tmp_path / "plan.yaml").write_text("kept")
    prepare_run_dir(tmp_path)
    assert not stale.exists() and (tmp_path / "plan.yaml").is_file()
    prepare_run_dir(tmp_path / "new")  # and a new one is made
    assert (tmp_path / "new").is_dir()


def test_a_key_given_twice_in_a_config_file_is_refused(tmp_path):
    from tablis_teleop.orchestrator.graph import CONFIG_DIR, load_yaml

    path = tmp_path / "g1.yaml"
    path.write_text("balance_assist:\n  ros__parameters:\n    a_m: 1\n    a_m: 2\n")
    with pytest.raises(ConfigError) as info:
        load_yaml(path)
    assert (info.value.source, info.value.key) == (str(path), "a_m")
    assert "line 4" in str(info.value)
    for shipped in sorted(CONFIG_DIR.rglob("*.yaml")):  # none of ours has one
        load_yaml(shipped)
