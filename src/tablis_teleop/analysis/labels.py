"""Human labels and units of the ``metrics.json`` keys the report shows, and thesis verdicts.

A key is a dotted path into ``metrics.json``
(``tracking.effectors.left_hand.operator_to_actual.lag_s``). :data:`PATTERNS`
matches it segment by segment: ``*`` is one segment (an effector, a topic, a
node) and is substituted into the label as ``{0}``, ``{1}``...; ``**`` at the
end is the rest of the key. The first pattern that matches wins, so a
specific pattern comes before a general one. :func:`label_for` raises
:class:`UnlabelledMetric` for a key no pattern matches: the report never shows
a bare internal key (a unit test renders every key a synthetic run has).

Verdicts against the thesis (:func:`verdict`): each thesis value is a range
``[lo, hi]`` (a single value: ``lo == hi``, :data:`THESIS_RANGES`), widened by
:data:`TOLERANCE` (20 %) on each side. All the compared quantities (lags,
round trips) are better when lower: a measured value inside the widened
range is *within*, below it (and >= 0) *better*, above it *worse*. A
negative value (a lag that leads: the correlation locked on a wrong period)
is *unclear*; a missing one *no data*.
"""

from __future__ import annotations

from dataclasses import dataclass

TOLERANCE = 0.20  # fraction of the thesis value the range is widened by on each side
TOLERANCE_RULE = (
    "within: inside the thesis range widened by 20 % of its ends (a single thesis value: "
    "±20 %); better: lower than that (lower lag or delay is better); worse: higher; "
    "unclear: a negative lag (locked on a wrong period); no data: not measured."
)
# key -> (lo, hi) of the thesis value; keys of metrics.THESIS not listed are (value, value).
THESIS_RANGES: dict[str, tuple[float, float]] = {
    "tracking.effectors.left_hand.operator_to_actual.lag_s": (0.2, 0.3),
    "tracking.effectors.right_hand.operator_to_actual.lag_s": (0.2, 0.3),
}


class UnlabelledMetric(KeyError):
    """A metrics key the report would show has no label (add a pattern to PATTERNS)."""

    def __init__(self, key: str) -> None:
        super().__init__(key)
        self.key = key

    def __str__(self) -> str:
        return f"metrics key {self.key!r} has no label in analysis/labels.py PATTERNS"


@dataclass(frozen=True)
class Label:
    """What the report prints for one key: ``text`` and ``unit`` ("" for a flag or a name)."""

    text: str
    unit: str


_STAT = {"min": "minimum", "p5": "5th percentile", "mean": "mean", "samples": "samples",
         "fraction_outside": "fraction of samples outside"}  # fmt: skip
_COMPARISON = {"operator_to_assisted": "operator → assisted target",
               "assisted_to_actual": "assisted target → robot",
               "operator_to_actual": "operator → robot"}  # fmt: skip
_SIGNAL = {
    "lag_s": ("lag", "s"),
    "rms_error_m": ("RMS error after the lag shift", "m"),
    "rms_error_unshifted_m": ("RMS error, unshifted", "m"),
    "correlation": ("correlation at the lag", "1"),
    "samples": ("samples", "count"),
    "target_rise_m": ("target rise", "m"),
    "reached_rise_m": ("reached rise", "m"),
}
_MARGIN = {
    "zmp_ref_margin_m": "ZMP reference margin",
    "zmp_measured_margin_m": "measured ZMP margin",
    "dcm_margin_m": "extended DCM margin",
    "ccm_margin_m": "CCM margin",
}
_DELAY_STAT = {
    "count": ("completed probes", "count"),
    "mean_ms": ("mean round trip", "ms"),
    "p50_ms": ("median round trip", "ms"),
    "p99_ms": ("99th percentile round trip", "ms"),
    "max_ms": ("largest round trip", "ms"),
    "loss": ("loss ratio", "1"),
}
_HOP_STAT = {"count": ("samples", "count"), "p50_ms": ("median", "ms"),
             "p99_ms": ("99th percentile", "ms"), "max_ms": ("largest", "ms")}  # fmt: skip
