"""Thesis-style figures of a recorded run (matplotlib, Agg, no pyplot state).

Each figure function takes a :class:`~recording.Recording` and a PNG path,
draws what the bag allows, and raises :class:`FigureSkipped` with the reason
when a topic it needs is missing. :data:`FIGURES` lists them with the thesis
figure each one mirrors; :func:`make_figures` runs them all.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from tablis_teleop.analysis.delay import DelaySamples, plot_delay_over_time
from tablis_teleop.analysis.metrics import internal_force_n
from tablis_teleop.analysis.recording import LIMBS, Recording
from tablis_teleop.analysis.run_config import link_name, wall_to_sim
from tablis_teleop.analysis.shaping_response import plot_shaping_response, run_shapings
from tablis_teleop.analysis.signals import resample
from tablis_teleop.topics import (
    MASTER_HAPTIC_STATE,
    MASTER_STATE,
    OPERATOR_TARGETS,
    SLAVE_ASSISTED_TARGETS,
    SLAVE_BALANCE_STATE,
    SLAVE_FLOOR_HEIGHTS,
    SLAVE_LIMB_WRENCHES,
    SLAVE_SENSORS,
    SLAVE_STABILIZER_STATE,
    SLAVE_WHOLE_BODY_COMMAND,
)

DPI = 100


class FigureSkipped(Exception):
    """A figure cannot be drawn from this bag; the message says why."""


def _need(rec: Recording, *topics: str) -> None:
    absent = [t for t in topics if not rec.has(t, 2)]
    if absent:
        raise FigureSkipped(f"no {', '.join(absent)} in the bag")


def _t(rec: Recording) -> str:
    """The time axis' label: header stamps are sim time in lockstep runs, wall time otherwise."""
    clock = (rec.run_config or {}).get("clock")
    return "sim time (s)" if clock == "lockstep" else f"time (s, {clock or 'unknown'} clock)"


def _save(fig: Figure, path: Path) -> None:
    for ax in fig.axes:
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)


def com_dcm_psr(rec: Recording, path: Path) -> None:
    """COM, extended DCM and CCM over the predicted support region (Fig 3.4, 3.16)."""
    _need(rec, SLAVE_BALANCE_STATE)
    b = rec.series[SLAVE_BALANCE_STATE]
    fig = Figure(figsize=(10, 4.2))
    ax, ax_m = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    regions = b["support_region"]
    for k in np.linspace(0, len(regions) - 1, min(8, len(regions))).astype(int):
        poly = regions[k]
        if len(poly) >= 3:
            closed = np.vstack([poly, poly[:1]])
            ax.plot(closed[:, 0], closed[:, 1], color="0.6", lw=0.8,
                    alpha=0.3 + 0.7 * k / max(1, len(regions) - 1))  # fmt: skip
    ax.plot([], [], color="0.6", lw=0.8, label="PSR (darker: later)")
    for key, style in (("com", "C0-"), ("extended_dcm", "C3-"), ("ccm", "C2-")):
        p = rec.col(SLAVE_BALANCE_STATE, key)
        ax.plot(p[:, 0], p[:, 1], style, lw=1, label=key.replace("_", " ").upper())
    ax.set(xlabel="x (m)", ylabel="y (m)", title="COM / DCM / CCM and the PSR", aspect="equal")
    t = b["t_s"]
    for key in ("dcm_margin_m", "ccm_margin_m", "zmp_ref_margin_m"):
        ax_m.plot(t, rec.col(SLAVE_BALANCE_STATE, key), lw=1, label=key[:-9].replace("_", " "))
    ax_m.axhline(0.0, color="k", lw=0.8)
    ax_m.set(xlabel=_t(rec), ylabel="margin inside PSR (m)", title="margins (> 0 inside)")
    _save(fig, path)


