"""``teleop analyze A B``: two runs side by side in one self-contained report.

One table of every metric either run has (label, unit, A, B, difference
B - A, thesis; :func:`tables.compare_rows`), the two configurations side by
side, and overlaid figures for the signals both runs recorded
(:data:`OVERLAYS`); an overlay whose signals one run lacks is listed as
skipped with the reason. Written to ``A/compare_<name of B>/`` unless
``out_dir`` is given: ``comparison.json`` (the table rows), ``figures/*.png``
and ``report.html``.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from rich.console import Console

from tablis_teleop.analysis import html as H  # noqa: N812 (short: used on every line)
from tablis_teleop.analysis.figures import delay_series
from tablis_teleop.analysis.recording import Recording, expected_messages
from tablis_teleop.analysis.report import measure, progress_display
from tablis_teleop.analysis.run_config import real_time_factor, summary_rows
from tablis_teleop.analysis.tables import CompareRow, compare_rows
from tablis_teleop.topics import (
    MASTER_HAPTIC_STATE,
    MASTER_STATE,
    OPERATOR_TARGETS,
    SLAVE_BALANCE_STATE,
)

# A signal: (time s, values) of a recording, or None when it does not have it.
Signal = Callable[[Recording], "tuple[np.ndarray, np.ndarray] | None"]


def topic_signal(topic: str, column: str, component: int | None = None) -> Signal:
    """``column`` of ``topic`` (one component, or the vector norm when ``component`` is None)."""

    def get(rec: Recording) -> tuple[np.ndarray, np.ndarray] | None:
        if not rec.has(topic, 2) or column not in rec.series[topic]:
            return None
        v = rec.col(topic, column)
        if v.ndim > 1:
            v = v[:, component] if component is not None else np.linalg.norm(v, axis=1)
        return rec.col(topic, "t_s"), v

    return get


def motion_signal(frame: str, component: int) -> Signal:
    """One coordinate of a slave end effector from the FK (``rec.motion``)."""

    def get(rec: Recording) -> tuple[np.ndarray, np.ndarray] | None:
        if rec.motion is None:
            return None
        return rec.motion.t_s, rec.motion.frames_m[frame][:, component]

    return get


def delay_signal(segment: str) -> Signal:
    """Round trip (ms) of one delay-prober segment on the run's time axis."""

    def get(rec: Recording) -> tuple[np.ndarray, np.ndarray] | None:
        s = delay_series(rec)[0].get(segment)
        return (s.t_s, s.rtt_s * 1e3) if s is not None and len(s.t_s) >= 2 else None

    return get


@dataclass(frozen=True)
class Overlay:
    """One overlaid figure: named panels, each one signal of both runs."""

    name: str
    caption: str
    panels: tuple[tuple[str, str, Signal], ...]  # (title, y label with unit, signal)


OVERLAYS = (
    Overlay("operator_com", "Operator COM target", (
        ("COM x", "x (m)", topic_signal(OPERATOR_TARGETS, "com", 0)),
        ("COM y", "y (m)", topic_signal(OPERATOR_TARGETS, "com", 1)))),
    Overlay("balance_margins", "DCM and CCM margins inside the PSR (> 0 inside)", (
        ("extended DCM margin", "margin (m)", topic_signal(SLAVE_BALANCE_STATE,
                                                           "dcm_margin_m")),
        ("CCM margin", "margin (m)", topic_signal(SLAVE_BALANCE_STATE, "ccm_margin_m")))),
    Overlay("slave_feet", "Slave foot heights (FK)", (
        ("left foot z", "z (m)", motion_signal("left_foot", 2)),
        ("right foot z", "z (m)", motion_signal("right_foot", 2)))),
    Overlay("fed_back_force", "Shaped fed-back hand force |f_slave|", (
        ("left hand", "force (N)", topic_signal(MASTER_HAPTIC_STATE, "left_hand_f_slave_n")),
        ("right hand", "force (N)",
         topic_signal(MASTER_HAPTIC_STATE, "right_hand_f_slave_n")))),
    Overlay("master_feet", "Master feet on the virtual floor", (
        ("left foot z", "z (m)", topic_signal(MASTER_STATE, "left_foot", 2)),
        ("right foot z", "z (m)", topic_signal(MASTER_STATE, "right_foot", 2)))),
    Overlay("delay", "Delay-prober round trip", (
        ("master segment", "round trip (ms)", delay_signal("master")),
        ("slave segment", "round trip (ms)", delay_signal("slave")))),
)  # fmt: skip


@dataclass(frozen=True)
class CompareResult:
    """What ``teleop analyze A B`` wrote; ``skipped`` is (overlay name, reason)."""

    report: Path
    table: Path
    figures: list[Path]
    skipped: list[tuple[str, str]]
    warnings: list[str]


