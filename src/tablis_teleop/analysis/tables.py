"""The report's metric tables as data: labelled rows of a ``metrics.json`` document, and A/B rows.

Pure functions of metrics dicts (no HTML, no files): :func:`metric_rows` for
one run, :func:`thesis_rows` for the thesis comparison with verdicts
(:mod:`labels`), :func:`compare_rows` for two runs side by side.
Sections not shown as metrics: ``schema_version``, ``thesis`` (its own
table) and ``run`` (the configuration tables, :mod:`run_config`).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

from tablis_teleop.analysis.labels import label_for, thesis_range, verdict

HIDDEN_SECTIONS = ("schema_version", "thesis", "run")


@dataclass(frozen=True)
class MetricRow:
    """One shown leaf of ``metrics.json`` (or one skipped entry, ``skipped`` = the reason)."""

    key: str
    label: str
    unit: str
    value: Any
    skipped: str | None = None
    thesis_text: str = ""
    verdict: str = ""

    @property
    def section(self) -> str:
        """The top-level section the key is in."""
        return self.key.split(".", 1)[0]


@dataclass(frozen=True)
class CompareRow:
    """One metric of two runs: values (or skip reasons), their difference B - A, the thesis."""

    key: str
    label: str
    unit: str
    a: Any
    b: Any
    difference: float | None
    thesis_text: str = ""


def leaves(metrics: Mapping[str, Any], prefix: str = "") -> Iterator[tuple[str, Any, str | None]]:
    """``(key, value, skip reason)`` of every shown leaf; a skipped entry is one leaf."""
    for key, value in metrics.items():
        path = f"{prefix}{key}"
        if not prefix and key in HIDDEN_SECTIONS:
            continue
        if isinstance(value, Mapping) and value.get("available") is False:
            yield path, None, str(value.get("reason", ""))
        elif isinstance(value, Mapping) and any(k != "available" for k in value):
            yield from leaves({k: v for k, v in value.items() if k != "available"}, path + ".")
        elif isinstance(value, Mapping):
            yield path, "(empty)", None
        else:
            yield path, value, None


def _thesis_index(metrics: Mapping[str, Any]) -> dict[str, Mapping[str, Any]]:
    return {row["metric"]: row for row in metrics.get("thesis") or []}


def _verdict(row: Mapping[str, Any]) -> str:
    measured = row.get("measured")
    if not isinstance(measured, int | float) or isinstance(measured, bool):
        measured = None
    lo, hi = thesis_range(row["metric"], float(row["thesis_value"]))
    return verdict(measured, lo, hi)


def metric_rows(metrics: Mapping[str, Any]) -> list[MetricRow]:
    """Every shown leaf with its label, unit, and the thesis value and verdict where there is one.

    Raises :class:`~tablis_teleop.analysis.labels.UnlabelledMetric` for a key without a label.
    """
    thesis = _thesis_index(metrics)
    rows = []
    for key, value, reason in leaves(metrics):
        label = label_for(key)
        t = thesis.get(key)
        rows.append(MetricRow(key, label.text, label.unit, value, reason,
                              t["thesis_text"] if t else "", _verdict(t) if t else ""))  # fmt: skip
    return rows


def thesis_rows(metrics: Mapping[str, Any]) -> list[MetricRow]:
    """The thesis comparison (``metrics["thesis"]``) as labelled rows with verdicts."""
    rows = []
    for t in metrics.get("thesis") or []:
        label = label_for(t["metric"])
        rows.append(MetricRow(t["metric"], label.text, label.unit, t.get("measured"), None,
                              f"{t['thesis_text']} ({t['source']})", _verdict(t)))  # fmt: skip
    return rows


def _number(v: Any) -> float | None:
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else None


def _value(side: Mapping[str, Any], key: str, covered: set[str]) -> Any:
    """``side[key]``, or the skip reason of the section of ``side`` that holds ``key``."""
    if key in side:
        return side[key]
    parts = key.split(".")
    for n in range(len(parts) - 1, 0, -1):
        prefix = ".".join(parts[:n])
        value = side.get(prefix)
        if isinstance(value, str) and value.startswith("skipped: "):
            covered.add(prefix)
            return value
    return None


def compare_rows(a: Mapping[str, Any], b: Mapping[str, Any]) -> list[CompareRow]:
    """Every key shown in either run, in A's order then B's extra keys; difference = B - A.

    A key one run lacks (or skips) has ``None`` (or ``"skipped: reason"``) on
    that side and no difference.
    """
    side_a = {k: (v if r is None else f"skipped: {r}") for k, v, r in leaves(a)}
    side_b = {k: (v if r is None else f"skipped: {r}") for k, v, r in leaves(b)}
    thesis = {**_thesis_index(b), **_thesis_index(a)}
    covered: set[str] = set()  # keys of one side shown through the other side's finer keys
    rows = []
    keys = [*side_a, *(k for k in side_b if k not in side_a)]
    values = {k: (_value(side_a, k, covered), _value(side_b, k, covered)) for k in keys}
    for key in keys:
        va, vb = values[key]
        if key in covered and key not in side_a.keys() & side_b.keys():
            continue  # a skipped section already shown beside the other run's entries
        na, nb = _number(va), _number(vb)
        diff = nb - na if na is not None and nb is not None else None
        label = label_for(key)
        t = thesis.get(key)
        rows.append(CompareRow(key, label.text, label.unit, va, vb, diff,
                               t["thesis_text"] if t else ""))  # fmt: skip
    return rows
