"""``teleop analyze`` on a real recording made by the orchestrator, end to end.

Round trip: the bag opens with rosbags and with the mcap reader; the report
and a comparison of the bag with a copy of itself render in headless
Chromium (driven over CDP: no exception or console/log error, every figure
decoded and laid out, the metric table has rows), every embedded figure a
real image;
metrics.json validates; a cut bag is analysed with a warning; a missing
path, a file that is not MCAP, a metadata.yaml that does not parse and a
recording with no readable message are refused in one line (exit 2),
writing nothing.
"""

import base64
import io
import json
import re
import shutil

import numpy as np
import pytest
from chromium_cdp import HeadlessChromium, page_facts
from mcap.reader import make_reader
from PIL import Image
from rosbags.highlevel import AnyReader
from system_helpers import run_teleop

from tablis_teleop.analysis.metrics import validate
from tablis_teleop.orchestrator.recorder import project_typestore


def _pixels(png: bytes) -> np.ndarray:
    with Image.open(io.BytesIO(png)) as img:
        assert img.format == "PNG"
        return np.asarray(img.convert("L"), dtype=float)


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp("recording") / "delay"
    proc = run_teleop("run", "--graph", "delay_probe_local", "--duration", "4",
                      "--record", str(path), timeout_s=120)  # fmt: skip
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return path


