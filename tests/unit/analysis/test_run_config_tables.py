"""The run's configuration as tables: summary, link profile fields, parameters off their defaults."""

from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np
import pytest
import synthetic_run as syn

from tablis_teleop.analysis.run_config import (
    ChangedParam,
    changed_params,
    link_name,
    link_rows,
    real_time_factor,
    summary_rows,
    wall_to_sim,
)
from tablis_teleop.analysis.shaping_response import contact_response, run_shapings
from tablis_teleop.core.config import param, require

LINK = {"profile": "interference", "file": "config/netem/interference.yaml", "time": "sim",
        "applied_by": "the receiving stages", "seed": 8,
        "parameters": {"name": "interference", "delay_ms": {"forward": 2.0, "reverse": 3.0},
                       "jitter_ms": 1.5, "loss_pct": 0.0}}  # fmt: skip


@dataclass(frozen=True)
class Inner:
    gain: float = param(1.0, "a gain", lo=0.0)
    names: tuple[str, ...] = param(("a", "b"), "names")


@dataclass(frozen=True)
class FakeConfig:
    rate_hz: float = param(100.0, "rate (Hz)", lo=1.0)
    inner: Inner = field(default_factory=Inner)


@dataclass(frozen=True)
class BrokenDefaults:
    rate_hz: float = param(100.0, "rate (Hz)")

    def __post_init__(self):
        require(self.rate_hz < 50.0, "BrokenDefaults", "rate_hz", self.rate_hz, "too fast")


def _classes(module):
    return {"fake": FakeConfig, "broken": BrokenDefaults}.get(module)


def test_link_profile_is_a_table_of_its_fields_not_a_dict():
    run = {"link": LINK}
    assert link_name(run) == "interference"
    rows = dict(link_rows(run))
    assert rows["delay_ms.forward"] == "2" and rows["delay_ms.reverse"] == "3"
    assert rows["jitter_ms"] == "1.5" and rows["profile"] == "interference"
    assert "name" not in rows and not any("{" in v for v in rows.values())
    assert link_rows({"link": None}) == [] and link_name({"link": None}) == "none (loopback)"


def test_summary_names_graph_robot_time_mode_link_time_and_rtf():
    rows = dict(summary_rows({"graph": "bilateral_local", "robot": "talos", "clock": "lockstep",
                              "link": LINK, "duration_s": 18.0}, 0.0625))  # fmt: skip
    assert rows["graph"] == "bilateral_local" and rows["robot"] == "talos"
    assert rows["time mode"].startswith("lockstep")
    assert rows["link time"].startswith("sim") and rows["link profile"] == "interference"
    assert rows["real-time factor (sim s per wall s)"] == "0.0625"
    assert rows["link seed"] == "8"
    realtime = dict(summary_rows({"clock": "realtime"}, None))
    assert realtime["time mode"].startswith("wall") and realtime["link time"] == "none (no link)"
    assert realtime["real-time factor (sim s per wall s)"] == "–"


def test_changed_params_compare_resolved_values_with_code_defaults():
    run = {"processes": [
        {"name": "a", "module": "fake", "params": {"rate_hz": 100, "use_sim_time": True,
                                                   "inner": {"gain": 2.0, "names": ["a", "b"]}}},
        {"name": "b", "module": "none", "params": {"x": 1}},
        {"name": "c", "module": "broken", "params": {"rate_hz": 10.0}},
    ]}  # fmt: skip
    changed, notes = changed_params(run, _classes)
    assert changed == [ChangedParam("a", "inner.gain", 2.0, 1.0), ChangedParam("b", "x", 1, None),
                       ChangedParam("c", "rate_hz", 10.0, None)]  # fmt: skip
    assert any(n.startswith("b: none has no CONFIG class") for n in notes)
    assert any("c: the defaults of broken.CONFIG do not build" in n for n in notes)


def test_changed_params_of_a_real_node_config():
    changed, notes = changed_params(syn.run_plan())
    assert notes == []
    assert changed == [ChangedParam("tablis_controller", "controller.slave.shaping.mid_gain",
                                    syn.SHAPING_MID_GAIN, 0.0)]  # fmt: skip


def _trace(sim_s, wall_ns):
    sec, nsec = divmod(round(sim_s * 1e9), 1_000_000_000)
    stamp = SimpleNamespace(sec=sec, nanosec=nsec)
    return [SimpleNamespace(sim_stamp=stamp, published_wall_ns=wall_ns, received_wall_ns=0)]


def test_real_time_factor_and_wall_to_sim_from_the_traces():
    traces = {"/t": [_trace(0.01 * k, 10**9 + k * 40_000_000) for k in range(100)]}
    assert real_time_factor(traces) == pytest.approx(0.25)
    to_sim = wall_to_sim(traces)
    assert to_sim(np.array([10**9 + 400_000_000])) == pytest.approx([0.1])
    assert real_time_factor({}) is None and wall_to_sim({}) is None
    frozen = {"/t": [_trace(0.0, 10**9 + k) for k in range(10)]}  # no sim stamps
    assert real_time_factor(frozen) is None and wall_to_sim(frozen) is None


def test_the_shaping_filter_of_the_run_is_found_over_the_code_defaults():
    (found,) = run_shapings(syn.run_plan())
    assert found.process == "tablis_controller" and found.key == "controller.slave.shaping"
    assert found.config.mid_gain == syn.SHAPING_MID_GAIN and found.ratio == pytest.approx(0.2)
    t = np.arange(0.0, 3.0, 1e-3)
    y = contact_response(found, t)
    assert y[t < 0.5].max() == 0.0  # nothing before the contact
    assert abs(y[-1] - 0.2 * found.config.low_gain * 100.0) < 1.0  # static band: ratio x low gain
    assert run_shapings({"processes": [{"name": "x", "module": "fake", "params": {}}]},
                        _classes) == []  # fmt: skip
