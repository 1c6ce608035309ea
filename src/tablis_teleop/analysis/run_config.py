"""The run's configuration as tables: summary, link profile, parameters that differ from defaults.

``run.yaml`` beside the bag is the orchestrator's resolved plan
(:meth:`tablis_teleop.orchestrator.run.Plan.to_dict`): graph, clock
(``lockstep`` or ``realtime``), robot, scenario, ``link`` (``None`` or
``{profile, file, time, applied_by, seed, parameters}``) and one entry per
process with its module and its merged parameters (every layer above the
code defaults, ``orchestrator/params.py``). The code defaults are the fields
of the module's frozen ``CONFIG`` dataclass; a parameter *differs* when its
resolved value is not that field's default.

Pure functions of the plan dict; the only side effect is importing a node
module to read its ``CONFIG`` (:func:`node_config_class`, replaceable in tests).
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from tablis_teleop.core.config import config_from_mapping
from tablis_teleop.core.errors import ConfigError

ConfigClassFor = Callable[[str], "type | None"]


@dataclass(frozen=True)
class ChangedParam:
    """One node parameter whose resolved value is not its code default."""

    process: str
    key: str  # dotted, as in ``--set NODE.KEY=VALUE``
    value: Any
    default: Any  # ``None`` with ``known_default`` False: the key is not in the CONFIG class


def link_name(run: Mapping[str, Any] | None) -> str:
    """The link profile's name ("none (loopback)" without a link) for titles."""
    link = (run or {}).get("link")
    if isinstance(link, Mapping):
        return str(link.get("profile") or (link.get("parameters") or {}).get("name") or "unnamed")
    return str(link) if link else "none (loopback)"


def link_time(run: Mapping[str, Any] | None) -> str:
    """``sim`` / ``wall`` / ``emulator`` / ``none``: which clock the link's impairments run on."""
    link = (run or {}).get("link")
    return str(link.get("time", "none")) if isinstance(link, Mapping) else "none"


