"""Two runs side by side: the A/B table (pure) and the comparison report of two recordings."""

import json
import re

import pytest
import synthetic_run as syn
from rich.console import Console

from tablis_teleop.analysis.compare_report import OVERLAYS, compare_runs
from tablis_teleop.analysis.tables import compare_rows

A = {"schema_version": "1.0.0", "run": {"graph": "x"},
     "falls": {"available": True, "fallen": False, "max_torso_tilt_rad": 0.1},
     "delay": {"available": True, "segments": {"slave": {"mean_ms": 4.5, "count": 10}}},
     "thesis": [{"metric": "delay.segments.slave.mean_ms", "measured": 4.5, "thesis_value": 4.0,
                 "thesis_text": "mean ≈ 4 ms", "source": "Fig 5.4"}]}  # fmt: skip
B = {"schema_version": "1.0.0", "run": {"graph": "y"},
     "falls": {"available": False, "reason": "no /slave/ground_truth in the bag"},
     "delay": {"available": True, "segments": {"slave": {"mean_ms": 3.0, "count": 12},
                                               "master": {"mean_ms": 2.0, "count": 12}}}}  # fmt: skip


def test_compare_rows_difference_thesis_and_skips():
    rows = {r.key: r for r in compare_rows(A, B)}
    mean = rows["delay.segments.slave.mean_ms"]
    assert (mean.a, mean.b, mean.difference, mean.unit) == (4.5, 3.0, -1.5, "ms")
    assert mean.label == "slave segment: mean round trip" and mean.thesis_text == "mean ≈ 4 ms"
    assert rows["delay.segments.slave.count"].difference == 2
    only_b = rows["delay.segments.master.mean_ms"]
    assert (only_b.a, only_b.b, only_b.difference) == (None, 2.0, None)
    # B skips the falls section: shown beside each of A's entries, not as an extra row
    tilt = rows["falls.max_torso_tilt_rad"]
    assert tilt.b == "skipped: no /slave/ground_truth in the bag" and tilt.difference is None
    assert "falls" not in rows
    assert rows["falls.fallen"].difference is None  # flags have no difference
    assert not any(k.startswith(("run", "thesis", "schema")) for k in rows)


def test_compare_rows_keep_a_section_both_skip():
    skip = {"falls": {"available": False, "reason": "r"}}
    (row,) = compare_rows(skip, skip)
    assert (row.key, row.a, row.b) == ("falls", "skipped: r", "skipped: r")


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    syn.write_run(root / "full")
    syn.write_run(root / "few", topics=("/operator/targets", "/slave/balance_state",
                                        "/delay/completed", "/delay/statistics"))  # fmt: skip
    return root, compare_runs(root / "full", root / "few",
                              console=Console(file=open("/dev/null", "w")))  # fmt: skip


def test_comparison_lands_in_a_compare_dir_with_one_table_and_overlays(compared):
    root, res = compared
    assert res.report == root / "full" / "compare_few" / "report.html"
    table = json.loads(res.table.read_text())
    assert table["b"] == str(root / "few") and len(table["rows"]) > 50
    drawn = sorted(p.stem for p in res.figures)
    assert drawn == ["balance_margins", "delay", "operator_com"]
    skipped = dict(res.skipped)
    assert set(skipped) | set(drawn) == {o.name for o in OVERLAYS}
    assert skipped["fed_back_force"].startswith("not recorded in B (few)")
    assert "A (full) and B (few)" in skipped["master_feet"]


def test_comparison_page_is_self_contained_with_labels(compared):
    _root, res = compared
    page = res.report.read_text()
    assert len(re.findall(r"src='data:image/png;base64,", page)) == len(res.figures)
    assert "<script" not in page and "src='figures/" not in page and "<link" not in page
    assert "<th>difference (B - A)</th>" in page
    assert "slave segment: mean round trip" in page
    assert ">delay.segments.slave.mean_ms<" not in page  # keys only as tooltips