def draw_overlay(overlay: Overlay, recs: dict[str, Recording], path: Path) -> str | None:
    """Draw ``overlay`` for the runs in ``recs`` (label -> run); the skip reason, or None."""
    present = [(title, unit, sig, {n: sig(r) for n, r in recs.items()})
               for title, unit, sig in overlay.panels]  # fmt: skip
    both = [p for p in present if all(v is not None for v in p[3].values())]
    if not both:
        lacking = sorted({n for p in present for n, v in p[3].items() if v is None})
        return f"not recorded in {' and '.join(lacking)} ({overlay.caption})"
    fig = Figure(figsize=(10, 2.6 * len(both)))
    axis = "sim time (s)" if all(_lockstep(r) for r in recs.values()) else "time (s)"
    for i, (title, unit, _sig, series) in enumerate(both):
        ax = fig.add_subplot(len(both), 1, i + 1)
        for (name, (t, v)), style in zip(series.items(), ("C0-", "C3--"), strict=False):
            ax.plot(t, v, style, lw=1, label=name)
        ax.set(xlabel=axis, ylabel=unit, title=title)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    return None


def _lockstep(rec: Recording) -> bool:
    return (rec.run_config or {}).get("clock") == "lockstep"


def _cell(v: object) -> str:
    return H.fmt(v) if v is not None else "–"


def render_compare(names: tuple[str, str], recs: tuple[Recording, Recording],
                   rows: list[CompareRow], figures: list[tuple[Overlay, Path]],
                   skipped: list[tuple[str, str]]) -> str:  # fmt: skip
    """The comparison page: configurations, the metric table, overlays, skipped overlays."""
    a, b = names
    parts = [f"<p>A: <code>{H.e(str(recs[0].path))}</code><br>"
             f"B: <code>{H.e(str(recs[1].path))}</code></p>"]  # fmt: skip
    for label, rec in zip(names, recs, strict=True):
        if rec.warnings:
            parts.append(f"<div class='warn'><b>Warnings ({H.e(label)})</b>"
                         + H.bullet_list(H.e(w) for w in rec.warnings) + "</div>")  # fmt: skip
    conf_a = summary_rows(recs[0].run_config, real_time_factor(recs[0].traces))
    conf_b = dict(summary_rows(recs[1].run_config, real_time_factor(recs[1].traces)))
    parts += ["<h2>Configurations</h2>",
              H.table(("setting", a, b), [(k, v, conf_b.get(k, "–")) for k, v in conf_a],
                      css_id="configurations")]  # fmt: skip
    parts += ["<h2>Metrics</h2><p class='note'>difference = B - A, for numbers both runs have; "
              "hover a metric for its key in metrics.json.</p>",
              H.table(("metric", "unit", a, b, "difference (B - A)", "thesis"),
                      [(r.label, H.unit_text(r.unit), _cell(r.a), _cell(r.b),
                        _cell(r.difference), r.thesis_text) for r in rows],
                      numeric=(2, 3, 4), css_id="metrics",
                      titles=[r.key for r in rows])]  # fmt: skip
    parts.append("<h2>Figures (A solid, B dashed)</h2>")
    for overlay, path in figures:
        parts.append(H.figure(path, overlay.name, overlay.caption))
    if skipped:
        parts.append("<h3>Skipped figures</h3>" + H.bullet_list(
            (f"<b>{H.e(n)}</b>: {H.e(r)}" for n, r in skipped), "skip"))  # fmt: skip
    return H.page(f"TABLIS Teleop: {a} vs {b}", parts)


def compare_runs(bag_a: Path, bag_b: Path, out_dir: Path | None = None,
                 console: Console | None = None, robot_loader=None) -> CompareResult:  # fmt: skip
    """Read both runs and write the comparison (module doc); raises BagError for a non-bag."""
    bag_a, bag_b = Path(bag_a), Path(bag_b)
    out_dir = Path(out_dir) if out_dir is not None else bag_a / f"compare_{bag_b.name}"
    names = (f"A ({bag_a.name})", f"B ({bag_b.name})")
    if bag_a.name == bag_b.name:
        names = (f"A ({bag_a.parent.name}/{bag_a.name})", f"B ({bag_b.parent.name}/{bag_b.name})")
    for bag in (bag_a, bag_b):
        expected_messages(bag)  # a BagError before the progress display: the only line
    with progress_display(console or Console(stderr=True)) as progress:
        rec_a, metrics_a = measure(bag_a, progress, robot_loader)
        rec_b, metrics_b = measure(bag_b, progress, robot_loader)
        rows = compare_rows(metrics_a, metrics_b)
        (out_dir / "figures").mkdir(parents=True, exist_ok=True)
        table = out_dir / "comparison.json"
        table.write_text(json.dumps({"a": str(bag_a), "b": str(bag_b),
                                     "rows": [asdict(r) for r in rows]}, indent=2,
                                    ensure_ascii=False, default=str))  # fmt: skip
        drawn, skipped = [], []
        recs = {names[0]: rec_a, names[1]: rec_b}
        for overlay in OVERLAYS:
            path = out_dir / "figures" / f"{overlay.name}.png"
            reason = draw_overlay(overlay, recs, path)
            if reason is None:
                drawn.append((overlay, path))
            else:
                path.unlink(missing_ok=True)
                skipped.append((overlay.name, reason))
        report = out_dir / "report.html"
        page = render_compare(names, (rec_a, rec_b), rows, drawn, skipped)
        report.write_text(page, encoding="utf-8")
    warnings = [f"{names[0]}: {w}" for w in rec_a.warnings]
    warnings += [f"{names[1]}: {w}" for w in rec_b.warnings]
    return CompareResult(report, table, [p for _o, p in drawn], skipped, warnings)