def flatten_values(mapping: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": 1}}`` -> ``{"a.b": 1}``; lists and tuples stay values."""
    out: dict[str, Any] = {}
    for key, value in mapping.items():
        if isinstance(value, Mapping):
            out.update(flatten_values(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def summary_rows(run: Mapping[str, Any] | None, rtf: float | None) -> list[tuple[str, str]]:
    """(field, value) rows: graph, robot, scenario, clock, link time, duration, RTF, seed."""
    run = run or {}
    clock = run.get("clock")
    modes = {"lockstep": "lockstep (sim time, every stage paced by the sim)",
             "realtime": "wall (real time)"}  # fmt: skip
    time_mode = modes.get(str(clock), str(clock or "unknown"))
    link = run.get("link") if isinstance(run.get("link"), Mapping) else {}
    rows = [
        ("graph", str(run.get("graph") or "unknown")),
        ("robot", str(run.get("robot") or "unknown")),
        ("scenario", str(run.get("scenario") or "none")),
        ("time mode", time_mode),
        ("link profile", link_name(run)),
        ("link time", {"sim": "sim (impairments applied in sim time by the receivers)",
                       "wall": "wall (tc netem / real network)",
                       "emulator": "wall (user-space link emulator)",
                       "none": "none (no link)"}.get(link_time(run), link_time(run))),
        ("planned duration (s)", _text(run.get("duration_s"))),
        ("real-time factor (sim s per wall s)", "–" if rtf is None else f"{rtf:.3g}"),
    ]  # fmt: skip
    if link.get("seed") is not None:
        rows.append(("link seed", str(link["seed"])))
    hosts = run.get("hosts")
    if isinstance(hosts, Mapping) and hosts:
        rows.append(("hosts", ", ".join(str(h) for h in hosts)))
    return rows


def link_rows(run: Mapping[str, Any] | None) -> list[tuple[str, str]]:
    """The link profile's fields, one row each (nested fields dotted); [] without a link."""
    link = (run or {}).get("link")
    if not isinstance(link, Mapping):
        return []
    rows = [("profile", link_name(run)), ("file", _text(link.get("file"))),
            ("applied by", _text(link.get("applied_by")))]  # fmt: skip
    params = link.get("parameters")
    if isinstance(params, Mapping):
        rows += [(k, _text(v)) for k, v in flatten_values(params).items() if k != "name"]
    return rows


def _text(value: Any) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_text(v) for v in value) + "]"
    return str(value)


def node_config_class(module: str) -> type | None:
    """The ``CONFIG`` dataclass of node module ``module`` (None: it has none or does not import)."""
    try:
        return getattr(importlib.import_module(module), "CONFIG", None)
    except ImportError:
        return None


def _as_plain(value: Any) -> Any:
    if isinstance(value, tuple | list | np.ndarray):
        return [_as_plain(v) for v in value]
    return value


def config_defaults(cls: type) -> dict[str, Any]:
    """Flat ``{dotted key: default}`` of a config dataclass (nested dataclasses expanded)."""
    defaults = _asdict(config_from_mapping(cls, {}, f"defaults of {cls.__name__}"))
    return {k: _as_plain(v) for k, v in flatten_values(defaults).items()}


def _asdict(config: Any) -> dict[str, Any]:
    return {f.name: (_asdict(getattr(config, f.name))
                     if dataclasses.is_dataclass(getattr(config, f.name))
                     else getattr(config, f.name))
            for f in dataclasses.fields(config)}  # fmt: skip


def changed_params(
    run: Mapping[str, Any] | None, config_class_for: ConfigClassFor = node_config_class
) -> tuple[list[ChangedParam], list[str]]:
    """Parameters whose resolved value differs from the code default, and notes.

    A process whose module has no ``CONFIG`` lists every parameter it was given
    (default unknown); a module that cannot be imported or whose defaults do
    not build is named in the notes. ``use_sim_time`` is not a node setting.
    """
    changed: list[ChangedParam] = []
    notes: list[str] = []
    for proc in (run or {}).get("processes") or []:
        name, module = str(proc.get("name")), str(proc.get("module"))
        given = {k: _as_plain(v) for k, v in flatten_values(proc.get("params") or {}).items()
                 if k != "use_sim_time"}  # fmt: skip
        cls = config_class_for(module)
        defaults: dict[str, Any] = {}
        if cls is None:
            notes.append(f"{name}: {module} has no CONFIG class (or does not import here): "
                         "all its parameters are listed")  # fmt: skip
        else:
            try:
                defaults = config_defaults(cls)
            except ConfigError as exc:
                notes.append(f"{name}: the defaults of {module}.CONFIG do not build: {exc}")
        for key, value in sorted(given.items()):
            if key not in defaults:
                changed.append(ChangedParam(name, key, value, None))
            elif defaults[key] != value:
                changed.append(ChangedParam(name, key, value, defaults[key]))
    return changed, notes


def real_time_factor(traces: Mapping[str, list[list[Any]]]) -> float | None:
    """Sim seconds per wall second from the StageStamp traces (``sim_stamp`` vs wall).

    Uses the topic with the most traces: the first stage's sim stamp and
    published wall time of its first and last messages. None without at least
    two traced messages a wall instant apart.
    """
    best = max(traces.values(), key=len, default=[])
    pairs = [(s.sim_stamp.sec + s.sim_stamp.nanosec * 1e-9, s.published_wall_ns * 1e-9)
             for trace in best if trace for s in trace[:1] if s.published_wall_ns > 0]  # fmt: skip
    if len(pairs) < 2:
        return None
    (sim0, wall0), (sim1, wall1) = min(pairs), max(pairs)
    return (sim1 - sim0) / (wall1 - wall0) if wall1 > wall0 and sim1 > sim0 else None


def wall_to_sim(traces: Mapping[str, list[list[Any]]]) -> Callable[[np.ndarray], np.ndarray] | None:
    """A map from wall ns to sim s, interpolated over the traces' (wall, sim) pairs; None if < 2."""
    pairs = sorted({(s.published_wall_ns, s.sim_stamp.sec + s.sim_stamp.nanosec * 1e-9)
                    for tr in traces.values() for trace in tr for s in trace
                    if s.published_wall_ns > 0})  # fmt: skip
    if len(pairs) < 2 or pairs[-1][0] <= pairs[0][0] or len({p[1] for p in pairs}) < 2:
        return None  # no wall span, or no sim stamps in the traces
    wall = np.array([p[0] for p in pairs], dtype=float)
    sim = np.maximum.accumulate(np.array([p[1] for p in pairs], dtype=float))
    return lambda wall_ns: np.interp(np.asarray(wall_ns, dtype=float), wall, sim)
