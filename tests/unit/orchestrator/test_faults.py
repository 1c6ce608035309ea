"""--fault specs and the injector's timing, on stand-in processes (no node starts)."""

from __future__ import annotations

import json
import signal

import pytest

from tablis_teleop.core.errors import ConfigError
from tablis_teleop.orchestrator.faults import (
    Fault,
    FaultInjector,
    check_fault_nodes,
    parse_fault,
)


class FakeProcess:
    def __init__(self, pid: int) -> None:
        self.pid, self.running, self.signals = pid, True, []

    def signal(self, sig: int) -> None:
        self.signals.append(sig)


class Sink:
    def __init__(self) -> None:
        self.lines: list[str] = []

    def info(self, text: str) -> None:
        self.lines.append(text)


def test_specs_parse_with_their_defaults():
    assert parse_fault("kill:ik_smoother@3.5") == Fault("kill", "ik_smoother", 3.5)
    assert parse_fault("freeze:tablis_controller@2") == Fault(
        "freeze", "tablis_controller", 2.0, 1.0
    )
    assert parse_fault("freeze:humanoid_sim@2.5+0.3").hold_s == 0.3
    assert parse_fault(" freeze:a@1+2 ").spec == "freeze:a@1+2"


@pytest.mark.parametrize(
    ("spec", "reason"),
    [
        ("kill:ik", "expected kill:NODE@T"),
        ("pause:ik@1", "kind not one of"),
        ("kill:ik@1+2", "for freeze only"),
        ("freeze:ik@1+0", "within (0, 600]"),
        ("kill:ik@1.2.3", "must be numbers"),
    ],
)
def test_bad_specs_name_the_option_and_the_reason(spec, reason):
    with pytest.raises(ConfigError) as info:
        parse_fault(spec)
    assert "--fault" in str(info.value) and reason in str(info.value) and spec in str(info.value)


def test_an_unknown_node_lists_the_processes():
    with pytest.raises(ConfigError, match=r"no process 'ikk'.*ik_smoother, humanoid_sim"):
        check_fault_nodes([parse_fault("kill:ikk@1")], ["ik_smoother", "humanoid_sim"])


def _injector(faults, lockstep=True):
    procs = {"ik": FakeProcess(11), "ctl": FakeProcess(12)}
    hosts = {"ik": "slave", "ctl": "master"}
    return FaultInjector(faults, procs, hosts, lockstep, Sink()), procs


def test_faults_fire_on_their_own_host_clock_and_a_freeze_ends_after_its_wall_time():
    injector, procs = _injector([parse_fault("freeze:ik@2+0.5"), parse_fault("kill:ctl@1")])
    injector.poll(100.0, {"slave": 1.5, "master": 0.9}, 0.0)
    assert procs["ik"].signals == procs["ctl"].signals == []
    injector.poll(100.1, {"slave": 2.0, "master": 0.95}, 0.0)  # the slave clock is at 2 s
    assert procs["ik"].signals == [signal.SIGSTOP] and procs["ctl"].signals == []
    injector.poll(100.5, {"slave": 2.0, "master": 1.2}, 0.0)
    assert procs["ctl"].signals == [signal.SIGKILL]
    assert procs["ik"].signals == [signal.SIGSTOP]  # 0.4 s of the 0.5 s freeze
    injector.poll(100.6, {"slave": 2.0, "master": 1.2}, 0.0)
    assert procs["ik"].signals == [signal.SIGSTOP, signal.SIGCONT]
    assert [d["clock_s"] for d in injector.done] == [2.0, 1.2]
    assert not injector.pending()


def test_realtime_faults_count_wall_time_from_readiness():
    injector, procs = _injector([parse_fault("kill:ik@3")], lockstep=False)
    injector.poll(50.0, {}, 2.9)
    assert procs["ik"].signals == []
    injector.poll(50.2, {}, 3.1)
    assert procs["ik"].signals == [signal.SIGKILL]


def test_a_stopping_run_continues_its_frozen_processes_and_writes_what_it_did(tmp_path):
    injector, procs = _injector([parse_fault("freeze:ik@1+60"), parse_fault("kill:ctl@9")])
    procs["ik"].running = True
    injector.poll(0.0, {"slave": 1.0, "master": 1.0}, 0.0)
    injector.release()
    assert procs["ik"].signals == [signal.SIGSTOP, signal.SIGCONT]
    injector.write(tmp_path, None)
    body = json.loads((tmp_path / "faults.json").read_text())
    assert [d["node"] for d in body["injected"]] == ["ik"]
    assert [d["node"] for d in body["not_reached"]] == ["ctl"]


def test_a_process_that_is_not_running_is_not_signalled():
    injector, procs = _injector([parse_fault("kill:ik@0")])
    procs["ik"].running = False
    injector.poll(0.0, {"slave": 0.0}, 0.0)
    assert procs["ik"].signals == [] and injector.done[0]["injected"] is False
    assert "not running" in injector.sink.lines[-1]
