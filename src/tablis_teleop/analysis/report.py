"""``teleop analyze BAG``: metrics.json, figures/*.png and one self-contained report.html.

The report embeds every figure as a base64 PNG, so the single HTML file can
be mailed or archived (no script, no external resource). It shows, in order:
any read warning (an incomplete bag); the run configuration as tables
(:mod:`run_config`: graph, robot, time mode, link profile, real-time factor,
the parameters that differ from the code defaults); the thesis comparison with
a verdict per row and the tolerance rule (:mod:`labels`); every metric with a
human label and unit (:mod:`tables`); the figures, then the skipped ones with
their reasons; run.yaml as saved, folded.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from tablis_teleop.analysis import html as H  # noqa: N812 (short: used on every line)
from tablis_teleop.analysis.bags import BagError
from tablis_teleop.analysis.figures import FIGURES, FigureResult, make_figures
from tablis_teleop.analysis.labels import TOLERANCE_RULE, label_for
from tablis_teleop.analysis.metrics import (
    attach_motion,
    compute_metrics,
    to_json,
    validate,
)
from tablis_teleop.analysis.recording import Recording, expected_messages, load_recording
from tablis_teleop.analysis.run_config import (
    changed_params,
    link_name,
    link_rows,
    real_time_factor,
    summary_rows,
)
from tablis_teleop.analysis.tables import MetricRow, metric_rows, thesis_rows
from tablis_teleop.topics import SLAVE_GROUND_TRUTH, SLAVE_SENSORS


@dataclass(frozen=True)
class AnalysisResult:
    """What ``teleop analyze`` wrote."""

    report: Path
    metrics: Path
    figures: list[FigureResult]
    warnings: list[str]


def flatten(metrics: dict[str, Any], prefix: str = "") -> list[tuple[str, str]]:
    """``(dotted path, text)`` rows of every leaf; a skipped entry is one row with its reason."""
    rows: list[tuple[str, str]] = []
    for key, value in metrics.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict) and value.get("available") is False:
            rows.append((path, f"skipped: {value.get('reason', '')}"))
        elif isinstance(value, dict):
            rows.extend(flatten({k: v for k, v in value.items() if k != "available"}, path + "."))
        elif isinstance(value, list) and all(isinstance(v, int | float) for v in value):
            rows.append((path, ", ".join(_fmt(v) for v in value)))
        elif isinstance(value, list):
            rows.append((path, "; ".join(str(v) for v in value) or "(none)"))
        else:
            rows.append((path, _fmt(value)))
    return rows


def _fmt(v: Any) -> str:  # the flat text of flatten(); the report uses html.fmt
    if isinstance(v, bool) or v is None:
        return str(v).lower() if v is not None else "–"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def config_sections(run: dict[str, Any] | None, rtf: float | None) -> list[str]:
    """The run configuration as HTML tables: summary, link profile, changed parameters."""
    parts = ["<h2>Run configuration</h2>"]
    if run is None:
        return [*parts, "<p class='skip'>no run.yaml beside the bag: configuration unknown</p>"]
    parts.append(H.table(("setting", "value"), summary_rows(run, rtf), css_id="run-summary"))
    link = link_rows(run)
    parts.append("<h3>Link profile</h3>" + (H.table(("field", "value"), link, css_id="link")
                 if link else "<p>no link: the hosts talk over loopback</p>"))  # fmt: skip
    changed, notes = changed_params(run)
    parts.append("<h3>Parameters that differ from the code defaults</h3>")
    parts.append(
        "<p class='note'>Resolved values of run.yaml (every layer: params files, graph, robot, "
        "scenario, run options, --set) against each node's CONFIG dataclass defaults; "
        "<i>not in CONFIG</i>: a key the code has no default for.</p>"
    )
    rows = [(c.process, c.key, H.fmt(c.value),
             H.fmt(c.default) if c.default is not None else "not in CONFIG")
            for c in changed]  # fmt: skip
    header = ("process", "parameter", "value", "default")
    parts.append(
        H.table(header, rows, css_id="changed-params")
        if rows
        else "<p>none: every node ran on its code defaults</p>"
    )
    if notes:
        parts.append(H.bullet_list((H.e(n) for n in notes), "note"))
    return parts


def _row_cells(row: MetricRow) -> tuple[str, str, str, str, str]:
    value = f"skipped: {row.skipped}" if row.skipped is not None else H.fmt(row.value)
    return row.label, value, H.unit_text(row.unit), row.thesis_text, row.verdict


def metric_sections(metrics: dict[str, Any]) -> list[str]:
    """The thesis table (with verdicts and the tolerance rule) and the labelled metric table."""
    thesis = thesis_rows(metrics)
    parts = ["<h2>Against the thesis</h2>",
             H.table(("metric", "measured", "unit", "thesis", "verdict"),
                     [_row_cells(r) for r in thesis], numeric=(1,),
                     row_class=[r.verdict.replace(" ", "") for r in thesis],
                     css_id="thesis", titles=[r.key for r in thesis]),
             f"<p class='note'>Verdict rule: {H.e(TOLERANCE_RULE)}</p>"]  # fmt: skip
    rows, classes, titles = [], [], []
    section = None
    for r in metric_rows(metrics):
        if r.section != section:
            section = r.section
            rows.append((label_for(section).text, "", "", "", ""))
            classes.append("section")
            titles.append(section)
        rows.append(_row_cells(r))
        classes.append("skip" if r.skipped is not None else r.verdict.replace(" ", ""))
        titles.append(r.key)
    parts += ["<h2>Metrics</h2><p class='note'>Hover a metric for its key in "
              "<a href='metrics.json'>metrics.json</a>.</p>",
              H.table(("metric", "value", "unit", "thesis", "verdict"), rows, numeric=(1,),
                      row_class=classes, css_id="metrics", titles=titles)]  # fmt: skip
    return parts


def figure_sections(figures: list[FigureResult]) -> list[str]:
    """Every drawn figure inlined with its caption, then the skipped ones with the reason."""
    parts = ["<h2>Figures</h2>"]
    for fig in figures:
        if fig.path is not None:
            parts.append(H.figure(fig.path, fig.spec.name,
                                  f"{fig.spec.caption} (thesis {fig.spec.thesis})"))  # fmt: skip
    skipped = [f for f in figures if f.skipped]
    if skipped:
        parts.append("<h3>Skipped figures</h3>" + H.bullet_list(
            (f"<b>{H.e(f.spec.name)}</b> ({H.e(f.spec.thesis)}): {H.e(f.skipped or '')}"
             for f in skipped), "skip"))  # fmt: skip
    return parts


def render_html(rec: Recording, metrics: dict[str, Any], figures: list[FigureResult]) -> str:
    """The report as one HTML document (figures inlined, no script, no external resource)."""
    e = H.e
    run = metrics["run"]
    title = f"TABLIS Teleop run: {run.get('graph') or rec.path.name}"
    clock = "sim" if run.get("clock") == "lockstep" else "wall"
    parts = [
        f"<p>bag <code>{e(str(rec.path))}</code>, hosts {e(', '.join(rec.hosts))}, "
        f"{metrics['bag']['duration_s']:.1f} s of {clock} time; scenario "
        f"{e(H.fmt(run.get('scenario')))}, link {e(link_name(rec.run_config))}. "
        "Data: <a href='metrics.json'>metrics.json</a>.</p>"
    ]
    if rec.warnings:
        parts.append("<div class='warn'><b>Warnings</b>"
                     + H.bullet_list(e(w) for w in rec.warnings) + "</div>")  # fmt: skip
    parts += config_sections(rec.run_config, real_time_factor(rec.traces))
    parts += metric_sections(metrics)
    parts += figure_sections(figures)
    run_yaml = _run_yaml_text(rec.path)
    if run_yaml:
        parts.append(f"<details><summary>run.yaml as saved</summary><pre>{e(run_yaml)}</pre>"
                     "</details>")  # fmt: skip
    return H.page(title, parts)


def _run_yaml_text(path: Path) -> str | None:
    for candidate in (path / "run.yaml", path.parent / "run.yaml"):
        if candidate.is_file():
            return candidate.read_text()
    return None


def analyze(bag: Path, out_dir: Path | None = None, console: Console | None = None,
            robot_loader=None) -> AnalysisResult:  # fmt: skip
    """Read ``bag``, write ``out_dir`` (default ``bag/analysis``); progress on ``console``.

    ``robot_loader(name)`` returns the robot model for the slave's FK
    (default :func:`~tablis_teleop.core.kinematics.robot_model.load_robot`).
    Raises :class:`~tablis_teleop.analysis.bags.BagError` if ``bag`` is no bag.
    """
    bag = Path(bag)
    out_dir = Path(out_dir) if out_dir is not None else bag / "analysis"
    console = console or Console(stderr=True)
    expected_messages(bag)  # a BagError before the progress display, so it is the only line
    with progress_display(console) as progress:
        rec, document = measure(bag, progress, robot_loader)
        out_dir.mkdir(parents=True, exist_ok=True)
        metrics_path = out_dir / "metrics.json"
        metrics_path.write_text(json.dumps(document, indent=2, ensure_ascii=False))
        figs = progress.add_task("figures", total=len(FIGURES))
        figures = make_figures(rec, out_dir / "figures",
                               on_figure=lambda _spec: progress.advance(figs))  # fmt: skip
        report = out_dir / "report.html"
        report.write_text(render_html(rec, document, figures), encoding="utf-8")
    return AnalysisResult(report, metrics_path, figures, rec.warnings)


def progress_display(console: Console) -> Progress:
    """The transient progress bars of ``teleop analyze`` (a refusal stays one line)."""
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
               TimeElapsedColumn())  # fmt: skip
    return Progress(*columns, console=console, transient=True)


def measure(bag: Path, progress: Progress, robot_loader=None) -> tuple[Recording, dict[str, Any]]:
    """Read ``bag`` (with the slave's FK when it has the topics) and its validated metrics.

    Raises :class:`~tablis_teleop.analysis.bags.BagError` before reading
    anything if ``bag`` is no bag, and for a whole recording without a
    readable message.
    """
    total = expected_messages(bag)  # raises BagError first, before any output is made
    read = [0]
    task = progress.add_task(f"reading {bag.name}", total=total or None)

    def on_message() -> None:
        read[0] += 1
        progress.advance(task)

    rec = load_recording(bag, on_message=on_message)
    progress.update(task, total=progress.tasks[task].completed)
    # A cut recording is analysed for what is whole (the report says where it was cut),
    # even when that is nothing; a whole one without a readable message is refused.
    truncated = any("incomplete bag" in w for w in rec.warnings)
    if read[0] == 0 and not truncated:
        raise BagError(f"{bag}: nothing to analyse: no readable message")
    if rec.has(SLAVE_SENSORS, 4) and rec.has(SLAVE_GROUND_TRUTH, 4):
        fk = progress.add_task("slave forward kinematics", total=1)
        _attach_robot(rec, robot_loader)
        progress.advance(fk)
    document = json.loads(to_json(compute_metrics(rec)))
    validate(document)
    return rec, document


def _attach_robot(rec: Recording, robot_loader) -> None:
    from tablis_teleop.core.errors import TeleopError
    from tablis_teleop.core.kinematics.robot_model import load_robot

    name = rec.robot
    try:
        robot = (robot_loader or load_robot)(name)
    except (TeleopError, OSError, ValueError) as exc:
        rec.motion_reason = f"robot model {name!r} could not be loaded: {exc}"
        return
    attach_motion(rec, robot)
