"""``teleop analyze BAG``: metrics.json, figures/*.png and one self-contained report.html.

The report embeds every figure as a base64 PNG, so the single HTML file can
be mailed or archived. It shows the thesis value beside each measured one
that the thesis reports (:data:`metrics.THESIS`), the full metrics table, the
run configuration saved beside the bag (run.yaml), the skipped figures with
their reasons and any read warning (an incomplete bag).
"""

from __future__ import annotations

import base64
import html
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from tablis_teleop.analysis.bags import BagError
from tablis_teleop.analysis.figures import FIGURES, FigureResult, make_figures
from tablis_teleop.analysis.metrics import (
    THESIS,
    attach_motion,
    compute_metrics,
    to_json,
    validate,
)
from tablis_teleop.analysis.recording import Recording, expected_messages, load_recording

CSS = """
body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:13px}
td,th{border:1px solid #ccc;padding:3px 8px;text-align:left}
th{background:#eee} td.num{text-align:right;font-family:monospace}
.warn{background:#fff3cd;border:1px solid #e0c060;padding:.5em 1em}
.skip{color:#777} figure{margin:1.5em 0} img{max-width:100%;border:1px solid #ddd}
pre{background:#f6f6f6;padding:1em;overflow-x:auto;font-size:12px}
"""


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


def _fmt(v: Any) -> str:
    if isinstance(v, bool) or v is None:
        return str(v).lower() if v is not None else "–"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _img(path: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def render_html(rec: Recording, metrics: dict[str, Any], figures: list[FigureResult]) -> str:
    """The report as one HTML document (figures inlined)."""
    e = html.escape
    run = metrics["run"]
    title = f"TABLIS Teleop run: {run.get('graph') or rec.path.name}"
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{e(title)}</title>"
             f"<style>{CSS}</style></head><body><h1>{e(title)}</h1>",
             f"<p>bag <code>{e(str(rec.path))}</code>, hosts {e(', '.join(rec.hosts))}, "
             f"{metrics['bag']['duration_s']:.1f} s; scenario {e(_fmt(run.get('scenario')))}, "
             f"link {e(_fmt(run.get('link')))}. Data: <a href='metrics.json'>metrics.json</a>."
             "</p>"]  # fmt: skip
    if rec.warnings:
        parts.append(
            "<div class='warn'><b>Warnings</b><ul>"
            + "".join(f"<li>{e(w)}</li>" for w in rec.warnings)
            + "</ul></div>"
        )
    parts.append("<h2>Against the thesis</h2><table><tr><th>metric</th><th>measured</th>"
                 "<th>thesis</th><th>source</th></tr>")  # fmt: skip
    for row in metrics["thesis"]:
        parts.append(
            f"<tr><td>{e(row['metric'])}</td><td class='num'>{_fmt(row['measured'])}"
            f"</td><td>{e(row['thesis_text'])}</td><td>{e(row['source'])}</td></tr>"
        )
    parts.append("</table><h2>Figures</h2>")
    for fig in figures:
        if fig.path is not None:
            parts.append(f"<figure><img alt='{e(fig.spec.name)}' src='{_img(fig.path)}'>"
                         f"<figcaption>{e(fig.spec.caption)} (thesis {e(fig.spec.thesis)})"
                         "</figcaption></figure>")  # fmt: skip
    skipped = [f for f in figures if f.skipped]
    if skipped:
        parts.append("<h3>Skipped figures</h3><ul class='skip'>" + "".join(
            f"<li><b>{e(f.spec.name)}</b> ({e(f.spec.thesis)}): {e(f.skipped or '')}</li>"
            for f in skipped) + "</ul>")  # fmt: skip
    thesis = {path: text for path, _v, text, _s in THESIS}
    parts.append("<h2>Metrics</h2><table><tr><th>metric</th><th>value</th><th>thesis</th></tr>")
    for path, text in flatten({k: v for k, v in metrics.items() if k != "thesis"}):
        cls = " class='skip'" if text.startswith("skipped:") else ""
        parts.append(f"<tr{cls}><td>{e(path)}</td><td class='num'>{e(text)}</td>"
                     f"<td>{e(thesis.get(path, ''))}</td></tr>")  # fmt: skip
    parts.append("</table><h2>Run configuration (run.yaml)</h2>")
    run_yaml = _run_yaml_text(rec.path)
    parts.append(f"<pre>{e(run_yaml)}</pre>" if run_yaml else "<p class='skip'>no run.yaml "
                 "beside the bag</p>")  # fmt: skip
    parts.append("</body></html>")
    return "\n".join(parts)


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
    total = expected_messages(bag)  # raises BagError first, before any output is made
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
               TimeElapsedColumn())  # fmt: skip
    read = [0]

    def on_message() -> None:
        read[0] += 1
        progress.advance(task)

    # Transient: a refusal below stays the one line the CLI prints.
    with Progress(*columns, console=console, transient=True) as progress:
        task = progress.add_task("reading bag", total=total or None)
        rec = load_recording(bag, on_message=on_message)
        progress.update(task, total=progress.tasks[task].completed)
        # A cut recording is analysed for what is whole (the report says where it was cut),
        # even when that is nothing; a whole one without a readable message is refused.
        truncated = any("incomplete bag" in w for w in rec.warnings)
        if read[0] == 0 and not truncated:
            raise BagError(f"{bag}: nothing to analyse: no readable message")
        if rec.has("/slave/sensors", 4) and rec.has("/slave/ground_truth", 4):
            fk = progress.add_task("slave forward kinematics", total=1)
            _attach_robot(rec, robot_loader)
            progress.advance(fk)
        metrics = compute_metrics(rec)
        document = json.loads(to_json(metrics))
        validate(document)
        out_dir.mkdir(parents=True, exist_ok=True)
        metrics_path = out_dir / "metrics.json"
        metrics_path.write_text(json.dumps(document, indent=2, ensure_ascii=False))
        figs = progress.add_task("figures", total=len(FIGURES))
        figures = make_figures(rec, out_dir / "figures",
                               on_figure=lambda _spec: progress.advance(figs))  # fmt: skip
        report = out_dir / "report.html"
        report.write_text(render_html(rec, document, figures), encoding="utf-8")
    return AnalysisResult(report, metrics_path, figures, rec.warnings)


def _attach_robot(rec: Recording, robot_loader) -> None:
    from tablis_teleop.core.errors import TeleopError
    from tablis_teleop.core.kinematics.robot_model import load_robot

    name = rec.robot_name or "talos"
    try:
        robot = (robot_loader or load_robot)(name)
    except (TeleopError, OSError, ValueError) as exc:
        rec.motion_reason = f"robot model {name!r} could not be loaded: {exc}"
        return
    attach_motion(rec, robot)
