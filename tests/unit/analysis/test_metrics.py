"""Metrics of a synthetic run with known answers; schema; missing topics; a cut bag."""

import json

import jsonschema
import numpy as np
import pytest
import synthetic_run as syn

from tablis_teleop.analysis.metrics import (
    attach_motion,
    band_energy,
    compute_metrics,
    internal_force_n,
    load_schema,
    to_json,
    validate,
)
from tablis_teleop.analysis.recording import load_recording
from tablis_teleop.core.kinematics.robot_model import load_robot


@pytest.fixture(scope="module")
def robot():
    return load_robot("talos")


@pytest.fixture(scope="module")
def metrics(tmp_path_factory):
    root = tmp_path_factory.mktemp("run")
    syn.write_run(root)
    return json.loads(to_json(compute_metrics(load_recording(root))))


def test_falls_and_margins(metrics):
    falls = metrics["falls"]
    assert falls["fallen"] and falls["fall_time_s"] == pytest.approx(syn.FALL_TIME_S)
    assert falls["fall_reason"] == 2  # FALL_TILT
    b = metrics["balance"]
    assert b["zmp_ref_margin_m"]["min"] == pytest.approx(syn.ZMP_MARGIN_M, abs=1e-6)
    assert b["dcm_margin_m"]["fraction_outside"] == pytest.approx(0.8, abs=0.01)
    assert b["ccm_margin_m"]["fraction_outside"] == 0.0
    # no valid measured ZMP: no numbers rather than zeros
    assert b["zmp_measured_margin_m"]["samples"] == 0 and b["zmp_measured_margin_m"]["min"] is None


def test_tracking_lag_per_effector(metrics):
    eff = metrics["tracking"]["effectors"]
    for key in ("com", "left_hand", "right_hand"):
        entry = eff[key]["operator_to_assisted"]
        assert entry["lag_s"] == pytest.approx(syn.LAG_S, abs=0.011), key
        assert entry["rms_error_m"] < 0.1 * entry["rms_error_unshifted_m"], key
    assert eff["left_foot"]["operator_to_assisted"] == {
        "available": False, "reason": "the reference does not move (RMS < 0.1 mm)"
    }  # fmt: skip
    # no robot model attached: no FK, so the robot's hands are unknown
    assert eff["left_hand"]["operator_to_actual"]["available"] is False
    assert metrics["foot_height"]["available"] is False


def test_internal_force_feedback_energy_latency_counters(metrics):
    f = metrics["internal_force"]
    assert f["axis_source"] == "/slave/assisted_targets"
    assert f["min_n"] == pytest.approx(syn.INTERNAL_N) and f["max_n"] == pytest.approx(
        syn.INTERNAL_N
    )
    limbs = metrics["feedback_energy"]["limbs"]
    left, right = limbs["left_hand"]["shaped"], limbs["right_hand"]["shaped"]
    assert left["band_power_n2"] == pytest.approx(syn.BAND_AMPLITUDE_N**2 / 2, rel=0.05)
    assert left["fraction"] > 0.95 and right["fraction"] < 0.01
    assert limbs["left_foot"]["shaped"]["available"] is False  # limb not in HapticState
    lat = metrics["latency"]["topics"]["/slave/sensors"]
    assert lat["hops"]["operator_tracker -> balance_assist"]["p50_ms"] == pytest.approx(1.0)
    assert lat["hops"]["balance_assist -> humanoid_sim"]["p99_ms"] == pytest.approx(2.0)
    assert lat["stages"]["humanoid_sim"]["p50_ms"] == pytest.approx(1.0)
    (chain,) = lat["end_to_end"].values()
    assert chain["p50_ms"] == pytest.approx(5.0)
    nodes = metrics["deadlines"]["nodes"]
    assert nodes["humanoid_sim"]["command_timeouts"] == 3
    assert nodes["tablis_controller"]["feedback_stale_cycles"] == 100
    seg = metrics["delay"]["segments"]
    assert seg["master"]["mean_ms"] == pytest.approx(3.0) and seg["slave"][
        "p99_ms"
    ] == pytest.approx(4.0)
    rec = metrics["recording"]
    assert rec["complete"] and rec["hosts"]["local"]["lost_by_topic"] == {"/slave/sensors": 7}


def test_thesis_values_sit_beside_the_measured_ones(metrics):
    rows = {r["metric"]: r for r in metrics["thesis"]}
    com = rows["tracking.effectors.com.operator_to_assisted.lag_s"]
    assert com["thesis_value"] == 0.6 and com["measured"] == pytest.approx(syn.LAG_S, abs=0.011)
    assert rows["delay.segments.slave.mean_ms"]["measured"] == pytest.approx(4.0)
    assert rows["foot_height.left_foot.lag_s"]["measured"] is None  # no FK here


def test_document_follows_the_schema_and_the_schema_catches_changes(metrics):
    jsonschema.Draft202012Validator.check_schema(load_schema())
    validate(metrics)
    broken = json.loads(json.dumps(metrics))
    broken["schema_version"] = "0.9"
    with pytest.raises(jsonschema.ValidationError):
        validate(broken)
    broken = json.loads(json.dumps(metrics))
    del broken["falls"]["fallen"]
    with pytest.raises(jsonschema.ValidationError):
        validate(broken)
    broken = json.loads(json.dumps(metrics))
    broken["balance"] = {"available": False}  # a skipped section must say why
    with pytest.raises(jsonschema.ValidationError):
        validate(broken)


