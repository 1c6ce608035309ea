"""The ablation figure and report from what ``teleop bench ablation --out DIR`` writes."""

import json
from types import SimpleNamespace

import numpy as np
import pytest
from PIL import Image

from tablis_teleop.analysis.ablation import AblationFileError, redraw, write_ablation
from tablis_teleop.benchmarks.ablation import THESIS, VARIANTS


def _trace(fall_time_s):
    t = np.arange(0.0, 4.0, 0.01)
    lift = 0.03 * (np.sin(2 * np.pi * 0.5 * t) > 0.5)
    feet = np.stack([lift, lift[::-1]], axis=1)
    return SimpleNamespace(t_s=t, foot_height_m=feet, assisted_foot_height_m=feet,
                           foot_fz_n=600.0 - 1e4 * feet, com_y_m=0.05 * np.sin(t),
                           input_com_y_m=0.09 * np.sign(np.sin(t)), fall_time_s=fall_time_s)  # fmt: skip


def _row(variant, fell):
    return {"variant": variant, "fell": fell, "fall_time_s": 2.5 if fell else None,
            "fall_input_hz": 0.4 if fell else None, "last_step_input_hz": 0.3, "steps": 4,
            "tip_lifts": 1, "com_sway_last5s_m": 0.1, "touchdown_fz_max_n": 900.0}  # fmt: skip


def test_bench_output_gives_a_table_figure_and_report_that_redraw(tmp_path):
    traces = {v: _trace(2.5 if v != "dcm_ccm_lpf" else None) for v in VARIANTS}
    rows = [_row(v, v != "dcm_ccm_lpf") for v in VARIANTS]
    report = write_ablation(tmp_path, rows, traces, THESIS)
    assert report == tmp_path / "report.html"
    assert json.loads((tmp_path / "ablation.json").read_text())["rows"] == rows
    with Image.open(tmp_path / "figures" / "ablation.png") as img:
        assert img.size[1] > 3 * 400 and np.asarray(img.convert("L")).std() > 1.0
    page = report.read_text()
    assert page.count("<tr>") == 1 + len(VARIANTS)
    assert THESIS["lpf_only"] in page and "data:image/png;base64," in page
    (tmp_path / "report.html").unlink()
    assert redraw(tmp_path).is_file()  # from the two files alone


def test_missing_or_bad_bench_files_name_the_file(tmp_path):
    with pytest.raises(AblationFileError, match=r"ablation\.json: not an ablation table"):
        redraw(tmp_path)
    (tmp_path / "ablation.json").write_text(json.dumps({"rows": []}))
    with pytest.raises(AblationFileError, match=r"ablation_traces\.npz: no ablation traces") as err:
        redraw(tmp_path)
    assert err.value.path == tmp_path / "ablation_traces.npz"