_LATENCY_KIND = {"stages": "processing in", "hops": "transport", "end_to_end": "end to end"}


def _patterns() -> list[tuple[str, str, str]]:
    p: list[tuple[str, str, str]] = [
        ("falls", "falls", ""),
        ("falls.fallen", "robot fell", ""),
        ("falls.fall_time_s", "time of the first fall (sim)", "s"),
        ("falls.fall_reason", "fall reason (0 none, 1 pelvis low, 2 torso tilt)",
         "code"),
        ("falls.max_torso_tilt_rad", "largest torso tilt", "rad"),
        ("falls.zmp_margin_m", "ZMP margin inside the sole polygon", "m"),
        ("balance", "balance margins", ""),
        ("balance.com_velocity_limited_fraction", "share of cycles with the COM velocity limited",
         "1"),
        ("balance.*", "{0}", "m"),
        ("tracking", "tracking", ""),
        ("tracking.actual_source", "where the robot's pose comes from", ""),
        ("tracking.effectors.*", "{0} tracking", ""),
        ("tracking.effectors.*.*", "{0} tracking, {1}", ""),
        ("foot_height", "foot height tracking", ""),
        ("foot_height.*", "{0} height, operator → robot", ""),
        ("internal_force", "internal force between the hands", ""),
        ("internal_force.max_n", "internal force, largest (> 0 squeeze)", "N"),
        ("internal_force.min_n", "internal force, smallest", "N"),
        ("internal_force.mean_n", "internal force, mean", "N"),
        ("internal_force.p95_n", "internal force, 95th percentile", "N"),
        ("internal_force.samples", "internal force, samples", "count"),
        ("internal_force.force_source", "internal force: wrench source", ""),
        ("internal_force.axis_source", "internal force: hand-axis source", ""),
        ("feedback_energy", "mid-band energy of the fed-back force", ""),
        ("feedback_energy.band_hz", "band of the energy metrics", "Hz"),
        ("feedback_energy.limbs.*", "{0} feedback energy", ""),
        ("feedback_energy.limbs.*.*", "{0} {1} force, mid band", ""),
        ("feedback_energy.limbs.*.*.band_power_n2", "{0} {1} force, mid-band power", "N²"),
        ("feedback_energy.limbs.*.*.band_rms_n", "{0} {1} force, mid-band RMS", "N"),
        ("feedback_energy.limbs.*.*.fraction", "{0} {1} force, mid-band share of power", "1"),
        ("latency", "per-hop latency (wall)", ""),
        ("latency.topics", "latency per topic", ""),
        ("deadlines.nodes", "counters per node", ""),
        ("delay.segments", "delay segments", ""),
        ("delay.wall_segments", "delay segments (wall)", ""),
        ("feedback_energy.limbs", "feedback energy per limb", ""),
        ("tracking.effectors", "tracking per end effector", ""),
        ("recording.hosts", "recorders", ""),
        ("latency.topics.*", "latency of {0}", ""),
        ("deadlines", "deadline and rejection counters", ""),
        ("deadlines.nodes.*", "{0} counters", ""),
        ("deadlines.nodes.*.*", "{0}: {1}", "count"),
        ("delay", "delay prober", ""),
        ("delay.time", "clock of the delay segments", ""),
        ("delay.segments.*", "{0} segment", ""),
        ("delay.wall_segments.*", "{0} segment (wall)", ""),
        ("recording", "recording", ""),
        ("recording.complete", "recording complete (no read warning)", ""),
        ("recording.warnings", "read warnings", ""),
        ("recording.link_stats", "link emulator counters", ""),
        ("recording.link_stats.**", "link emulator: {0}", ""),
        ("recording.hosts.*", "recorder on {0}", ""),
        ("recording.hosts.*.stats_file", "recorder on {0}: stats file present", ""),
        ("recording.hosts.*.total_received", "recorder on {0}: messages received", "count"),
        ("recording.hosts.*.total_lost", "recorder on {0}: messages lost (DDS)", "count"),
        ("recording.hosts.*.lost_by_topic", "recorder on {0}: losses by topic", ""),
        ("recording.hosts.*.lost_by_topic.*", "recorder on {0}: lost on {1}", "count"),
        ("recording.hosts.*.skipped_unknown_types", "recorder on {0}: unknown types skipped", ""),
        ("bag", "recording", ""),
        ("bag.messages", "messages per topic", ""),
        ("bag.path", "bag", ""),
        ("bag.hosts", "hosts", ""),
        ("bag.duration_s", "recorded span of the pipeline stamps", "s"),
        ("bag.messages.*", "messages on {0}", "count"),
        ("run.*", "run: {0}", ""),
    ]  # fmt: skip
    for stat, text in _STAT.items():
        unit = "count" if stat == "samples" else "1" if stat.startswith("fraction") else "m"
        p.append((f"falls.zmp_margin_m.{stat}", f"ZMP margin inside the sole polygon, {text}",
                  unit))  # fmt: skip
        p.append((f"balance.*.{stat}", f"{{0}}, {text}", unit))
    for key, (text, unit) in _SIGNAL.items():
        p.append((f"tracking.effectors.*.*.{key}", f"{{0}} {{1}}: {text}", unit))
        p.append((f"foot_height.*.{key}", f"{{0}} height operator → robot: {text}", unit))
    for kind, text in _LATENCY_KIND.items():
        p.append((f"latency.topics.*.{kind}", f"latency of {{0}}, {text}", ""))
        p.append((f"latency.topics.*.{kind}.*", f"{{0}} {text} {{1}}", ""))
        for stat, (s_text, unit) in _HOP_STAT.items():
            p.append((f"latency.topics.*.{kind}.*.{stat}", f"{{0}} {text} {{1}}: {s_text}",
                      unit))  # fmt: skip
    for stat, (text, unit) in _DELAY_STAT.items():
        p.append((f"delay.segments.*.{stat}", f"{{0}} segment: {text}", unit))
        p.append((f"delay.wall_segments.*.{stat}", f"{{0}} segment (wall): {text}", unit))
    return p


