"""Metrics of a unilateral run: falls, tracking lag and error, per-hop latency.

Compares what the operator asked (``/operator/targets``, already retargeted to
the robot), what the assist let through (``/slave/assisted_targets``) and what
the robot did (forward kinematics of ``/slave/sensors`` joints on the true
base pose of ``/slave/ground_truth``). Times are the messages' header stamps
(sim time in lockstep runs). Thesis reference values sit beside ours.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from tablis_teleop.analysis.bags import read_topics
from tablis_teleop.analysis.latency import hop_latencies
from tablis_teleop.analysis.signals import compare
from tablis_teleop.analysis.slave_motion import slave_motion
from tablis_teleop.conversions import ns_from_time
from tablis_teleop.core.kinematics.robot_model import RobotModel
from tablis_teleop.topics import (
    OPERATOR_TARGETS,
    SLAVE_ASSISTED_TARGETS,
    SLAVE_GROUND_TRUTH,
    SLAVE_SENSORS,
)

THESIS = {
    "com_lag_input_to_modified_s": 0.6,  # Fig 3.16 (VIVE -> JAXON)
}
TOPICS = (OPERATOR_TARGETS, SLAVE_ASSISTED_TARGETS, SLAVE_SENSORS, SLAVE_GROUND_TRUTH)


def _position(pose_or_point) -> list[float]:
    p = getattr(pose_or_point, "position", pose_or_point)
    return [p.x, p.y, p.z]


def _pose7(pose) -> list[float]:
    o = pose.orientation
    return [*_position(pose), o.x, o.y, o.z, o.w]


def load_unilateral(bag: Path) -> dict[str, Any]:
    """Arrays per topic, keyed by header stamp (s)."""
    targets: dict[str, list] = {"t": [], "com": [], "left_hand": [], "right_hand": [],
                                "left_foot": [], "right_foot": []}  # fmt: skip
    assisted: dict[str, list] = {k: [] for k in targets}
    sensors: dict[int, tuple] = {}
    truth: dict[int, tuple] = {}
    traces = []
    joint_names: list[str] = []
    for _host, topic, _log_ns, msg in read_topics(bag, TOPICS):
        stamp_ns = ns_from_time(msg.header.stamp)
        if topic in (OPERATOR_TARGETS, SLAVE_ASSISTED_TARGETS):
            store = targets if topic == OPERATOR_TARGETS else assisted
            store["t"].append(stamp_ns * 1e-9)
            for key in ("com", "left_hand", "right_hand", "left_foot", "right_foot"):
                store[key].append(_position(getattr(msg, key)))
        elif topic == SLAVE_SENSORS:
            joint_names = list(msg.joint_names)
            sensors[stamp_ns] = np.asarray(msg.positions_rad, dtype=float)
            traces.append(list(msg.trace))
        else:
            truth[stamp_ns] = (_pose7(msg.base_pose), _position(msg.com), bool(msg.fallen),
                               float(msg.fall_time_s), float(msg.zmp_margin_m))  # fmt: skip
    return {
        "targets": {k: np.asarray(v, dtype=float) for k, v in targets.items()},
        "assisted": {k: np.asarray(v, dtype=float) for k, v in assisted.items()},
        "sensors": sensors,
        "truth": truth,
        "joint_names": joint_names,
        "traces": traces,
    }


def _cmp(name, t_a, a, t_b, b) -> dict[str, Any]:
    c = compare(t_a, a, t_b, b)
    if c is None:
        return {"skipped": f"{name}: too short or no motion to compare"}
    return {
        "lag_s": c.lag_s,
        "rms_error_m": c.rms_error,
        "rms_error_unshifted_m": c.rms_error_unshifted,
        "correlation": c.correlation,
    }


def unilateral_metrics(bag: Path, robot: RobotModel) -> dict[str, Any]:
    """Every unilateral metric the bag allows (see module docstring)."""
    d = load_unilateral(bag)
    out: dict[str, Any] = {"thesis": THESIS}
    stamps = sorted(set(d["sensors"]) & set(d["truth"]))
    truth = d["truth"]
    if truth:
        fallen = [v for v in truth.values() if v[2]]
        out["fall"] = {"fallen": bool(fallen), "fall_time_s": fallen[0][3] if fallen else None,
                       "min_zmp_margin_m": float(min(v[4] for v in truth.values()))}  # fmt: skip
    tg, asst = d["targets"], d["assisted"]
    if len(tg["t"]) and len(asst["t"]):
        out["com_input_to_modified"] = _cmp("com", tg["t"], tg["com"][:, :2], asst["t"],
                                            asst["com"][:, :2])  # fmt: skip
    if stamps and len(tg["t"]):
        t = np.asarray(stamps, dtype=float) * 1e-9
        base = np.asarray([truth[s][0] for s in stamps])
        joints = np.stack([d["sensors"][s] for s in stamps])
        motion = slave_motion(robot, t, base, d["joint_names"], joints)
        actual_com = np.asarray([truth[s][1] for s in stamps])
        out["com_input_to_actual"] = _cmp("com", tg["t"], tg["com"][:, :2], t, actual_com[:, :2])
        for hand in ("left_hand", "right_hand"):
            out[hand] = _cmp(hand, tg["t"], tg[hand], t, motion.frames_m[hand])
            speed = np.linalg.norm(np.gradient(motion.frames_m[hand], t, axis=0), axis=1)
            out[hand]["peak_speed_mps"] = float(np.percentile(speed, 99.5)) if len(speed) else 0.0
        for foot in ("left_foot", "right_foot"):
            z_target, z_actual = tg[foot][:, 2], motion.frames_m[foot][:, 2]
            out[f"{foot}_height"] = _cmp(foot, tg["t"], z_target, t, z_actual)
            out[f"{foot}_height"]["max_target_m"] = float(z_target.max() - z_target.min())
            out[f"{foot}_height"]["max_reached_m"] = float(z_actual.max() - z_actual[:10].mean())
    if d["traces"]:
        out["latency"] = hop_latencies(d["traces"])
    return out