def command_vs_target(rec: Recording, path: Path) -> None:
    """COM of the operator target, the assisted target and the smoothed command (Fig 3.8)."""
    command = next((t for t in (SLAVE_WHOLE_BODY_COMMAND, SLAVE_STABILIZER_STATE)
                    if rec.has(t, 2)), None)  # fmt: skip
    if command is None:
        raise FigureSkipped("no /slave/whole_body_command or /slave/stabilizer_state in the bag")
    _need(rec, OPERATOR_TARGETS)
    fig = Figure(figsize=(10, 4.2))
    for i, axis in enumerate("xy"):
        ax = fig.add_subplot(1, 2, i + 1)
        ax.plot(rec.col(OPERATOR_TARGETS, "t_s"), rec.col(OPERATOR_TARGETS, "com")[:, i],
                lw=1, label="operator target")  # fmt: skip
        if rec.has(SLAVE_ASSISTED_TARGETS, 2):
            ax.plot(rec.col(SLAVE_ASSISTED_TARGETS, "t_s"),
                    rec.col(SLAVE_ASSISTED_TARGETS, "com")[:, i], lw=1,
                    label="assisted target")  # fmt: skip
        ax.plot(rec.col(command, "t_s"), rec.col(command, "com_ref")[:, i], lw=1,
                label=f"command ({command.rsplit('/', 1)[-1]})")  # fmt: skip
        ax.set(xlabel=_t(rec), ylabel=f"COM {axis} (m)", title=f"COM {axis}: target vs command")
    _save(fig, path)


def delay_series(rec: Recording) -> tuple[dict[str, DelaySamples], str, str]:
    """Each segment's probes on the run's time axis, the probes' clock and the axis label.

    The x axis is the run's time like every other figure (header stamps from
    the first pipeline stamp): a sim-time link's probes carry sim times; wall
    probes are mapped to sim time through the StageStamp traces' (wall, sim)
    pairs; a run without traced messages keeps wall time from the first probe.
    """
    if rec.delay_sim:
        shifted = {k: replace(s, t_s=s.t_s - rec.t0_s) for k, s in rec.delay_sim.items()}
        return shifted, "sim", _t(rec)
    to_sim = wall_to_sim(rec.traces)
    if to_sim is None:
        return rec.delay, "wall", "wall time from the first probe (s; no traced messages)"
    mapped = {k: replace(s, t_s=to_sim(s.t_s * 1e9 + s.t0_wall_ns) - rec.t0_s)
              for k, s in rec.delay.items()}  # fmt: skip
    return mapped, "wall", f"{_t(rec)}; wall send times mapped through the stage traces"


def delay_over_time(rec: Recording, path: Path) -> None:
    """Round trip of each delay-prober segment over the run's time (Fig 5.4-5.6)."""
    samples, clock, label = delay_series(rec)
    if not any(len(s.t_s) for s in samples.values()):
        raise FigureSkipped("no completed /delay/completed probes in the bag")
    plot_delay_over_time({link_name(rec.run_config): samples}, path, clock, label)


def _actual_or_skip(rec: Recording):
    if rec.motion is None:
        raise FigureSkipped(f"no slave end-effector positions: {rec.motion_reason}")
    return rec.motion


def master_vs_slave(rec: Recording, path: Path) -> None:
    """Operator (master) targets against the slave's feet height and hands (Fig 6.2-6.4)."""
    _need(rec, OPERATOR_TARGETS)
    motion = _actual_or_skip(rec)
    t_op = rec.col(OPERATOR_TARGETS, "t_s")
    fig = Figure(figsize=(10, 7))
    for i, foot in enumerate(("left_foot", "right_foot")):
        ax = fig.add_subplot(3, 2, i + 1)
        ax.plot(t_op, rec.col(OPERATOR_TARGETS, foot)[:, 2], lw=1, label="master target")
        ax.plot(motion.t_s, motion.frames_m[foot][:, 2], lw=1, label="slave")
        ax.set(xlabel=_t(rec), ylabel="z (m)", title=f"{foot.replace('_', ' ')} height")
    for i, hand in enumerate(("left_hand", "right_hand")):
        for j, axis in enumerate("xz"):
            ax = fig.add_subplot(3, 2, 3 + 2 * j + i)
            ax.plot(t_op, rec.col(OPERATOR_TARGETS, hand)[:, "xyz".index(axis)], lw=1,
                    label="master target")  # fmt: skip
            ax.plot(motion.t_s, motion.frames_m[hand][:, "xyz".index(axis)], lw=1, label="slave")
            ax.set(xlabel=_t(rec), ylabel=f"{axis} (m)",
                   title=f"{hand.replace('_', ' ')} {axis}")  # fmt: skip
    _save(fig, path)


