"""The reports as a reader's browser shows them: headless Chromium over CDP, no DDS needed.

The recordings are written with the project's own recorder (the synthetic
run of tests/unit/analysis: every analysed topic, FK-able sensors, a shaping
filter in run.yaml), analysed through the ``teleop analyze`` command line,
one run and two side by side, and each report is loaded in Chromium: no
uncaught exception, console error or log error; every figure decoded
(naturalWidth > 0) and laid out with a non-zero box; the metric table has
rows. So does the report of `teleop bench ablation --out DIR` (not a bag).
The checker itself is shown to fail on a page that is broken.
"""

import sys
from pathlib import Path

import pytest
from chromium_cdp import HeadlessChromium, page_facts
from system_helpers import run_teleop

from tablis_teleop.analysis.figures import FIGURES

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "unit" / "analysis"))
import synthetic_run as syn

from tablis_teleop.core.kinematics.robot_model import load_robot


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    syn.write_run(root / "full", robot=load_robot("talos"))
    syn.write_run(root / "few", topics=("/operator/targets", "/slave/balance_state",
                                        "/delay/completed", "/delay/statistics"))  # fmt: skip
    return root


@pytest.fixture(scope="module")
def browser():
    with HeadlessChromium() as b:
        yield b


def _assert_renders(browser, report: Path, min_figures: int) -> dict:
    page = browser.open(report.as_uri())
    assert page.errors() == []
    facts = page_facts(page)
    assert len(facts["images"]) >= min_figures, facts["images"]
    for img in facts["images"]:
        assert img["naturalWidth"] > 0 and img["naturalHeight"] > 0, img
        assert img["shown"] and img["width"] > 100 and img["height"] > 50, img
    assert facts["tables"]["metrics"]["shown"] and facts["tables"]["metrics"]["rows"] > 50
    assert facts["scripts"] == 0 and facts["external"] == []
    return facts


def test_single_run_report_renders_with_every_figure_and_table(runs, browser):
    proc = run_teleop("analyze", str(runs / "full"), timeout_s=180)
    assert proc.returncode == 0, proc.stderr[-3000:]
    report = Path(proc.stdout.strip().splitlines()[-1])
    skipped = proc.stderr.count("skipped figure ")
    assert skipped == 3, proc.stderr  # command_vs_target, virtual_floor, ablation (a bench)
    facts = _assert_renders(browser, report, min_figures=len(FIGURES) - skipped)
    assert facts["title"] == "TABLIS Teleop run: synthetic"
    assert {i["alt"] for i in facts["images"]} >= {"delay_over_time", "shaping_response",
                                                   "master_vs_slave"}  # fmt: skip
    for table in ("run-summary", "changed-params", "thesis"):
        assert facts["tables"][table]["shown"] and facts["tables"][table]["rows"] > 0, table


def test_comparison_report_renders(runs, browser):
    out = runs / "cmp"
    proc = run_teleop("analyze", str(runs / "full"), str(runs / "few"), "--out", str(out),
                      timeout_s=180)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.strip().splitlines()[-1] == str((out / "report.html").resolve())
    assert "skipped figure master_feet: not recorded in A (full) and B (few)" in proc.stderr
    facts = _assert_renders(browser, out / "report.html", min_figures=3)
    assert facts["title"] == "TABLIS Teleop: A (full) vs B (few)"
    assert facts["tables"]["configurations"]["rows"] >= 8


def test_default_compare_dir_and_a_third_bag_is_refused(runs):
    proc = run_teleop("analyze", str(runs / "few"), str(runs / "full"), timeout_s=180)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (runs / "few" / "compare_full" / "report.html").is_file()
    proc = run_teleop("analyze", str(runs / "few"), str(runs / "full"), str(runs / "few"))
    assert proc.returncode == 2 and "one bag, or two to compare (got 3)" in proc.stderr
    proc = run_teleop("analyze", str(runs / "few"), str(runs / "missing"))
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr


def test_the_checker_sees_a_broken_page(browser, tmp_path):
    broken = tmp_path / "broken.html"
    broken.write_text("<!DOCTYPE html><html><body><table id='metrics'></table>"
                      "<img alt='cut' src='data:image/png;base64,iVBORw0KGgo='>"
                      "<script>console.error('boom'); null.x;</script></body></html>")  # fmt: skip
    page = browser.open(broken.as_uri())
    errors = page.errors()
    assert any(e.startswith("console.error: boom") for e in errors), errors
    assert any(e.startswith("exception:") for e in errors), errors
    facts = page_facts(page)
    assert facts["images"][0]["naturalWidth"] == 0 and facts["tables"]["metrics"]["rows"] == -1
    assert facts["scripts"] == 1


def test_ablation_bench_output_renders(browser, tmp_path):
    out = tmp_path / "ablation"
    proc = run_teleop("bench", "ablation", "--variant", "none", "--duration-s", "3",
                      "--out", str(out), timeout_s=300)  # fmt: skip
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert f"report: {out / 'report.html'}" in proc.stdout
    page = browser.open((out / "report.html").as_uri())
    assert page.errors() == []
    facts = page_facts(page)
    assert facts["tables"]["metrics"]["rows"] == 1
    (img,) = facts["images"]
    assert img["alt"] == "ablation" and img["naturalWidth"] > 0 and img["shown"]
