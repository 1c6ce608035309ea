"""The self-contained HTML report: figures inlined, thesis beside measured, run.yaml, skips."""

import base64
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
    assert "scenario: unit_test" in page  # run.yaml, verbatim
    assert "<b>virtual_floor</b> (Fig 5.14–5.15): no /master/state in the bag" in page
    assert "falls.fall_time_s" in page


def test_flatten_keeps_skipped_entries_as_one_row_with_the_reason():
    rows = dict(flatten({"a": {"available": True, "x": 1.5, "b": {"available": False,
                                                                   "reason": "no /t"}},
                         "c": [1, 2.0], "d": None}))  # fmt: skip
    assert rows == {"a.x": "1.5", "a.b": "skipped: no /t", "c": "1, 2", "d": "–"}


def test_no_bag_is_a_bag_error(tmp_path):
    with pytest.raises(BagError, match="no such bag"):
        analyze(tmp_path / "missing")
    assert not (tmp_path / "missing").exists()  # nothing written