def foot_force_floor(rec: Recording, path: Path) -> None:
    """Slave foot Fz and the detected floor heights (Fig 6.7, unknown step)."""
    _need(rec, SLAVE_SENSORS)
    fig = Figure(figsize=(10, 5))
    ax_f, ax_h = fig.add_subplot(2, 1, 1), fig.add_subplot(2, 1, 2)
    t = rec.col(SLAVE_SENSORS, "t_s")
    for foot in ("left_foot", "right_foot"):
        ax_f.plot(t, rec.col(SLAVE_SENSORS, f"{foot}_force_n")[:, 2], lw=1,
                  label=f"{foot.replace('_', ' ')} Fz")  # fmt: skip
    ax_f.set(ylabel="Fz (N)", title="slave sole normal force")
    if rec.has(SLAVE_FLOOR_HEIGHTS, 2):
        for side in ("left", "right"):
            ax_h.step(rec.col(SLAVE_FLOOR_HEIGHTS, "t_s"),
                      rec.col(SLAVE_FLOOR_HEIGHTS, f"{side}_floor_height_m"), where="post",
                      lw=1, label=f"{side} floor (detected)")  # fmt: skip
    if rec.motion is not None:
        for foot in ("left_foot", "right_foot"):
            ax_h.plot(rec.motion.t_s, rec.motion.frames_m[foot][:, 2], lw=0.8, ls="--",
                      label=f"{foot.replace('_', ' ')} z")  # fmt: skip
    if not ax_h.lines:
        ax_h.text(0.5, 0.5, "no /slave/floor_heights and no FK in the bag",
                  ha="center", transform=ax_h.transAxes)  # fmt: skip
    ax_h.set(xlabel=_t(rec), ylabel="height (m)", title="floor heights and sole heights")
    _save(fig, path)


def hand_forces(rec: Recording, path: Path) -> None:
    """Slave hand forces and the internal force between the hands (Fig 6.14, 6.18)."""
    source = next((t for t in (SLAVE_SENSORS, SLAVE_LIMB_WRENCHES) if rec.has(t, 2)), None)
    if source is None:
        raise FigureSkipped("no /slave/sensors or /slave/limb_wrenches in the bag")
    t = rec.col(source, "t_s")
    fig = Figure(figsize=(10, 6))
    for i, hand in enumerate(("left_hand", "right_hand")):
        ax = fig.add_subplot(3, 1, i + 1)
        f = rec.col(source, f"{hand}_force_n")
        for j, axis in enumerate("xyz"):
            ax.plot(t, f[:, j], lw=1, label=f"F{axis}")
        ax.set(ylabel="force (N)", title=f"{hand.replace('_', ' ')} (world)")
    ax = fig.add_subplot(3, 1, 3)
    if rec.motion is not None:
        m = rec.motion
        internal = internal_force_n(resample(m.t_s, m.frames_m["left_hand"], t),
                                    resample(m.t_s, m.frames_m["right_hand"], t),
                                    rec.col(source, "left_hand_force_n"),
                                    rec.col(source, "right_hand_force_n"))  # fmt: skip
        ax.plot(t, internal, lw=1, color="C3", label="internal (> 0 squeeze)")
    else:
        ax.text(0.5, 0.5, f"internal force needs hand positions: {rec.motion_reason}",
                ha="center", transform=ax.transAxes)  # fmt: skip
    ax.set(xlabel=_t(rec), ylabel="force (N)", title="internal force between the hands")
    _save(fig, path)


def feedback_shaping(rec: Recording, path: Path) -> None:
    """Shaped fed-back force (HapticState f_slave) against the raw slave force (Fig 5.11)."""
    _need(rec, MASTER_HAPTIC_STATE)
    fig = Figure(figsize=(10, 6))
    for i, limb in enumerate(LIMBS):
        ax = fig.add_subplot(2, 2, i + 1)
        if rec.has(SLAVE_LIMB_WRENCHES, 2):
            raw = rec.col(SLAVE_LIMB_WRENCHES, f"{limb}_force_n")
            t_raw = rec.col(SLAVE_LIMB_WRENCHES, "t_s")
            ax.plot(t_raw, np.linalg.norm(raw, axis=1), lw=1, label="raw slave |f|")
        shaped = rec.col(MASTER_HAPTIC_STATE, f"{limb}_f_slave_n")
        t_shaped = rec.col(MASTER_HAPTIC_STATE, "t_s")
        ax.plot(t_shaped, np.linalg.norm(shaped, axis=1), lw=1, label="shaped f_slave |f|")
        ax.set(xlabel=_t(rec), ylabel="force (N)", title=f"{limb.replace('_', ' ')} feedback")
    _save(fig, path)


