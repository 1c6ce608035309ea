"""The self-contained HTML report: figures inlined, thesis beside measured, run.yaml, skips."""

import base64
import html
import json
import re

import pytest
import synthetic_run as syn
from rich.console import Console

from tablis_teleop.analysis.bags import BagError
from tablis_teleop.analysis.metrics import validate
from tablis_teleop.analysis.report import analyze, flatten
from tablis_teleop.core.kinematics.robot_model import load_robot


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    root = tmp_path_factory.mktemp("run")
    syn.write_run(root, robot=load_robot("talos"))
    return root, analyze(root, console=Console(file=open("/dev/null", "w")))


def test_outputs_land_in_bag_analysis(result):
    root, res = result
    assert res.report == root / "analysis" / "report.html"
    assert res.metrics == root / "analysis" / "metrics.json"
    validate(json.loads(res.metrics.read_text()))
    drawn = sorted(f.path.name for f in res.figures if f.path is not None)
    assert sorted(p.name for p in (root / "analysis" / "figures").iterdir()) == drawn
    assert res.warnings == []


def test_report_inlines_every_drawn_figure(result):
    _root, res = result
    page = res.report.read_text()
    images = re.findall(r"src='data:image/png;base64,([A-Za-z0-9+/=]+)'", page)
    drawn = [f for f in res.figures if f.path is not None]
    assert len(images) == len(drawn) >= 6
    for data, fig in zip(images, drawn, strict=True):
        assert base64.b64decode(data) == fig.path.read_bytes()
    assert "src='figures/" not in page and "<link" not in page  # nothing external


def test_report_shows_thesis_values_run_config_and_skips(result):
    _root, res = result
    page = res.report.read_text()
    assert "≈ 0.6 s" in page and "mean ≈ 4 ms" in page and "0.2–0.3 s" in page
    assert "scenario: unit_test" in page  # run.yaml as saved, folded
    assert "<b>virtual_floor</b> (Fig 5.14–5.15): no /master/state in the bag" in page
    assert "<b>ablation</b> (Fig 3.11–3.13): no ablation in a single run" in page


def _table(page: str, css_id: str) -> list[list[str]]:
    body = re.search(rf"<table id='{css_id}'>(.*?)</table>", page, re.S)
    assert body, css_id
    return [[html.unescape(re.sub(r"<[^>]+>", "", c)) for c in
             re.findall(r"<t[dh][^>]*>(.*?)</t[dh]>", row, re.S)]
            for row in re.findall(r"<tr[^>]*>(.*?)</tr>", body.group(1), re.S)]  # fmt: skip


def test_metric_rows_are_labelled_with_units_and_verdicts(result):
    _root, res = result
    page = res.report.read_text()
    rows = _table(page, "metrics")
    assert rows[0] == ["metric", "value", "unit", "thesis", "verdict"]
    by_label = {r[0]: r for r in rows[1:]}
    assert by_label["time of the first fall (sim)"][1:3] == ["8", "s"]
    assert by_label["master segment: mean round trip"][1:] == ["3", "ms", "mean ≈ 3 ms", "within"]
    assert not any(r[0].count(".") >= 2 and " " not in r[0] for r in rows)  # no dotted keys
    thesis = _table(page, "thesis")
    assert len(thesis) == 1 + 8 and all(r[4] for r in thesis[1:])
    assert "Verdict rule: within: inside the thesis range widened by 20 %" in page
    assert "title='falls.fall_time_s'" in page  # the key, as a tooltip


def test_run_configuration_is_tables_with_the_changed_parameter(result):
    _root, res = result
    page = res.report.read_text()
    summary = dict(_table(page, "run-summary")[1:])
    assert summary["graph"] == "synthetic" and summary["robot"] == "talos"
    assert summary["time mode"].startswith("lockstep")
    assert float(summary["real-time factor (sim s per wall s)"]) == pytest.approx(syn.RTF, rel=1e-3)
    assert _table(page, "changed-params")[1:] == [
        ["tablis_controller", "controller.slave.shaping.mid_gain", "0.3", "0"]
    ]
    assert "no link: the hosts talk over loopback" in page


def test_flatten_keeps_skipped_entries_as_one_row_with_the_reason():
    rows = dict(flatten({"a": {"available": True, "x": 1.5, "b": {"available": False,
                                                                   "reason": "no /t"}},
                         "c": [1, 2.0], "d": None}))  # fmt: skip
    assert rows == {"a.x": "1.5", "a.b": "skipped: no /t", "c": "1, 2", "d": "–"}


def test_no_bag_is_a_bag_error(tmp_path):
    with pytest.raises(BagError, match="no such bag"):
        analyze(tmp_path / "missing")
    assert not (tmp_path / "missing").exists()  # nothing written
