"""One pass over a run's bags into per-topic numpy columns (the input of metrics and figures).

``load_recording(path)`` reads every topic the analysis knows (:data:`EXTRACTORS`)
once, turns each message into a row of plain numbers (positions in m, forces
in N, counters), and stacks the rows into columns. Times are the messages'
header stamps in seconds from the first pipeline stamp (sim time in lockstep
runs); the delay prober keeps its own wall-time axis (:mod:`delay`).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from tablis_teleop.analysis.bags import host_bags, read_topics
from tablis_teleop.analysis.delay import DELAY_TOPICS, DelaySamples, delay_samples
from tablis_teleop.analysis.slave_motion import SlaveMotion
from tablis_teleop.core.balance.support_region import ConvexPolygon
from tablis_teleop.topics import (
    DELAY_PREFIX,
    DELAY_STATISTICS,
    MASTER_HAPTIC_STATE,
    MASTER_STATE,
    OPERATOR_TARGETS,
    SLAVE_ASSISTED_TARGETS,
    SLAVE_BALANCE_STATE,
    SLAVE_FLOOR_HEIGHTS,
    SLAVE_GROUND_TRUTH,
    SLAVE_IK_STATE,
    SLAVE_LIMB_WRENCHES,
    SLAVE_SENSORS,
    SLAVE_STABILIZER_STATE,
    SLAVE_WHOLE_BODY_COMMAND,
)

LIMBS = ("left_hand", "right_hand", "left_foot", "right_foot")
EFFECTORS = ("com", "left_hand", "right_hand", "left_foot", "right_foot")


def _xyz(p: Any) -> tuple[float, float, float]:
    return (float(p.x), float(p.y), float(p.z))


def _polygon(poly: Any) -> np.ndarray:
    return np.asarray([[p.x, p.y] for p in poly.points], dtype=float).reshape(-1, 2)


def _margin_m(point: tuple[float, ...], vertices: np.ndarray) -> float:
    """Signed distance of ``point`` inside the polygon (m, > 0 inside); NaN without a polygon."""
    if len(vertices) == 0:
        return float("nan")
    return -ConvexPolygon.from_points(vertices).signed_distance(point[:2])


def _targets(m: Any) -> dict[str, Any]:
    row: dict[str, Any] = {k: _xyz(getattr(m, k).position) for k in EFFECTORS}
    row["left_foot_force_n"] = m.left_foot_force_n
    row["right_foot_force_n"] = m.right_foot_force_n
    return row


def _balance(m: Any) -> dict[str, Any]:
    region = _polygon(m.support_region)
    zmp_ref, zmp_meas = _xyz(m.zmp_ref), _xyz(m.zmp_measured)
    return {
        "com": _xyz(m.com), "dcm": _xyz(m.dcm), "extended_dcm": _xyz(m.extended_dcm),
        "ccm": _xyz(m.ccm), "zmp_ref": zmp_ref, "zmp_measured": zmp_meas,
        "zmp_measured_valid": bool(m.zmp_measured_valid), "support_region": region,
        "dcm_margin_m": m.dcm_margin_m, "ccm_margin_m": m.ccm_margin_m,
        "zmp_ref_margin_m": _margin_m(zmp_ref, region),
        "zmp_measured_margin_m": (_margin_m(zmp_meas, region) if m.zmp_measured_valid
                                  else float("nan")),
        "rejected_inputs": m.rejected_inputs,
        "com_velocity_limited": bool(m.com_velocity_limited),
    }  # fmt: skip


def _limb_forces(m: Any) -> dict[str, Any]:
    return {f"{limb}_force_n": _xyz(getattr(m, limb).world.force) for limb in LIMBS}


def _sensors(m: Any) -> dict[str, Any]:
    return {
        **_limb_forces(m),
        "positions_rad": np.asarray(m.positions_rad, dtype=float),
        "joint_names": tuple(m.joint_names),
        "zmp_measured": _xyz(m.zmp_measured),
        "command_timeouts": m.command_timeouts,
        "rejected_commands": m.rejected_commands,
    }


def _ground_truth(m: Any) -> dict[str, Any]:
    p, o = m.base_pose.position, m.base_pose.orientation
    return {
        "base_pose": (p.x, p.y, p.z, o.x, o.y, o.z, o.w), "com": _xyz(m.com),
        "zmp_margin_m": m.zmp_margin_m, "torso_tilt_rad": m.torso_tilt_rad,
        "fallen": bool(m.fallen), "fall_reason": int(m.fall_reason),
        "fall_time_s": m.fall_time_s,
    }  # fmt: skip


def _stabilizer(m: Any) -> dict[str, Any]:
    return {
        "mode": int(m.mode), "com_ref": _xyz(m.com_ref), "com_measured": _xyz(m.com_measured),
        "dcm_ref": _xyz(m.dcm_ref), "dcm_measured": _xyz(m.dcm_measured),
        "zmp_desired": _xyz(m.zmp_desired), "command_misses": m.command_misses,
        "stale_holds": m.stale_holds, "rejected_commands": m.rejected_commands,
    }  # fmt: skip


def _ik(m: Any) -> dict[str, Any]:
    res = np.asarray(m.position_residual_m, dtype=float)
    return {"converged": bool(m.converged), "iterations": m.iterations,
            "compute_time_s": m.compute_time_s, "rejected_inputs": m.rejected_inputs,
            "max_position_residual_m": float(res.max()) if res.size else 0.0}  # fmt: skip


def _command(m: Any) -> dict[str, Any]:
    return {"com_ref": _xyz(m.com_ref), "zmp_ref": _xyz(m.zmp_ref)}


def _floor(m: Any) -> dict[str, Any]:
    return {
        "left_floor_height_m": m.left_floor_height_m,
        "right_floor_height_m": m.right_floor_height_m,
        "left_detected": bool(m.left_detected),
        "right_detected": bool(m.right_detected),
    }


def _haptic(m: Any) -> dict[str, Any]:
    row: dict[str, Any] = {f"{limb}_f_slave_n": (np.nan,) * 3 for limb in LIMBS}
    for limb in m.limbs:
        if limb.limb in LIMBS:
            row[f"{limb.limb}_f_slave_n"] = _xyz(limb.f_slave.force)
    row["feedback_stale"] = bool(m.feedback_stale)
    row["feedback_age_s"] = m.feedback_age_s
    row["tau_feedback_nm"] = float(np.linalg.norm(np.asarray(m.tau_feedback_nm, dtype=float)))
    return row


def _master(m: Any) -> dict[str, Any]:
    row: dict[str, Any] = {k: _xyz(getattr(m, f"{k}_world").position) for k in LIMBS}
    for side in ("left", "right"):
        row[f"{side}_floor_force_n"] = getattr(m, f"{side}_floor_force_n")
        row[f"{side}_floor_height_m"] = getattr(m, f"{side}_floor_height_m")
        row[f"{side}_foot_contact"] = bool(getattr(m, f"{side}_foot_contact"))
    return row


def _delay_statistics(m: Any) -> dict[str, Any]:
    return {"segment": m.segment, "mean_s": m.mean_s, "max_s": m.max_s, "lost": m.lost}


# topic -> (message type, row extractor); the analysis reads only these.
EXTRACTORS: dict[str, tuple[str, Callable[[Any], dict[str, Any]]]] = {
    OPERATOR_TARGETS: ("WholeBodyTargets", _targets),
    SLAVE_ASSISTED_TARGETS: ("WholeBodyTargets", _targets),
    SLAVE_BALANCE_STATE: ("BalanceState", _balance),
    SLAVE_SENSORS: ("SlaveSensors", _sensors),
    SLAVE_GROUND_TRUTH: ("SlaveGroundTruth", _ground_truth),
    SLAVE_STABILIZER_STATE: ("StabilizerState", _stabilizer),
    SLAVE_IK_STATE: ("IkState", _ik),
    SLAVE_WHOLE_BODY_COMMAND: ("WholeBodyCommand", _command),
    SLAVE_LIMB_WRENCHES: ("LimbWrenches", _limb_forces),
    SLAVE_FLOOR_HEIGHTS: ("FloorHeights", _floor),
    MASTER_HAPTIC_STATE: ("HapticState", _haptic),
    MASTER_STATE: ("MasterState", _master),
    DELAY_STATISTICS: ("DelayStatistics", _delay_statistics),
}


@dataclass
class Recording:
    """Everything the metrics and figures read from one run."""

    path: Path
    hosts: list[str]
    series: dict[str, dict[str, Any]]  # topic -> column -> array (rows in log order); "t_s"
    traces: dict[str, list[list[Any]]]  # topic -> StageStamp lists of its messages
    delay: dict[str, DelaySamples]  # round trips in wall time
    run_config: dict[str, Any] | None
    recording_stats: dict[str, dict[str, Any]]  # host -> recording_stats.json
    link_stats: dict[str, Any] | None
    warnings: list[str] = field(default_factory=list)
    delay_sim: dict[str, DelaySamples] = field(default_factory=dict)  # link in sim time only
    t0_s: float = 0.0  # header stamp subtracted from every "t_s" column
    motion: SlaveMotion | None = None  # FK of the slave (see attach_motion)
    motion_reason: str = "no slave sensors and ground truth in the bag"

    def has(self, topic: str, min_rows: int = 1) -> bool:
        """``topic`` was recorded with at least ``min_rows`` messages."""
        return len(self.series.get(topic, {}).get("t_s", ())) >= min_rows

    def col(self, topic: str, name: str) -> np.ndarray:
        """One column as a float array (rows × components)."""
        return np.asarray(self.series[topic][name], dtype=float)

    @property
    def robot_name(self) -> str | None:
        """The robot of the run (run.yaml), if recorded."""
        return (self.run_config or {}).get("robot")

    @property
    def robot(self) -> str:
        """The robot the run drove: run.yaml's, else the default one."""
        from tablis_teleop.core.kinematics.robot_names import DEFAULT_ROBOT

        return self.robot_name or DEFAULT_ROBOT