def virtual_floor(rec: Recording, path: Path) -> None:
    """Master feet on the virtual floor: height and floor force (Fig 5.14-5.15)."""
    _need(rec, MASTER_STATE)
    t = rec.col(MASTER_STATE, "t_s")
    fig = Figure(figsize=(10, 5))
    ax_z, ax_f = fig.add_subplot(2, 1, 1), fig.add_subplot(2, 1, 2)
    for side in ("left", "right"):
        ax_z.plot(t, rec.col(MASTER_STATE, f"{side}_foot")[:, 2], lw=1, label=f"{side} foot z")
        ax_z.plot(t, rec.col(MASTER_STATE, f"{side}_floor_height_m"), lw=0.8, ls="--",
                  label=f"{side} floor")  # fmt: skip
        ax_f.plot(t, rec.col(MASTER_STATE, f"{side}_floor_force_n"), lw=1,
                  label=f"{side} floor Fz")  # fmt: skip
    ax_z.set(ylabel="z (m, world)", title="master feet and virtual floor")
    ax_f.set(xlabel=_t(rec), ylabel="force (N)", title="virtual-floor reaction")
    _save(fig, path)


def shaping_response(rec: Recording, path: Path) -> None:
    """The run's force-feedback shaping filter: gain and hard-contact response (Fig 5.9)."""
    shapings = run_shapings(rec.run_config)
    if not shapings:
        raise FigureSkipped("no process with a force-feedback shaping filter in run.yaml "
                            "(the master's tablis_controller has one)")  # fmt: skip
    plot_shaping_response(shapings, path)


def ablation(rec: Recording, path: Path) -> None:
    """Rising-frequency stepping with three COM limits (Fig 3.11-3.13): never from one bag."""
    raise FigureSkipped(ABLATION_SKIP)


ABLATION_SKIP = (
    "no ablation in a single run: the three COM-limit variants are three runs of "
    "`teleop bench ablation --out DIR`, which writes DIR/ablation.json, "
    "DIR/figures/ablation.png and DIR/report.html"
)


@dataclass(frozen=True)
class FigureSpec:
    """One figure: file stem, caption, thesis figure(s) it mirrors, drawing function."""

    name: str
    caption: str
    thesis: str
    draw: Callable[[Recording, Path], None]


FIGURES = (
    FigureSpec("com_dcm_psr", "COM, DCM and CCM with the predicted support region",
               "Fig 3.4, 3.16", com_dcm_psr),
    FigureSpec("command_vs_target", "IK/smoother command against the targets", "Fig 3.8",
               command_vs_target),
    FigureSpec("delay_over_time", "Delay-prober round trip over time", "Fig 5.4–5.6",
               delay_over_time),
    FigureSpec("feedback_shaping", "Shaped vs raw fed-back force", "Fig 5.11", feedback_shaping),
    FigureSpec("virtual_floor", "Master virtual-floor walking", "Fig 5.14–5.15", virtual_floor),
    FigureSpec("master_vs_slave", "Master targets vs slave feet and hands", "Fig 6.2–6.4",
               master_vs_slave),
    FigureSpec("foot_force_floor", "Slave foot Fz and floor heights", "Fig 6.7",
               foot_force_floor),
    FigureSpec("hand_forces", "Slave hand forces and internal force", "Fig 6.14, 6.18",
               hand_forces),
    FigureSpec("shaping_response", "Force-feedback shaping filter of the run: gain and "
               "hard-contact response", "Fig 5.9", shaping_response),
    FigureSpec("ablation", "Rising-frequency stepping with three COM limits", "Fig 3.11–3.13",
               ablation),
)  # fmt: skip


@dataclass(frozen=True)
class FigureResult:
    """A drawn figure (``path``) or a skipped one (``skipped`` says why)."""

    spec: FigureSpec
    path: Path | None
    skipped: str | None


def make_figures(
    rec: Recording, out_dir: Path, on_figure: Callable[[FigureSpec], None] | None = None
) -> list[FigureResult]:
    """Draw every figure of :data:`FIGURES` into ``out_dir/NAME.png`` (or note why not)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    results = []
    for spec in FIGURES:
        if on_figure is not None:
            on_figure(spec)
        path = out_dir / f"{spec.name}.png"
        try:
            spec.draw(rec, path)
        except FigureSkipped as exc:
            path.unlink(missing_ok=True)
            results.append(FigureResult(spec, None, str(exc)))
            continue
        results.append(FigureResult(spec, path, None))
    return results
