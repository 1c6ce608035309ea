"""``--foxglove``: the live_view node in the plan, and what is refused before anything starts."""

from __future__ import annotations

import socket

import pytest

from tablis_teleop.cli import build_parser
from tablis_teleop.core.errors import ConfigError
from tablis_teleop.orchestrator.live_view import LIVE_VIEW_MODULE, announce
from tablis_teleop.orchestrator.run import RunOptions, make_plan


def _live_view(plan):
    return [p for p in plan.nodes if p.module == LIVE_VIEW_MODULE]


def test_no_live_view_unless_asked():
    assert _live_view(make_plan(RunOptions(graph="unilateral"))) == []


def test_unilateral_gets_a_live_view_without_the_master():
    plan = make_plan(RunOptions(graph="unilateral", foxglove_port=0))
    (view,) = _live_view(plan)
    assert view.name == "live_view" and view.outputs == ()
    assert view.params["port"] > 0 and view.params["robot"] == "talos"  # 0: chosen, free
    assert "show_master" not in view.params
    assert view.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert view.restart.policy == "on-failure"
    assert plan.nodes[-1] is view  # after the graph's own nodes


def test_bilateral_local_shows_the_master_and_takes_sets():
    options = RunOptions(
        graph="bilateral_local",
        foxglove_port=0,
        sets=("live_view.rate_hz=5", "live_view.meshes=false"),
    )
    (view,) = _live_view(make_plan(options))
    assert view.params["show_master"] is True
    assert view.params["rate_hz"] == 5 and view.params["meshes"] is False


def test_a_set_for_the_view_without_the_view_is_refused():
    with pytest.raises(ConfigError, match="unknown node 'live_view'"):
        make_plan(RunOptions(graph="unilateral", sets=("live_view.rate_hz=5",)))


def test_two_host_graphs_are_refused_with_the_reason():
    with pytest.raises(ConfigError, match="bilateral_local") as info:
        make_plan(RunOptions(graph="bilateral_two_host", foxglove_port=8765))
    assert info.value.key == "--foxglove"


@pytest.mark.parametrize("port", [-1, 65536])
def test_a_port_out_of_range_is_refused(port):
    with pytest.raises(ConfigError, match=r"0\.\.65535"):
        make_plan(RunOptions(graph="unilateral", foxglove_port=port))


def test_a_port_in_use_is_refused():
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with pytest.raises(ConfigError, match="in use"):
            make_plan(RunOptions(graph="unilateral", foxglove_port=port))


def test_a_bad_view_parameter_is_refused_at_plan_time():
    with pytest.raises(ConfigError, match="rate_hz"):
        make_plan(RunOptions(graph="unilateral", foxglove_port=0, sets=("live_view.rate_hz=0",)))


@pytest.mark.parametrize(
    ("argv", "port"),
    [([], None), (["--foxglove"], 8765), (["--foxglove", "0"], 0), (["--foxglove", "9001"], 9001)],
)
def test_cli_foxglove_option_on_run_and_demo(argv, port):
    parser = build_parser()
    assert parser.parse_args(["run", "--graph", "unilateral", *argv]).foxglove_port == port
    assert parser.parse_args(["demo", *argv]).foxglove_port == port


@pytest.mark.parametrize(("host", "master"), [("slave", False), ("master", True)])
def test_a_per_host_run_views_its_own_host(tmp_path, host, master):
    from tablis_teleop.link_key import write_new_key

    key = tmp_path / "link.key"
    write_new_key(key)
    plan = make_plan(
        RunOptions(graph="bilateral_two_host", only_host=host, key=key, foxglove_port=0)
    )
    (view,) = _live_view(plan)
    assert view.host == host
    assert view.params.get("show_master", False) is master


def test_the_url_is_announced_before_the_run(capsys):
    plan = make_plan(RunOptions(graph="unilateral", foxglove_port=0))
    announce(plan.nodes)
    port = _live_view(plan)[0].params["port"]
    assert capsys.readouterr().out.startswith(f"live view: ws://127.0.0.1:{port} ")
    announce(make_plan(RunOptions(graph="unilateral")).nodes)
    assert capsys.readouterr().out == ""