PATTERNS: tuple[tuple[str, str, str], ...] = tuple(_patterns())
_WORDS = {**_MARGIN, **_COMPARISON, "com": "COM"}


def _human(segment: str) -> str:
    if segment.startswith("/"):
        return segment  # a topic name reads as itself
    return _WORDS.get(segment, segment.replace("_", " "))


def _match(pattern: list[str], parts: list[str]) -> list[str] | None:
    captured: list[str] = []
    for i, want in enumerate(pattern):
        if want == "**":
            return [*captured, ".".join(parts[i:])] if len(parts) > i else None
        if i >= len(parts) or (want != "*" and want != parts[i]):
            return None
        if want == "*":
            captured.append(parts[i])
    return captured if len(parts) == len(pattern) else None


def label_for(key: str) -> Label:
    """The :class:`Label` of ``key`` (module doc); raises :class:`UnlabelledMetric`."""
    parts = key.split(".")
    # Most specific first: a pattern with fewer wildcards beats a general one.
    for pattern, text, unit in sorted(PATTERNS, key=lambda p: p[0].count("*")):
        captured = _match(pattern.split("."), parts)
        if captured is not None:
            return Label(text.format(*(_human(c) for c in captured)), unit)
    raise UnlabelledMetric(key)


def thesis_range(key: str, value: float) -> tuple[float, float]:
    """``(lo, hi)`` of the thesis value of ``key`` (:data:`THESIS_RANGES`, else the value)."""
    return THESIS_RANGES.get(key, (value, value))


def verdict(measured: float | None, lo: float, hi: float, tolerance: float = TOLERANCE) -> str:
    """``better`` / ``within`` / ``worse`` / ``unclear`` / ``no data`` (module doc).

    Lower is better; ``[lo, hi]`` is the thesis range, widened by ``tolerance``.
    """
    if lo > hi or tolerance < 0:
        raise ValueError(f"thesis range [{lo}, {hi}] with tolerance {tolerance} is not a range")
    if measured is None or measured != measured:  # None or NaN
        return "no data"
    if measured < 0:
        return "unclear"
    if measured < lo * (1.0 - tolerance):
        return "better"
    if measured > hi * (1.0 + tolerance):
        return "worse"
    return "within"
