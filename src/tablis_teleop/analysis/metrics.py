"""Metrics of a recorded run: a :class:`~recording.Recording` in, a ``metrics.json`` dict out.

Every section of the result is present in every run; a section the bag cannot
feed reads ``{"available": false, "reason": ...}``. The layout is fixed by
``metrics.schema.json`` (``SCHEMA_VERSION``) and described in README.md here.

Sources (all optional): falls from ``/slave/ground_truth``; ZMP / DCM / CCM
margins to the predicted support region from ``/slave/balance_state``;
tracking lag (cross-correlation peak, :mod:`signals`) and RMS error per
end effector between ``/operator/targets``, ``/slave/assisted_targets`` and
the slave's forward kinematics (:mod:`slave_motion`); the internal force
between the hands from the hand wrenches; mid-band energy of the fed-back
force (``/master/haptic_state`` shaped ``f_slave``, and the raw
``/slave/limb_wrenches``); per-hop latency from the StageStamp traces
(:mod:`latency`); per-node miss / timeout counters; delay-prober statistics
(:mod:`delay`); recorder losses (``recording_stats.json``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from scipy import signal

from tablis_teleop.analysis.latency import hop_latencies
from tablis_teleop.analysis.recording import EFFECTORS, LIMBS, Recording
from tablis_teleop.analysis.signals import compare, resample
from tablis_teleop.analysis.slave_motion import slave_motion
from tablis_teleop.topics import (
    DELAY_PREFIX,
    MASTER_HAPTIC_STATE,
    OPERATOR_TARGETS,
    SLAVE_ASSISTED_TARGETS,
    SLAVE_BALANCE_STATE,
    SLAVE_GROUND_TRUTH,
    SLAVE_IK_STATE,
    SLAVE_LIMB_WRENCHES,
    SLAVE_SENSORS,
    SLAVE_STABILIZER_STATE,
)

SCHEMA_VERSION = "1.0.0"
SCHEMA_PATH = Path(__file__).with_name("metrics.schema.json")
# Mid band of the fed-back force where the delayed bilateral loop resonates
# (thesis 5.4: keep the static < 1 Hz and the contact > 10 Hz parts).
RESONANCE_BAND_HZ = (1.0, 10.0)
COMPARISONS = {  # name -> (reference topic or "actual", response)
    "operator_to_assisted": (OPERATOR_TARGETS, SLAVE_ASSISTED_TARGETS),
    "assisted_to_actual": (SLAVE_ASSISTED_TARGETS, "actual"),
    "operator_to_actual": (OPERATOR_TARGETS, "actual"),
}
# (metric path, thesis value, thesis text, thesis section / figure)
THESIS = (
    ("tracking.effectors.com.operator_to_assisted.lag_s", 0.6, "≈ 0.6 s", "Fig 3.16"),
    ("tracking.effectors.left_hand.operator_to_actual.lag_s", 0.25, "0.2–0.3 s", "ch. 6 walking"),
    ("tracking.effectors.right_hand.operator_to_actual.lag_s", 0.25, "0.2–0.3 s", "ch. 6 walking"),
    ("foot_height.left_foot.lag_s", 2.0, "≈ 2 s", "ch. 6 walking"),
    ("foot_height.right_foot.lag_s", 2.0, "≈ 2 s", "ch. 6 walking"),
    ("delay.segments.slave.mean_ms", 4.0, "mean ≈ 4 ms", "Fig 5.4"),
    ("delay.segments.master.mean_ms", 3.0, "mean ≈ 3 ms", "Fig 5.4"),
    ("delay.segments.slave.max_ms", 120.0, "spikes up to ≈ 120 ms (interference)", "Fig 5.6"),
)


def skipped(reason: str) -> dict[str, Any]:
    """A section or entry the bag cannot feed."""
    return {"available": False, "reason": reason}


def _missing(rec: Recording, *topics: str) -> str | None:
    absent = [t for t in topics if not rec.has(t, 4)]
    return f"no {', '.join(absent)} in the bag" if absent else None


def _stats(x: np.ndarray) -> dict[str, float]:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {"min": None, "p5": None, "mean": None, "samples": 0}
    return {"min": float(x.min()), "p5": float(np.percentile(x, 5)), "mean": float(x.mean()),
            "samples": int(x.size)}  # fmt: skip


# ------------------------------------------------------------------ motion
def attach_motion(rec: Recording, robot: Any) -> None:
    """FK of the slave (``rec.motion``) at the stamps both sensors and ground truth have."""
    if reason := _missing(rec, SLAVE_SENSORS, SLAVE_GROUND_TRUTH):
        rec.motion_reason = reason
        return
    sensors, truth = rec.series[SLAVE_SENSORS], rec.series[SLAVE_GROUND_TRUTH]
    index = {round(t, 6): i for i, t in enumerate(sensors["t_s"])}
    pairs = [(index[round(t, 6)], j) for j, t in enumerate(truth["t_s"]) if round(t, 6) in index]
    if len(pairs) < 4:
        rec.motion_reason = "sensor and ground-truth stamps do not match"
        return
    si, gi = np.asarray(pairs).T
    names = list(sensors["joint_names"][0])
    missing = [n for n in robot.joint_names if n not in names]
    if missing:
        rec.motion_reason = f"the robot model's joints {missing[:3]} are not in /slave/sensors"
        return
    rec.motion = slave_motion(robot, truth["t_s"][gi], np.asarray(truth["base_pose"])[gi],
                              names, np.asarray(sensors["positions_rad"])[si])  # fmt: skip


def _actual(rec: Recording, effector: str) -> tuple[np.ndarray, np.ndarray] | None:
    if effector == "com" and rec.has(SLAVE_GROUND_TRUTH, 4):
        return rec.col(SLAVE_GROUND_TRUTH, "t_s"), rec.col(SLAVE_GROUND_TRUTH, "com")
    if rec.motion is None or effector == "com":
        return None
    return rec.motion.t_s, rec.motion.frames_m[effector]


def _signal(rec: Recording, source: str, effector: str):
    if source == "actual":
        return _actual(rec, effector)
    if not rec.has(source, 4):
        return None
    return rec.col(source, "t_s"), rec.col(source, effector)


def _comparison(a, b, columns: slice) -> dict[str, Any]:
    if a is None or b is None:
        return skipped("a signal is missing from the bag")
    c = compare(a[0], a[1][:, columns], b[0], b[1][:, columns])
    if c is None:
        overlap_s = 0.0
        if len(a[0]) and len(b[0]):
            overlap_s = min(a[0][-1], b[0][-1]) - max(a[0][0], b[0][0])
        if overlap_s < 2.0:
            return skipped(f"the signals overlap {max(overlap_s, 0.0):.1f} s (2 s needed)")
        return skipped("the reference does not move (RMS < 0.1 mm)")
    return {"available": True, "lag_s": c.lag_s, "rms_error_m": c.rms_error,
            "rms_error_unshifted_m": c.rms_error_unshifted, "correlation": c.correlation,
            "samples": c.samples}  # fmt: skip


# ---------------------------------------------------------------- sections
def falls_metrics(rec: Recording) -> dict[str, Any]:
    """Fall latch, fall time, worst ground-truth ZMP margin and torso tilt."""
    if reason := _missing(rec, SLAVE_GROUND_TRUTH):
        return skipped(reason)
    fallen = rec.col(SLAVE_GROUND_TRUTH, "fallen").astype(bool)
    first = int(np.argmax(fallen)) if fallen.any() else None
    return {
        "available": True, "fallen": bool(fallen.any()),
        "fall_time_s": (float(rec.col(SLAVE_GROUND_TRUTH, "fall_time_s")[first])
                        if first is not None else None),
        "fall_reason": (int(rec.col(SLAVE_GROUND_TRUTH, "fall_reason")[first])
                        if first is not None else 0),
        "zmp_margin_m": _stats(rec.col(SLAVE_GROUND_TRUTH, "zmp_margin_m")),
        "max_torso_tilt_rad": float(rec.col(SLAVE_GROUND_TRUTH, "torso_tilt_rad").max()),
    }  # fmt: skip


def balance_metrics(rec: Recording) -> dict[str, Any]:
    """Margins (m, > 0 inside) of the ZMP, extended DCM and CCM to the predicted support region."""
    if reason := _missing(rec, SLAVE_BALANCE_STATE):
        return skipped(reason)
    out: dict[str, Any] = {"available": True}
    for key in ("zmp_ref_margin_m", "zmp_measured_margin_m", "dcm_margin_m", "ccm_margin_m"):
        x = rec.col(SLAVE_BALANCE_STATE, key)
        inside = x[np.isfinite(x)]
        out[key] = {
            **_stats(x),
            "fraction_outside": float(np.mean(inside < 0)) if inside.size else None,
        }
    out["com_velocity_limited_fraction"] = float(
        rec.col(SLAVE_BALANCE_STATE, "com_velocity_limited").mean()
    )
    return out


def tracking_metrics(rec: Recording) -> dict[str, Any]:
    """Lag and RMS error per end effector for operator -> assisted -> actual (COM: xy only)."""
    if reason := _missing(rec, OPERATOR_TARGETS):
        return skipped(reason)
    effectors = {}
    for eff in EFFECTORS:
        cols = slice(0, 2) if eff == "com" else slice(0, 3)
        effectors[eff] = {
            name: _comparison(_signal(rec, ref, eff), _signal(rec, resp, eff), cols)
            for name, (ref, resp) in COMPARISONS.items()
        }
    return {"available": True, "actual_source": "ground truth COM + FK of /slave/sensors"
            if rec.motion is not None else rec.motion_reason, "effectors": effectors}  # fmt: skip


def foot_height_metrics(rec: Recording) -> dict[str, Any]:
    """Lag of the slave's sole height behind the operator's, and how high each rose (m)."""
    if reason := _missing(rec, OPERATOR_TARGETS):
        return skipped(reason)
    if rec.motion is None:
        return skipped(rec.motion_reason)
    out: dict[str, Any] = {"available": True}
    for foot in ("left_foot", "right_foot"):
        target = (rec.col(OPERATOR_TARGETS, "t_s"), rec.col(OPERATOR_TARGETS, foot))
        actual = (rec.motion.t_s, rec.motion.frames_m[foot])
        entry = _comparison(target, actual, slice(2, 3))
        if entry["available"]:
            entry["target_rise_m"] = float(np.ptp(target[1][:, 2]))
            entry["reached_rise_m"] = float(actual[1][:, 2].max() - actual[1][:10, 2].mean())
        out[foot] = entry
    return out


def internal_force_n(p_left: np.ndarray, p_right: np.ndarray, f_left: np.ndarray,
                     f_right: np.ndarray) -> np.ndarray:  # fmt: skip
    """Squeeze between the hands (N, > 0 compression, < 0 tension), per sample.

    With ``u`` the unit vector from the left to the right hand, an object held
    between the hands pushes the left hand along ``-u`` and the right along
    ``+u``; the internal force is the smaller of the two components,
    ``min(-f_L·u, f_R·u)`` (the part both hands agree on, not a net push).
    """
    axis = p_right - p_left
    norm = np.linalg.norm(axis, axis=1, keepdims=True)
    u = axis / np.where(norm > 1e-6, norm, np.inf)
    return np.minimum(-(f_left * u).sum(axis=1), (f_right * u).sum(axis=1))


def internal_force_metrics(rec: Recording) -> dict[str, Any]:
    """Internal force between the hands from the slave's hand wrenches (world frame)."""
    source = next((t for t in (SLAVE_SENSORS, SLAVE_LIMB_WRENCHES) if rec.has(t, 4)), None)
    if source is None:
        return skipped("no /slave/sensors or /slave/limb_wrenches hand wrenches in the bag")
    t = rec.col(source, "t_s")
    if rec.motion is not None:
        axis_source, tp = "FK of /slave/sensors", rec.motion.t_s
        pl, pr = rec.motion.frames_m["left_hand"], rec.motion.frames_m["right_hand"]
    elif rec.has(SLAVE_ASSISTED_TARGETS, 4):
        axis_source, tp = SLAVE_ASSISTED_TARGETS, rec.col(SLAVE_ASSISTED_TARGETS, "t_s")
        pl = rec.col(SLAVE_ASSISTED_TARGETS, "left_hand")
        pr = rec.col(SLAVE_ASSISTED_TARGETS, "right_hand")
    else:
        return skipped("no hand positions (FK or assisted targets) for the hand-to-hand axis")
    f = internal_force_n(resample(tp, pl, t), resample(tp, pr, t),
                         rec.col(source, "left_hand_force_n"),
                         rec.col(source, "right_hand_force_n"))  # fmt: skip
    return {"available": True, "force_source": source, "axis_source": axis_source,
            "max_n": float(f.max()), "min_n": float(f.min()), "mean_n": float(f.mean()),
            "p95_n": float(np.percentile(f, 95)), "samples": int(f.size)}  # fmt: skip


