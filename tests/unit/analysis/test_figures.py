"""Thesis figures: drawn from what the bag has, skipped with a reason otherwise."""

import numpy as np
import pytest
import synthetic_run as syn
from PIL import Image

from tablis_teleop.analysis.figures import FIGURES, delay_series, make_figures
from tablis_teleop.analysis.metrics import attach_motion
from tablis_teleop.analysis.recording import load_recording
from tablis_teleop.core.kinematics.robot_model import load_robot


def _is_informative_png(path) -> bool:
    with Image.open(path) as img:
        pixels = np.asarray(img.convert("L"), dtype=float)
    return img.format == "PNG" and pixels.size > 0 and pixels.std() > 1.0


@pytest.fixture(scope="module")
def robot():
    return load_robot("talos")


def test_every_figure_the_bag_feeds_is_drawn(tmp_path, robot):
    syn.write_run(tmp_path / "run", robot=robot)
    rec = load_recording(tmp_path / "run")
    attach_motion(rec, robot)
    results = {r.spec.name: r for r in make_figures(rec, tmp_path / "figs")}
    assert list(results) == [spec.name for spec in FIGURES]
    drawn = {n for n, r in results.items() if r.path is not None}
    assert drawn == {"com_dcm_psr", "delay_over_time", "feedback_shaping", "master_vs_slave",
                     "foot_force_floor", "hand_forces", "shaping_response"}  # fmt: skip
    for name in drawn:
        assert _is_informative_png(results[name].path), name
    assert results["virtual_floor"].skipped == "no /master/state in the bag"
    assert "no /slave/whole_body_command" in results["command_vs_target"].skipped
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == sorted(
        f"{n}.png" for n in drawn
    )


def test_figures_of_a_bag_without_their_topics_are_skipped_with_reasons(tmp_path):
    syn.write_run(tmp_path / "run", topics=("/delay/completed", "/delay/statistics"))
    results = make_figures(load_recording(tmp_path / "run"), tmp_path / "figs")
    drawn = [r.spec.name for r in results if r.path is not None]
    assert drawn == ["delay_over_time", "shaping_response"]  # the filter comes from run.yaml
    for r in results:
        if r.path is None:
            assert r.skipped and r.skipped.startswith("no "), r.spec.name


def test_slave_side_figures_say_why_without_kinematics(tmp_path, robot):
    syn.write_run(tmp_path / "run")  # sensors without the robot's joints: no FK
    rec = load_recording(tmp_path / "run")
    attach_motion(rec, robot)
    results = {r.spec.name: r for r in make_figures(rec, tmp_path / "figs")}
    assert results["master_vs_slave"].skipped.startswith("no slave end-effector positions: ")
    assert "are not in /slave/sensors" in results["master_vs_slave"].skipped
    assert results["hand_forces"].path is not None  # drawn, internal force panel explains


def test_delay_probes_are_on_the_runs_sim_time_axis(tmp_path):
    syn.write_run(tmp_path / "run")  # wall runs twice as fast as sim (RTF 0.5)
    samples, clock, label = delay_series(load_recording(tmp_path / "run"))
    t = samples["master"].t_s
    assert clock == "wall" and label.startswith("sim time (s)")
    assert t[0] == pytest.approx(0.0, abs=0.02) and t[-1] == pytest.approx(9.99, abs=0.02)
    assert np.all(np.diff(t) >= 0)
    syn.write_run(tmp_path / "probes", topics=("/delay/completed", "/delay/statistics"))
    samples, _clock, label = delay_series(load_recording(tmp_path / "probes"))
    assert label.startswith("wall time from the first probe")  # no traces to map through
    assert samples["slave"].t_s[-1] == pytest.approx(9.99 / syn.RTF, abs=0.05)