@pytest.fixture(scope="module")
def analysed(bag):
    proc = run_teleop("analyze", str(bag), timeout_s=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


def test_recording_opens_with_rosbags_and_with_mcap(bag):
    stats = json.loads((bag / "local" / "recording_stats.json").read_text())
    with AnyReader([bag / "local"], default_typestore=project_typestore()) as reader:
        n_rosbags = sum(1 for _ in reader.messages())
        probe = next(reader.messages([c for c in reader.connections
                                      if c.topic == "/delay/completed"]))  # fmt: skip
        assert reader.deserialize(probe[2], probe[0].msgtype).segment in ("master", "slave")
    with (bag / "local" / "local.mcap").open("rb") as f:
        reader = make_reader(f)
        n_mcap = sum(1 for _ in reader.iter_messages())
        assert reader.get_summary().schemas
    assert n_rosbags == n_mcap == stats["total_received"] > 100


def test_analyze_writes_metrics_figures_and_report(bag, analysed):
    out = bag / "analysis"
    assert analysed.stdout.strip().splitlines()[-1] == str((out / "report.html").resolve())
    metrics = json.loads((out / "metrics.json").read_text())
    validate(metrics)
    assert metrics["run"]["graph"] == "delay_probe_local"
    for segment in ("master", "slave"):
        assert metrics["delay"]["segments"][segment]["count"] > 50
    assert metrics["recording"]["complete"] and metrics["falls"]["available"] is False
    assert (out / "figures" / "delay_over_time.png").is_file()
    # the bag has no pipeline topics: the report says which figures were skipped and why
    page = (out / "report.html").read_text()
    assert "<b>com_dcm_psr</b> (Fig 3.4, 3.16): no /slave/balance_state in the bag" in page
    assert "skipped figure com_dcm_psr: no /slave/balance_state in the bag" in analysed.stderr
    assert "Traceback" not in analysed.stderr


def _assert_renders(report, figures_dir) -> dict:
    """Load ``report`` in headless Chromium (CDP): no error, every figure and table shown."""
    with HeadlessChromium() as browser:
        page = browser.open(report.as_uri())
        errors = page.errors()
        facts = page_facts(page)
    assert errors == []
    drawn = sorted(p.stem for p in figures_dir.glob("*.png"))
    assert drawn and sorted(i["alt"] for i in facts["images"]) == drawn
    for img in facts["images"]:
        assert img["naturalWidth"] > 0 and img["naturalHeight"] > 0, img
        assert img["shown"] and img["width"] > 0 and img["height"] > 0, img
    assert facts["tables"]["metrics"]["shown"] and facts["tables"]["metrics"]["rows"] > 10
    assert facts["scripts"] == 0 and facts["external"] == []
    return facts


def test_report_renders_in_headless_chromium(bag, analysed):
    report = bag / "analysis" / "report.html"
    facts = _assert_renders(report, bag / "analysis" / "figures")
    assert facts["title"] == "TABLIS Teleop run: delay_probe_local"
    assert facts["tables"]["run-summary"]["rows"] >= 8 and facts["tables"]["thesis"]["rows"] == 8
    images = re.findall(r"src='data:image/png;base64,([A-Za-z0-9+/=]+)'", report.read_text())
    assert images
    for data in images:
        figure = _pixels(base64.b64decode(data))
        assert figure.size > 0 and figure.std() > 1.0  # a picture, not a blank


def test_compare_report_renders_in_headless_chromium(bag, analysed, tmp_path):
    other = tmp_path / "delay_b"
    shutil.copytree(bag, other, ignore=shutil.ignore_patterns("analysis"))
    out = tmp_path / "cmp"
    proc = run_teleop("analyze", str(bag), str(other), "--out", str(out), timeout_s=180)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.strip().splitlines()[-1] == str((out / "report.html").resolve())
    facts = _assert_renders(out / "report.html", out / "figures")
    assert [i["alt"] for i in facts["images"]] == ["delay"]  # the only signal of this graph
    comparison = json.loads((out / "comparison.json").read_text())
    mean = next(r for r in comparison["rows"] if r["key"] == "delay.segments.slave.mean_ms")
    assert mean["difference"] == 0.0  # the same recording twice


def test_cut_bag_is_analysed_with_a_warning(bag, tmp_path):
    cut = tmp_path / "cut"
    shutil.copytree(bag, cut, ignore=shutil.ignore_patterns("analysis"))
    (cut / "local" / "metadata.yaml").unlink()  # as when the recorder was killed
    mcap = cut / "local" / "local.mcap"
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    proc = run_teleop("analyze", str(cut), "--out", str(tmp_path / "out"), timeout_s=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "warning:" in proc.stderr and "incomplete bag" in proc.stderr
    assert "Traceback" not in proc.stderr
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    validate(metrics)
    assert metrics["recording"]["complete"] is False
    assert "incomplete bag" in (tmp_path / "out" / "report.html").read_text()


@pytest.mark.parametrize("make", ["missing", "empty_dir", "file"])
def test_no_bag_is_a_one_line_error(tmp_path, make):
    path = tmp_path / "nothing"
    if make == "empty_dir":
        path.mkdir()
    elif make == "file":
        path.write_bytes(b"not a bag")
    proc = run_teleop("analyze", str(path), timeout_s=60)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert proc.stderr.startswith(f"teleop analyze: {path}: no")  # "no such", "no rosbag2", "not a"
    assert not (path / "analysis").exists()


def _refused(path, expected: str) -> None:
    proc = run_teleop("analyze", str(path), timeout_s=60)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert expected in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (path / "analysis").exists()


def test_a_file_that_is_not_mcap_is_refused(tmp_path):
    (tmp_path / "x.mcap").write_text("garbage")
    _refused(tmp_path, f"{tmp_path / 'x.mcap'}: not an MCAP file: bad magic")


def test_a_metadata_yaml_that_does_not_parse_is_refused(bag, tmp_path):
    broken = tmp_path / "broken"
    shutil.copytree(bag, broken, ignore=shutil.ignore_patterns("analysis"))
    (broken / "local" / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n")
    _refused(broken, "metadata.yaml does not parse")


def test_a_recording_without_messages_is_refused(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = project_typestore()
    empty = tmp_path / "empty"
    with Writer(empty, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        writer.add_connection(
            "/slave/sensors", "tablis_interfaces/msg/SlaveSensors", typestore=store
        )
    _refused(empty, "nothing to analyse: no readable message")