def _uniform_for_band(
    t_s: np.ndarray, x: np.ndarray, band_hz
) -> tuple[float, np.ndarray, np.ndarray]:
    """(dt, grid, x on it as (M, k)): the finite rows of ``x`` resampled on their median period.

    Raises ValueError when the rate cannot resolve ``band_hz`` or ``x`` is too short.
    """
    t_s, x = np.asarray(t_s, float), np.asarray(x, float).reshape(len(t_s), -1)
    ok = np.isfinite(x).all(axis=1)
    t_s, x = t_s[ok], x[ok]
    if len(t_s) < 16:
        raise ValueError(f"{len(t_s)} finite samples (16 needed)")
    dt = float(np.median(np.diff(t_s)))
    if dt <= 0 or 0.5 / dt <= band_hz[1]:
        raise ValueError(f"sample rate {1 / dt if dt > 0 else 0:.0f} Hz cannot resolve "
                         f"{band_hz[1]} Hz")  # fmt: skip
    if t_s[-1] - t_s[0] < 2.0 / band_hz[0]:
        raise ValueError(f"shorter than {2.0 / band_hz[0]} s")
    grid = np.arange(t_s[0], t_s[-1], dt)
    y = resample(t_s, x, grid).reshape(len(grid), -1)
    return dt, grid, y


