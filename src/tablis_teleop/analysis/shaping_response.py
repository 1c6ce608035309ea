"""The force-feedback shaping filter of a run: Bode magnitude and hard-contact response (Fig 5.9).

The filter is not a topic: it is a parameter set of the master controller
(``tablis_controller``: ``controller.slave.shaping`` and ``.ratio``). This module
finds every :class:`~tablis_teleop.core.haptics.shaping.BandShapingConfig` in
the resolved configuration of the run's processes (run.yaml, built over the
code defaults) and draws, like ``teleop bench tablis_shaping``, ``ratio x |H(f)|``
and the fed-back force for a hard contact (100 N step with a decaying 4 Hz
ring) through the discrete filter at the controller's rate.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from tablis_teleop.analysis.run_config import ConfigClassFor, node_config_class
from tablis_teleop.core.config import config_from_mapping
from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.haptics.shaping import (
    BandShapingConfig,
    BandShapingFilter,
    frequency_response,
)
from tablis_teleop.orchestrator.params import flatten, nest

CONTACT_DT_S = 1e-3  # the master controller's 1 kHz cycle


@dataclass(frozen=True)
class RunShaping:
    """One shaping filter found in a process' configuration."""

    process: str
    key: str  # dotted path of the BandShapingConfig, e.g. controller.slave.shaping
    config: BandShapingConfig
    ratio: float  # the sibling ``ratio`` field (1.0 when there is none)


def _find(config: Any, path: str, process: str, out: list[RunShaping]) -> None:
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if isinstance(value, BandShapingConfig):
            ratio = float(getattr(config, "ratio", 1.0))
            out.append(RunShaping(process, f"{path}{f.name}", value, ratio))
        elif dataclasses.is_dataclass(value):
            _find(value, f"{path}{f.name}.", process, out)


def run_shapings(
    run: Mapping[str, Any] | None, config_class_for: ConfigClassFor = node_config_class
) -> list[RunShaping]:
    """Every shaping filter in the run's processes (module doc); [] when there is none."""
    found: list[RunShaping] = []
    for proc in (run or {}).get("processes") or []:
        cls = config_class_for(str(proc.get("module")))
        if cls is None:
            continue
        params = {k: v for k, v in flatten(proc.get("params") or {}).items() if k != "use_sim_time"}
        try:
            config = config_from_mapping(cls, nest(params), f"run.yaml {proc.get('name')}")
        except ConfigError:
            continue  # a run of older code: its parameters no longer build this CONFIG
        _find(config, "", str(proc.get("name")), found)
    return found


def hard_contact(t_s: np.ndarray) -> np.ndarray:
    """The raw contact force (N): 100 N from 0.5 s plus a 4 Hz ring decaying with tau 0.25 s."""
    tau = np.maximum(t_s - 0.5, 0.0)
    ring = 60.0 * np.exp(-tau / 0.25) * np.cos(2 * np.pi * 4.0 * tau)
    return np.where(t_s >= 0.5, 100.0 + ring, 0.0)


def contact_response(
    shaping: RunShaping, t_s: np.ndarray, dt_s: float = CONTACT_DT_S
) -> np.ndarray:
    """The fed-back force (N) of :func:`hard_contact` through the discrete filter, times ratio."""
    f = BandShapingFilter(shaping.config, channels=1)
    return shaping.ratio * np.array([f.step(np.array([v]), dt_s)[0] for v in hard_contact(t_s)])


def plot_shaping_response(shapings: list[RunShaping], path: Path) -> None:
    """Left: ``ratio x |H(f)|`` in dB; right: the hard-contact response, raw x ratio dotted."""
    fig = Figure(figsize=(10, 4.2))
    bode, resp = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    freqs_hz = np.logspace(-2, 2.7, 300)
    t_s = np.arange(0.0, 3.0, CONTACT_DT_S)
    for s in shapings:
        c = s.config
        name = (f"{s.process}: LP {c.low_cutoff_hz:g} Hz x{c.low_gain:g}, mid x{c.mid_gain:g}, "
                f"HP {c.high_cutoff_hz:g} Hz x{c.high_gain:g}, ratio {s.ratio:g}")  # fmt: skip
        bode.semilogx(freqs_hz, 20 * np.log10(np.maximum(s.ratio * frequency_response(c, freqs_hz),
                                                         1e-6)), lw=1, label=name)  # fmt: skip
        resp.plot(t_s, contact_response(s, t_s), lw=1, label=s.process)
    ratio = shapings[0].ratio if shapings else 1.0
    resp.plot(t_s, ratio * hard_contact(t_s), "k:", lw=0.8, label=f"raw x {ratio:g}")
    bode.set(xlabel="frequency (Hz)", ylabel="gain x ratio (dB)", title="shaping filter gain")
    resp.set(xlabel="time from the contact test's start (s)", ylabel="fed-back force (N)",
             title="hard contact: 100 N step + 4 Hz ring")  # fmt: skip
    for ax in (bode, resp):
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