def run_robot(bag: Path) -> str:
    """The robot a recorded run drove (its run.yaml, beside or above the bag), else the default."""
    from tablis_teleop.core.kinematics.robot_names import DEFAULT_ROBOT

    for run_file in (bag / "run.yaml", bag.parent / "run.yaml"):
        try:
            robot = yaml.safe_load(run_file.read_text()).get("robot")
        except (OSError, yaml.YAMLError, AttributeError):
            continue
        if isinstance(robot, str) and robot:
            return robot
    return DEFAULT_ROBOT


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def expected_messages(path: Path) -> int:
    """How many messages of the analysed topics the recorder counted (for a progress bar)."""
    wanted = set(EXTRACTORS) | set(DELAY_TOPICS)
    total = 0
    for bag in host_bags(path).values():
        stats = _read_json(bag / "recording_stats.json") or {}
        total += sum(v.get("received", 0) for t, v in stats.get("topics", {}).items()
                     if t in wanted)  # fmt: skip
    return total


def _one_host_per_topic(got: dict[tuple[str, str], list]) -> dict[str, list]:
    """Each topic from the host that recorded most of it.

    In a two-host run both recorders may see a topic (the publisher's host
    and, across the link, the other one): merging them would count every
    message twice and interleave two copies in time.
    """
    best: dict[str, tuple[str, list]] = {}
    for (topic, host), entries in got.items():
        if topic not in best or len(entries) > len(best[topic][1]):
            best[topic] = (host, entries)
    return {topic: entries for topic, (_host, entries) in best.items()}