def band_energy(t_s: np.ndarray, x: np.ndarray, band_hz=RESONANCE_BAND_HZ) -> dict[str, float]:
    """Power of ``x`` (N, k) in ``band_hz`` (units², Welch PSD integrated), and its share.

    The signal is resampled on its median period; the mean is removed.
    Raises ValueError when the rate cannot resolve the band or it is too short.
    """
    dt, grid, y = _uniform_for_band(t_s, x, band_hz)
    freqs, psd = signal.welch(y, fs=1.0 / dt, axis=0, nperseg=min(len(grid), int(4.0 / dt)),
                              detrend="constant")  # fmt: skip
    psd = psd.reshape(len(freqs), -1).sum(axis=1)
    df = freqs[1] - freqs[0]
    inband = (freqs >= band_hz[0]) & (freqs <= band_hz[1])
    band, total = float(psd[inband].sum() * df), float(psd[1:].sum() * df)
    return {"band_power": band, "band_rms": float(np.sqrt(band)),
            "fraction": band / total if total > 0 else 0.0}  # fmt: skip


def decay_time_s(t_s: np.ndarray, x: np.ndarray, band_hz=RESONANCE_BAND_HZ,
                 fraction: float = 0.2) -> float:  # fmt: skip
    """How long the mid-band oscillation of ``x`` (N, or (N, k)) takes to die out (s).

    ``x`` is resampled on its median period and band-passed (2nd-order
    Butterworth, zero phase) to ``band_hz``; its envelope is the magnitude of
    the analytic signal (summed over channels). The decay time runs from the
    envelope's peak to the first instant after which it stays below
    ``fraction`` of that peak; ``inf`` when it is still above at the end (a
    ring that does not decay within the window). Why not a fitted time
    constant: a limit cycle has none, and this reads the same for both.
    Raises ValueError when the rate cannot resolve the band or ``x`` is too short.
    """
    dt, grid, y = _uniform_for_band(t_s, x, band_hz)
    sos = signal.butter(2, band_hz, btype="bandpass", fs=1.0 / dt, output="sos")
    y = signal.sosfiltfilt(sos, y - y.mean(axis=0), axis=0)
    envelope = np.sqrt((np.abs(signal.hilbert(y, axis=0)) ** 2).sum(axis=1))
    peak = int(np.argmax(envelope))
    if envelope[peak] <= 0.0:
        return 0.0
    above = np.flatnonzero(envelope[peak:] >= fraction * envelope[peak])
    last = peak + int(above[-1])
    if last >= len(grid) - 1:
        return float("inf")
    return float(grid[last + 1] - grid[peak])


