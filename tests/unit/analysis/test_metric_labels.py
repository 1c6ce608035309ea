"""Labels and units for every key the report shows; verdicts against the thesis ranges."""

import json

import pytest
import synthetic_run as syn

from tablis_teleop.analysis.labels import (
    PATTERNS,
    THESIS_RANGES,
    UnlabelledMetric,
    label_for,
    thesis_range,
    verdict,
)
from tablis_teleop.analysis.metrics import THESIS, compute_metrics, to_json
from tablis_teleop.analysis.recording import load_recording
from tablis_teleop.analysis.tables import leaves, metric_rows, thesis_rows


@pytest.fixture(scope="module")
def metrics(tmp_path_factory):
    root = tmp_path_factory.mktemp("run")
    syn.write_run(root)
    return json.loads(to_json(compute_metrics(load_recording(root))))


def test_every_shown_key_of_a_real_metrics_document_has_a_label_and_unit(metrics):
    keys = [k for k, _v, _r in leaves(metrics)]
    assert len(keys) > 100
    numeric = {k for k, v, r in leaves(metrics) if isinstance(v, int | float) and r is None
               and not isinstance(v, bool)}  # fmt: skip
    for key in keys:
        label = label_for(key)  # raises UnlabelledMetric
        words = [w for w in label.text.split() if not w.startswith("/")]  # topics keep "_"
        assert label.text and not any("_" in w for w in words), (key, label)
        assert label.text != key
        if key in numeric:
            assert label.unit, f"{key} is a number without a unit"


def test_a_key_without_a_pattern_is_an_error_naming_it():
    with pytest.raises(UnlabelledMetric, match=r"'falls\.new_thing_s' has no label") as err:
        label_for("falls.new_thing_s")
    assert err.value.key == "falls.new_thing_s"
    with pytest.raises(UnlabelledMetric):
        metric_rows({"falls": {"available": True, "new_thing_s": 1.0}})


def test_wildcards_put_the_human_names_of_the_segments_into_the_label():
    label = label_for("tracking.effectors.left_hand.operator_to_actual.lag_s")
    assert (label.text, label.unit) == ("left hand operator → robot: lag", "s")
    label = label_for("latency.topics./slave/sensors.hops.a -> b.p99_ms")
    assert label.text == "/slave/sensors transport a -> b: 99th percentile"
    assert label.unit == "ms"
    assert label_for("recording.link_stats.master.sent").text == "link emulator: master.sent"
    assert label_for("balance.dcm_margin_m.min").unit == "m"
    assert label_for("balance.dcm_margin_m.samples").unit == "count"


def test_every_pattern_is_reachable():
    # a pattern shadowed by a more general one would never be used
    for pattern, text, unit in PATTERNS:
        key = pattern.replace("**", "x.y").replace("*", "some_thing")
        got = label_for(key)
        expect = text.format(*["some thing"] * text.count("{"))
        if "**" in pattern:
            expect = text.format(*["some thing"] * (text.count("{") - 1), "x.y")
        assert (got.text, got.unit) == (expect, unit), pattern


@pytest.mark.parametrize(("measured", "expected"), [
    (None, "no data"), (float("nan"), "no data"), (-0.1, "unclear"), (0.0, "better"),
    (0.159, "better"), (0.161, "within"), (0.25, "within"), (0.36, "within"),
    (0.361, "worse"), (3.0, "worse"),
])  # fmt: skip
def test_verdict_of_a_range_with_twenty_percent_tolerance(measured, expected):
    assert verdict(measured, 0.2, 0.3) == expected


def test_verdict_of_a_single_value_and_a_bad_range():
    assert verdict(4.0, 4.0, 4.0) == "within"
    assert verdict(3.1, 4.0, 4.0) == "better"
    assert verdict(4.9, 4.0, 4.0) == "worse"
    with pytest.raises(ValueError, match=r"\[0.3, 0.2\]"):
        verdict(0.25, 0.3, 0.2)


def test_thesis_ranges_name_thesis_metrics_and_contain_the_value():
    values = {path: value for path, value, _t, _s in THESIS}
    for key, (lo, hi) in THESIS_RANGES.items():
        assert key in values and lo <= values[key] <= hi
    assert thesis_range("delay.segments.slave.mean_ms", 4.0) == (4.0, 4.0)


def test_thesis_rows_carry_labels_and_verdicts(metrics):
    rows = {r.key: r for r in thesis_rows(metrics)}
    assert set(rows) == {path for path, *_ in THESIS}
    master = rows["delay.segments.master.mean_ms"]
    assert (master.label, master.unit, master.verdict) == (
        "master segment: mean round trip",
        "ms",
        "within",
    )  # 3 ms vs ≈ 3 ms
    assert rows["tracking.effectors.com.operator_to_assisted.lag_s"].verdict == "within"  # 0.5
    assert "Fig 5.4" in master.thesis_text
    shown = {r.key: r for r in metric_rows(metrics)}
    assert shown["delay.segments.master.mean_ms"].verdict == "within"
    assert shown["delay.segments.master.p99_ms"].verdict == ""  # no thesis value


def test_empty_sections_of_a_quiet_run_are_labelled():
    quiet = {"latency": {"available": True, "topics": {}},
             "deadlines": {"available": True, "nodes": {}},
             "delay": {"available": True, "time": "wall", "segments": {}},
             "feedback_energy": {"available": True, "band_hz": [1, 10], "limbs": {}},
             "recording": {"complete": True, "warnings": [], "hosts": {}, "link_stats": None},
             "bag": {"messages": {}}}  # fmt: skip
    rows = {r.key: r for r in metric_rows(quiet)}
    assert rows["latency.topics"].value == "(empty)"
    assert rows["deadlines.nodes"].label == "counters per node"