def test_forward_kinematics_feeds_the_robot_side(tmp_path, robot):
    syn.write_run(tmp_path, robot=robot)
    rec = load_recording(tmp_path)
    attach_motion(rec, robot)
    assert rec.motion is not None
    m = json.loads(to_json(compute_metrics(rec)))
    validate(m)
    assert m["internal_force"]["axis_source"] == "FK of /slave/sensors"
    hand = m["tracking"]["effectors"]["left_hand"]
    assert hand["operator_to_actual"]["available"] is True  # the robot holds still: an error
    assert hand["operator_to_actual"]["rms_error_m"] > 0.01
    foot = m["foot_height"]["right_foot"]
    assert foot["target_rise_m"] == pytest.approx(0.05, abs=1e-3)
    assert foot["reached_rise_m"] == pytest.approx(0.0, abs=1e-6)


def test_fk_needs_the_robots_joints(tmp_path, robot):
    syn.write_run(tmp_path)  # sensors carry one dummy joint
    rec = load_recording(tmp_path)
    attach_motion(rec, robot)
    assert rec.motion is None and "are not in /slave/sensors" in rec.motion_reason


def test_missing_topics_give_reasons_and_still_validate(tmp_path):
    syn.write_run(tmp_path, topics=("/delay/completed", "/delay/statistics"))
    m = json.loads(to_json(compute_metrics(load_recording(tmp_path))))
    validate(m)
    assert m["delay"]["available"]
    for key in ("falls", "balance", "tracking", "foot_height", "internal_force",
                "feedback_energy", "latency", "deadlines"):  # fmt: skip
        assert m[key]["available"] is False and m[key]["reason"].startswith("no "), key
    assert m["falls"]["reason"] == "no /slave/ground_truth in the bag"


def test_cut_bag_is_read_up_to_its_last_complete_chunk(tmp_path):
    rec = syn.write_run(tmp_path, close=False)
    rec._writer.close()  # flush, then cut as a SIGKILL would (no metadata.yaml, no summary)
    (tmp_path / "local" / "metadata.yaml").unlink()
    mcap = tmp_path / "local" / "local.mcap"
    data = mcap.read_bytes()
    mcap.write_bytes(data[: int(len(data) * 0.7)])
    recording = load_recording(tmp_path)
    assert len(recording.warnings) == 1 and "incomplete bag" in recording.warnings[0]
    n = len(recording.series["/operator/targets"]["t_s"])
    assert 100 < n < int(syn.DURATION_S * syn.RATE_HZ)
    m = json.loads(to_json(compute_metrics(recording)))
    validate(m)
    assert m["recording"]["complete"] is False
    assert m["recording"]["hosts"]["local"]["stats_file"] is False
    assert m["falls"]["available"]


def test_internal_force_is_the_squeeze_both_hands_agree_on():
    p_l, p_r = np.array([[0.0, 0.2, 1.0]] * 3), np.array([[0.0, -0.2, 1.0]] * 3)
    # squeeze (left pushed +y, away from the right hand), pull apart, and a net push
    f_l = np.array([[0.0, 20.0, 0.0], [0.0, -10.0, 0.0], [0.0, 30.0, 0.0]])
    f_r = np.array([[0.0, -15.0, 0.0], [0.0, 12.0, 0.0], [0.0, 30.0, 0.0]])
    np.testing.assert_allclose(internal_force_n(p_l, p_r, f_l, f_r), [15.0, -12.0, -30.0])


def test_band_energy_refuses_what_it_cannot_resolve():
    t = np.arange(0.0, 10.0, 0.1)  # 10 Hz: Nyquist 5 Hz < band top
    with pytest.raises(ValueError, match="cannot resolve"):
        band_energy(t, np.sin(t))
    with pytest.raises(ValueError, match="shorter than"):
        band_energy(np.arange(0.0, 1.0, 0.01), np.zeros(100))
    with pytest.raises(ValueError, match="finite samples"):
        band_energy(np.arange(10.0), np.full(10, np.nan))


def test_a_topic_both_hosts_recorded_is_counted_once(tmp_path):
    syn.write_run(tmp_path, host="slave")
    syn.write_run(tmp_path, topics=("/delay/completed", "/delay/statistics"), host="master")
    rec = load_recording(tmp_path)
    assert rec.hosts == ["master", "slave"]
    m = json.loads(to_json(compute_metrics(rec)))
    assert m["delay"]["segments"]["slave"]["count"] == int(syn.DURATION_S * syn.RATE_HZ)
    assert m["bag"]["messages"]["/delay/statistics"] == 2 * int(syn.DURATION_S)
    assert m["falls"]["fallen"]  # the slave-only topics are there too
    t = rec.col("/slave/sensors", "t_s")
    assert np.all(np.diff(t) > 0)


def test_a_broken_run_yaml_is_a_warning(tmp_path):
    syn.write_run(tmp_path, topics=("/delay/completed",))
    (tmp_path / "run.yaml").write_text("graph: [unclosed\n")
    rec = load_recording(tmp_path)
    assert rec.run_config is None
    assert len(rec.warnings) == 1 and "not readable YAML" in rec.warnings[0]
    validate(json.loads(to_json(compute_metrics(rec))))