def feedback_energy_metrics(rec: Recording) -> dict[str, Any]:
    """Mid-band energy of the fed-back force per limb: shaped (HapticState) and raw (slave)."""
    sources = {"shaped": (MASTER_HAPTIC_STATE, "{}_f_slave_n"),
               "raw": (SLAVE_LIMB_WRENCHES, "{}_force_n")}  # fmt: skip
    if not any(rec.has(topic, 16) for topic, _ in sources.values()):
        return skipped("no /master/haptic_state or /slave/limb_wrenches in the bag")
    limbs: dict[str, Any] = {}
    for limb in LIMBS:
        limbs[limb] = {}
        for kind, (topic, col) in sources.items():
            if not rec.has(topic, 16):
                limbs[limb][kind] = skipped(f"no {topic} in the bag")
                continue
            try:
                e = band_energy(rec.col(topic, "t_s"), rec.col(topic, col.format(limb)))
            except ValueError as exc:
                limbs[limb][kind] = skipped(str(exc))
                continue
            limbs[limb][kind] = {
                "available": True,
                "band_power_n2": e["band_power"],
                "band_rms_n": e["band_rms"],
                "fraction": e["fraction"],
            }
    return {"available": True, "band_hz": list(RESONANCE_BAND_HZ), "limbs": limbs}


