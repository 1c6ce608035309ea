"""The rising-frequency ablation (thesis Fig 3.11-3.13) from what ``teleop bench ablation`` writes.

The bench runs the full slave chain in one process (no DDS, so no bag) once
per COM-limit variant. With ``--out DIR`` it writes:

* ``DIR/ablation.json``: one row per variant (fall, last real step, tip
  lifts, touch-down forces, sway; :func:`tablis_teleop.benchmarks.ablation.analyse`)
  with the thesis' expectation;
* ``DIR/ablation_traces.npz``: the per-cycle traces, ``<variant>.<field>``;
* ``DIR/figures/ablation.png`` (:func:`plot_ablation`) and ``DIR/report.html``.

``python -m tablis_teleop.analysis.ablation DIR`` redraws the figure and the
report from those two files without re-running the sims.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from tablis_teleop.analysis import html as H  # noqa: N812 (short: used on every line)

TRACE_FIELDS = ("t_s", "foot_height_m", "assisted_foot_height_m", "foot_fz_n", "com_y_m",
                "input_com_y_m")  # fmt: skip
COLUMNS = (("variant", "COM limit", ""), ("fall_time_s", "fall (sim)", "s"),
           ("fall_input_hz", "input frequency at the fall", "Hz"),
           ("last_step_input_hz", "input frequency of the last real step", "Hz"),
           ("steps", "real steps", "count"), ("tip_lifts", "tip lifts", "count"),
           ("touchdown_fz_max_n", "largest touch-down Fz", "N"),
           ("com_sway_last5s_m", "COM sway, last 5 s", "m"))  # fmt: skip


class AblationFileError(ValueError):
    """An ablation output file is missing or does not hold what the bench writes."""

    def __init__(self, path: Path, reason: str) -> None:
        super().__init__(f"{path}: {reason}")
        self.path, self.reason = path, reason


def traces_to_arrays(traces: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """``{"<variant>.<field>": array}`` of bench traces (``fall_time_s``: NaN for none)."""
    out = {}
    for variant, tr in traces.items():
        for name in TRACE_FIELDS:
            out[f"{variant}.{name}"] = np.asarray(getattr(tr, name), dtype=float)
        fall = tr.fall_time_s
        out[f"{variant}.fall_time_s"] = np.asarray(np.nan if fall is None else fall)
    return out


def _variant_arrays(arrays: Mapping[str, np.ndarray]) -> dict[str, dict[str, np.ndarray]]:
    out: dict[str, dict[str, np.ndarray]] = {}
    for key, value in arrays.items():
        variant, _, name = key.partition(".")
        out.setdefault(variant, {})[name] = np.asarray(value)
    return out


def plot_ablation(arrays: Mapping[str, np.ndarray], path: Path, thesis: Mapping[str, str]) -> None:
    """Per variant: COM y (input, assisted) and foot heights (sim, assisted); foot Fz below."""
    variants = _variant_arrays(arrays)
    n = len(variants)
    fig = Figure(figsize=(10, 4.4 * n))
    grid = fig.add_gridspec(2 * n, 1, height_ratios=[2, 1] * n)
    for i, (variant, tr) in enumerate(variants.items()):
        ax, ax_f = fig.add_subplot(grid[2 * i]), fig.add_subplot(grid[2 * i + 1])
        t, feet = tr["t_s"], tr["foot_height_m"].reshape(-1, 2)
        cmd = tr["assisted_foot_height_m"].reshape(-1, 2)
        ax.plot(t, tr["input_com_y_m"], lw=0.7, color="0.6", label="input COM y")
        ax.plot(t, tr["com_y_m"], lw=0.9, color="k", label="assisted COM y")
        for side, color in ((0, "tab:blue"), (1, "tab:red")):
            name = ("left", "right")[side]
            ax.plot(t, feet[:, side] - feet[0, side], lw=0.8, color=color,
                    label=f"{name} foot z, sim")  # fmt: skip
            if len(cmd) == len(t):
                ax.plot(t, cmd[:, side] - cmd[0, side], lw=0.6, ls=":", color=color,
                        label=f"{name} foot z, assisted")  # fmt: skip
            ax_f.plot(t, tr["foot_fz_n"].reshape(-1, 2)[:, side], lw=0.6, color=color,
                      label=f"{name} Fz")  # fmt: skip
        fall = float(tr.get("fall_time_s", np.nan))
        for a in (ax, ax_f):
            if np.isfinite(fall):
                a.axvline(fall, color="k", ls="--", label="fall")
            a.grid(alpha=0.3)
            a.legend(fontsize=6, loc="upper left", ncol=3)
        ax.set(ylabel="m", ylim=(-0.15, 0.2),
               title=f"COM limit {variant} (thesis: {thesis.get(variant, '?')})")  # fmt: skip
        ax_f.set(ylabel="Fz (N)", xlabel="sim time (s)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)


def render_ablation(rows: list[Mapping[str, Any]], thesis: Mapping[str, str], figure: Path) -> str:
    """The ablation report: the per-variant table with the thesis column, then the figure."""
    header = [f"{text} ({unit})" if unit else text for _k, text, unit in COLUMNS] + ["thesis"]
    body = [[H.fmt(r.get(k)) for k, _t, _u in COLUMNS] + [thesis.get(str(r["variant"]), "")]
            for r in rows]  # fmt: skip
    intro = ("<p>Operator input <code>step_in_place_rising</code>: square-wave COM sway ±0.09 m "
             "with foot lifts, 0.1 → 1.0 Hz; one run of the full slave chain per COM limit "
             "(<code>teleop bench ablation --out DIR</code>).</p>")  # fmt: skip
    numeric = tuple(range(1, len(COLUMNS)))
    caption = "COM and feet per COM limit (thesis Fig 3.11–3.13)"
    parts = [intro, H.table(header, body, numeric=numeric, css_id="metrics"),
             H.figure(figure, "ablation", caption)]  # fmt: skip
    return H.page("TABLIS Teleop: rising-frequency ablation", parts)


def write_ablation(out_dir: Path, rows: list[Mapping[str, Any]], traces: Mapping[str, Any],
                   thesis: Mapping[str, str]) -> Path:  # fmt: skip
    """Write ablation.json, ablation_traces.npz, figures/ablation.png and report.html."""
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "ablation.json").write_text(json.dumps({"rows": list(rows), "thesis": dict(thesis)},
                                                      indent=2))  # fmt: skip
    np.savez_compressed(out_dir / "ablation_traces.npz", **traces_to_arrays(traces))
    return redraw(out_dir)


def redraw(out_dir: Path) -> Path:
    """Figure and report from ``ablation.json`` + ``ablation_traces.npz``; the report's path."""
    table, npz = out_dir / "ablation.json", out_dir / "ablation_traces.npz"
    try:
        data = json.loads(table.read_text())
        rows, thesis = data["rows"], data.get("thesis", {})
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise AblationFileError(table, f"not an ablation table ({exc})") from None
    try:
        with np.load(npz) as f:
            arrays = {k: f[k] for k in f.files}
    except (OSError, ValueError) as exc:
        raise AblationFileError(npz, f"no ablation traces ({exc})") from None
    figure = out_dir / "figures" / "ablation.png"
    plot_ablation(arrays, figure, thesis)
    report = out_dir / "report.html"
    report.write_text(render_ablation(rows, thesis, figure), encoding="utf-8")
    return report


if __name__ == "__main__":
    try:
        print(redraw(Path(sys.argv[1])))
    except (AblationFileError, IndexError) as exc:
        print(f"ablation: {exc or 'usage: python -m tablis_teleop.analysis.ablation DIR'}",
              file=sys.stderr)  # fmt: skip
        raise SystemExit(2) from None