def load_recording(path: Path, on_message: Callable[[], None] | None = None) -> Recording:
    """Read the run at ``path`` (run directory or single bag); see the module docstring.

    Raises :class:`~tablis_teleop.analysis.bags.BagError` if there is no bag;
    an incomplete bag is read up to its last complete chunk (``warnings``).
    """
    path = Path(path)
    bags = host_bags(path)
    warnings: list[str] = []
    # (topic, host) -> [(stamp_s, row, trace, message: delay topics only)]
    got: dict[tuple[str, str], list[tuple[float, Any, list[Any] | None, Any]]] = {}
    topics = tuple(EXTRACTORS) + tuple(t for t in DELAY_TOPICS if t not in EXTRACTORS)
    for host, topic, _log_ns, msg in read_topics(path, topics, warnings):
        if on_message is not None:
            on_message()
        header = getattr(msg, "header", None)  # (DelayProbe has none)
        stamp_s = header.stamp.sec + header.stamp.nanosec * 1e-9 if header else 0.0
        row = EXTRACTORS[topic][1](msg) if topic in EXTRACTORS else None
        trace = list(msg.trace) if getattr(msg, "trace", None) else None
        kept = msg if topic in DELAY_TOPICS else None
        got.setdefault((topic, host), []).append((stamp_s, row, trace, kept))
    chosen = _one_host_per_topic(got)
    delay_msgs = [(t, e[3]) for t in DELAY_TOPICS if t in chosen for e in chosen[t]]
    rows: dict[str, list[dict[str, Any]]] = {}
    stamps: dict[str, list[float]] = {}
    traces: dict[str, list[list[Any]]] = {}
    for topic, entries in chosen.items():
        if topic not in EXTRACTORS:
            continue
        entries = sorted(entries, key=lambda e: e[0])  # stable: log order within a stamp
        rows[topic] = [e[1] for e in entries]
        stamps[topic] = [e[0] for e in entries]
        if any(e[2] for e in entries):
            traces[topic] = [e[2] for e in entries if e[2]]
    pipeline = [s[0] for t, s in stamps.items() if s and not t.startswith(DELAY_PREFIX)]
    t0 = min(pipeline) if pipeline else 0.0
    series: dict[str, dict[str, Any]] = {}
    for topic, topic_rows in rows.items():
        offset = 0.0 if topic.startswith(DELAY_PREFIX) else t0
        cols: dict[str, Any] = {"t_s": np.asarray(stamps[topic]) - offset}
        for key in topic_rows[0]:
            values = [r[key] for r in topic_rows]
            cols[key] = values if key in ("support_region", "joint_names", "segment") else (
                np.asarray(values))  # fmt: skip
        series[topic] = cols
    run_file = path / "run.yaml" if (path / "run.yaml").is_file() else path.parent / "run.yaml"
    run_config = None
    if run_file.is_file():
        try:
            run_config = yaml.safe_load(run_file.read_text())
        except yaml.YAMLError as exc:
            warnings.append(f"{run_file}: not readable YAML ({exc}); run configuration unknown")
        if not isinstance(run_config, dict):
            run_config = None
    link = path / "link_stats.json" if path.is_dir() else None
    return Recording(
        path=path, hosts=list(bags), series=series, traces=traces,
        delay=delay_samples(delay_msgs), delay_sim=delay_samples(delay_msgs, "sim"),
        run_config=run_config,
        recording_stats={h: s for h, b in bags.items()
                         if (s := _read_json(b / "recording_stats.json")) is not None},
        link_stats=_read_json(link) if link is not None else None,
        warnings=warnings, t0_s=t0,
    )  # fmt: skip