def _chain(traces: list[list[Any]]) -> tuple[str, ...]:
    """The most common stage sequence of a topic's traces."""
    chains: dict[tuple[str, ...], int] = {}
    for trace in traces:
        key = tuple(s.stage for s in trace)
        chains[key] = chains.get(key, 0) + 1
    return max(chains, key=chains.__getitem__) if chains else ()


def latency_metrics(rec: Recording) -> dict[str, Any]:
    """Per-stage, per-hop and end-to-end wall-time latency (ms) per traced topic.

    Only the ends of the pipeline are listed: a topic whose stage sequence is
    a prefix of another topic's (an intermediate message of the same chain)
    would repeat the same hops.
    """
    chains = {t: _chain(tr) for t, tr in rec.traces.items() if tr}
    ends = [t for t, c in chains.items()
            if not any(o != t and len(oc) > len(c) and oc[: len(c)] == c
                       for o, oc in chains.items())]  # fmt: skip
    topics = {t: hop_latencies(rec.traces[t]) for t in sorted(ends)}
    topics = {t: v for t, v in topics.items() if v["stages"] or v["hops"]}
    if not topics:
        return skipped("no message with a StageStamp trace in the bag")
    return {"available": True, "topics": topics}


# node -> (topic, [(counter name, column, how)]); "last": cumulative counter
# (its largest value; a restarted node counts from 0 again), "count": rows
# where the column is true / the condition holds.
COUNTERS = {
    "humanoid_sim": (SLAVE_SENSORS, [("command_timeouts", "command_timeouts", "last"),
                                     ("rejected_commands", "rejected_commands", "last")]),
    "slave_stabilizer": (SLAVE_STABILIZER_STATE, [
        ("command_misses", "command_misses", "last"), ("stale_holds", "stale_holds", "last"),
        ("rejected_commands", "rejected_commands", "last"), ("holding_cycles", "mode", "hold")]),
    "balance_assist": (SLAVE_BALANCE_STATE, [("rejected_inputs", "rejected_inputs", "last")]),
    "ik_smoother": (SLAVE_IK_STATE, [("rejected_inputs", "rejected_inputs", "last"),
                                     ("not_converged_cycles", "converged", "false")]),
    "tablis_controller": (MASTER_HAPTIC_STATE,
                          [("feedback_stale_cycles", "feedback_stale", "true")]),
}  # fmt: skip
_MODE_HOLDING = 1  # StabilizerState.MODE_HOLDING


def deadline_metrics(rec: Recording) -> dict[str, Any]:
    """Deadline misses, timeouts and rejections per node, from the counters the nodes publish."""
    nodes: dict[str, dict[str, int]] = {}
    for node, (topic, counters) in COUNTERS.items():
        if not rec.has(topic):
            continue
        nodes[node] = {}
        for name, col, how in counters:
            x = rec.col(topic, col)
            value = {"last": x.max(), "true": (x > 0).sum(), "false": (x == 0).sum(),
                     "hold": (x == _MODE_HOLDING).sum()}[how]  # fmt: skip
            nodes[node][name] = int(value)
    if not nodes:
        return skipped("no node status topic with counters in the bag")
    return {"available": True, "nodes": nodes}


def delay_metrics(rec: Recording) -> dict[str, Any]:
    """Delay-prober round trips per segment (count, mean/p50/p99/max ms, loss ratio).

    ``segments`` are in the time the control loops felt: sim time when the run's
    link was in sim time (then ``wall_segments`` has the real DDS crossing beside
    it), else wall time.
    """
    if not rec.delay and not rec.delay_sim:
        return skipped("no /delay/completed or /delay/statistics in the bag")
    wall = {seg: s.summary() for seg, s in rec.delay.items()}
    if not rec.delay_sim:
        return {"available": True, "time": "wall", "segments": wall}
    sim = {seg: s.summary() for seg, s in rec.delay_sim.items()}
    return {"available": True, "time": "sim", "segments": sim, "wall_segments": wall}


def recording_metrics(rec: Recording) -> dict[str, Any]:
    """Recorder counts per host (received, lost, topics with losses), link stats, warnings."""
    hosts = {}
    for host in rec.hosts:
        stats = rec.recording_stats.get(host)
        if stats is None:
            hosts[host] = {"stats_file": False, "total_received": 0, "total_lost": 0,
                           "lost_by_topic": {}, "skipped_unknown_types": []}  # fmt: skip
            continue
        hosts[host] = {
            "stats_file": True, "total_received": int(stats.get("total_received", 0)),
            "total_lost": int(stats.get("total_lost", 0)),
            "lost_by_topic": {t: int(v["lost"]) for t, v in stats.get("topics", {}).items()
                              if v.get("lost", 0)},
            "skipped_unknown_types": sorted(stats.get("skipped_unknown_types", {})),
        }  # fmt: skip
    return {"available": True, "complete": not rec.warnings, "warnings": list(rec.warnings),
            "hosts": hosts, "link_stats": rec.link_stats}  # fmt: skip


def lookup(metrics: dict[str, Any], dotted: str) -> Any:
    """``metrics["a"]["b"]`` for ``"a.b"``; None if any part is missing."""
    node: Any = metrics
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def thesis_comparison(metrics: dict[str, Any]) -> list[dict[str, Any]]:
    """Our value beside the thesis' for every metric the thesis reports (:data:`THESIS`)."""
    return [{"metric": path, "measured": lookup(metrics, path), "thesis_value": value,
             "thesis_text": text, "source": source}
            for path, value, text, source in THESIS]  # fmt: skip


def compute_metrics(rec: Recording) -> dict[str, Any]:
    """The whole ``metrics.json`` document (call :func:`attach_motion` first for FK metrics)."""
    run = rec.run_config or {}
    stamps = [c["t_s"] for t, c in rec.series.items() if not t.startswith(DELAY_PREFIX)]
    out: dict[str, Any] = {
        "schema_version": SCHEMA_VERSION,
        "bag": {"path": str(rec.path), "hosts": rec.hosts,
                "duration_s": float(max((s[-1] for s in stamps), default=0.0)),
                "messages": {t: len(c["t_s"]) for t, c in sorted(rec.series.items())}},
        "run": {k: run.get(k) for k in ("graph", "scenario", "link", "robot", "clock",
                                        "duration_s")},
        "falls": falls_metrics(rec),
        "balance": balance_metrics(rec),
        "tracking": tracking_metrics(rec),
        "foot_height": foot_height_metrics(rec),
        "internal_force": internal_force_metrics(rec),
        "feedback_energy": feedback_energy_metrics(rec),
        "latency": latency_metrics(rec),
        "deadlines": deadline_metrics(rec),
        "delay": delay_metrics(rec),
        "recording": recording_metrics(rec),
    }  # fmt: skip
    out["thesis"] = thesis_comparison(out)
    return out


def load_schema() -> dict[str, Any]:
    """The JSON Schema of ``metrics.json``."""
    return json.loads(SCHEMA_PATH.read_text())


def validate(metrics: dict[str, Any]) -> None:
    """Raise ``jsonschema.ValidationError`` if ``metrics`` does not follow the schema."""
    import jsonschema

    jsonschema.Draft202012Validator(load_schema()).validate(metrics)


def to_json(metrics: dict[str, Any]) -> str:
    """``metrics`` as JSON text (NaN and inf become null, which the schema allows)."""
    return json.dumps(_finite(metrics), indent=2, allow_nan=False)


def _finite(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_finite(v) for v in x]
    if isinstance(x, float | np.floating):
        return float(x) if np.isfinite(x) else None
    if isinstance(x, np.integer | np.bool_):
        return x.item()
    return x
