"""A small synthetic run written with the project's recorder, with known answers.

10 s at 100 Hz: the assisted targets trail the operator by ``LAG_S``; the
ZMP reference sits ``ZMP_MARGIN_M`` inside a square support region; the robot
falls at ``FALL_TIME_S``; the hands squeeze with ``INTERNAL_N``; the shaped
left-hand feedback oscillates at 4 Hz (mid band), the right at 0.2 Hz; every
sensor message carries a 3-stage trace with known hop times; the delay prober
sees 3 ms (master) and 4 ms (slave) round trips.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from geometry_msgs.msg import Point32
from rclpy.serialization import serialize_message
from tablis_interfaces.msg import (
    BalanceState,
    DelayProbe,
    DelayStatistics,
    HapticState,
    LimbHaptics,
    SlaveGroundTruth,
    SlaveSensors,
    StageStamp,
    WholeBodyTargets,
)

from tablis_teleop.orchestrator.recorder import BagRecorder, project_typestore

RATE_HZ = 100.0
DURATION_S = 10.0
LAG_S = 0.5
ZMP_MARGIN_M = 0.05
FALL_TIME_S = 8.0
INTERNAL_N = 15.0
BAND_AMPLITUDE_N = 5.0
T0_NS = 1_000_000_000_000  # header stamps start here (not at 0)
WALL0_NS = 2_000_000_000  # wall time of the first cycle
RTF = 0.5  # sim seconds per wall second (the traces' wall stamps advance twice as fast)
SHAPING_MID_GAIN = 0.3  # the one changed parameter of the master controller in run.yaml
ALL_TOPICS = ("/operator/targets", "/slave/assisted_targets", "/slave/balance_state",
              "/slave/ground_truth", "/slave/sensors", "/master/haptic_state",
              "/delay/completed", "/delay/statistics")  # fmt: skip
TYPES = {
    "/operator/targets": "WholeBodyTargets", "/slave/assisted_targets": "WholeBodyTargets",
    "/slave/balance_state": "BalanceState", "/slave/ground_truth": "SlaveGroundTruth",
    "/slave/sensors": "SlaveSensors", "/master/haptic_state": "HapticState",
    "/delay/completed": "DelayProbe", "/delay/statistics": "DelayStatistics",
}  # fmt: skip


def _stamp(msg, t_s: float) -> None:
    ns = T0_NS + round(t_s * 1e9)
    stamp = msg.header.stamp if hasattr(msg, "header") else msg
    stamp.sec, stamp.nanosec = divmod(ns, 1_000_000_000)


def _set(p, xyz) -> None:
    p.x, p.y, p.z = (float(v) for v in xyz)


def _targets(t: float) -> WholeBodyTargets:
    m = WholeBodyTargets()
    _stamp(m, t)
    _set(m.com.position, (0.05 * np.sin(2 * np.pi * 0.3 * t), 0.03 * np.sin(2 * np.pi * 0.5 * t),
                          0.8))  # fmt: skip
    # two incommensurate tones: no period within the 3 s lag search (a lag is unique)
    reach = 0.03 * np.sin(2 * np.pi * 0.4 * t) + 0.03 * np.sin(2 * np.pi * 0.13 * t)
    _set(m.left_hand.position, (0.3 + reach, 0.2, 1.0))
    _set(m.right_hand.position, (0.3 + reach, -0.2, 1.0))
    _set(m.left_foot.position, (0.0, 0.1, 0.0))
    _set(m.right_foot.position, (0.0, -0.1, 0.05 * max(0.0, np.sin(2 * np.pi * 0.25 * t))))
    return m


def _balance(t: float) -> BalanceState:
    m = BalanceState()
    _stamp(m, t)
    m.support_region.points = [Point32(x=x, y=y, z=0.0)
                               for x, y in ((-0.1, -0.1), (0.1, -0.1), (0.1, 0.1), (-0.1, 0.1))]  # fmt: skip
    _set(m.zmp_ref, (0.1 - ZMP_MARGIN_M, 0.0, 0.0))
    _set(m.com, (0.01 * t, 0.0, 0.8))
    _set(m.extended_dcm, (0.01 * t + 0.01, 0.0, 0.8))
    _set(m.ccm, (0.01 * t - 0.01, 0.0, 0.8))
    m.dcm_margin_m = 0.02 - 0.01 * t  # leaves the region at 2 s
    m.ccm_margin_m = 0.05
    return m


def _truth(t: float) -> SlaveGroundTruth:
    m = SlaveGroundTruth()
    _stamp(m, t)
    m.base_pose.orientation.w = 1.0
    _set(m.com, (0.05 * np.sin(2 * np.pi * 0.3 * (t - 0.7)), 0.0, 0.8))
    m.zmp_margin_m = 0.06
    m.fallen = t >= FALL_TIME_S
    m.fall_time_s = FALL_TIME_S if m.fallen else 0.0
    m.fall_reason = SlaveGroundTruth.FALL_TILT if m.fallen else SlaveGroundTruth.FALL_NONE
    return m


def _stage(name: str, received_ns: int, published_ns: int, t_s: float) -> StageStamp:
    s = StageStamp(stage=name, received_wall_ns=received_ns, published_wall_ns=published_ns)
    _stamp(s.sim_stamp, t_s)
    return s


def _sensors(t: float, k: int, joint_names, positions) -> SlaveSensors:
    m = SlaveSensors()
    _stamp(m, t)
    m.joint_names = list(joint_names)
    m.positions_rad = [float(v) for v in positions]
    # (rosbags cannot read an empty float64 sequence that Fast-CDR wrote: fill them)
    m.velocities_radps = m.efforts_nm = [0.0] * len(m.positions_rad)
    _set(m.left_hand.world.force, (0.0, 20.0, 0.0))  # pushed away from the right hand
    _set(m.right_hand.world.force, (0.0, -INTERNAL_N, 0.0))
    m.command_timeouts = k // 300  # 3 by the end
    base = WALL0_NS + round(t / RTF * 1e9)
    m.trace = [_stage("operator_tracker", 0, base, t),
               _stage("balance_assist", base + 1_000_000, base + 2_000_000, t),
               _stage("humanoid_sim", base + 4_000_000, base + 5_000_000, t)]  # fmt: skip
    return m


def _haptic(t: float) -> HapticState:
    m = HapticState()
    _stamp(m, t)
    left = LimbHaptics(limb="left_hand")
    _set(left.f_slave.force, (10.0 + BAND_AMPLITUDE_N * np.sin(2 * np.pi * 4.0 * t), 0.0, 0.0))
    right = LimbHaptics(limb="right_hand")
    _set(right.f_slave.force, (BAND_AMPLITUDE_N * np.sin(2 * np.pi * 0.2 * t), 0.0, 0.0))
    m.limbs = [left, right]
    m.joint_names = ["j0"]
    m.tau_gcomp_nm = m.tau_jlimit_nm = m.tau_refpos_nm = m.tau_feedback_nm = [0.0]
    m.tau_total_nm = [0.0]
    m.feedback_stale = t < 1.0
    return m


def _delay(k: int) -> list[tuple[str, object]]:
    out = []
    for segment, rtt_ms in (("master", 3.0), ("slave", 4.0)):
        sent = WALL0_NS + round(k / RATE_HZ / RTF * 1e9)
        out.append(("/delay/completed", DelayProbe(
            seq=k, segment=segment, sent_wall_ns=sent, reflected_wall_ns=sent + 1,
            returned_wall_ns=sent + round(rtt_ms * 1e6), reflected_by="r")))  # fmt: skip
        if k % 100 == 99:
            out.append(("/delay/statistics", DelayStatistics(
                segment=segment, window_s=1.0, sent=100, received=100, lost=0,
                mean_s=rtt_ms * 1e-3, max_s=rtt_ms * 1e-3)))  # fmt: skip
    return out


def run_plan(with_robot: bool = True, link: dict | None = None) -> dict:
    """The run.yaml of the synthetic run: a lockstep plan with one master controller process."""
    controller = {"controller": {"slave": {"shaping": {"mid_gain": SHAPING_MID_GAIN}}},
                  "use_sim_time": True}  # fmt: skip
    return {"graph": "synthetic", "scenario": "unit_test", "link": link,
            "robot": "talos" if with_robot else None, "clock": "lockstep",
            "duration_s": DURATION_S,
            "processes": [{"name": "tablis_controller", "host": "local",
                           "module": "tablis_teleop.nodes.tablis_controller", "params": controller}]}  # fmt: skip


def write_run(root: Path, topics=ALL_TOPICS, robot=None, host: str = "local",
              close: bool = True) -> BagRecorder:  # fmt: skip
    """Write the run into ``root/<host>/`` (+ ``root/run.yaml``); return the recorder.

    With ``robot`` (a RobotModel) the sensors carry its joints at the initial
    posture so the slave's FK can run; otherwise one dummy joint.
    """
    store = project_typestore()
    rec = BagRecorder(root / host, store)
    for topic in topics:
        assert rec.add_topic(topic, f"tablis_interfaces/msg/{TYPES[topic]}")
    if robot is not None:
        joint_names, positions = robot.joint_names, np.asarray(robot.q_initial)[7:]
    else:
        joint_names, positions = ["j0"], [0.0]
    n = int(DURATION_S * RATE_HZ)
    for k in range(n):
        t = k / RATE_HZ
        assisted = _targets(t - LAG_S)  # what the operator did LAG_S ago, stamped now
        _stamp(assisted, t)
        msgs = [("/operator/targets", _targets(t)), ("/slave/assisted_targets", assisted),
                ("/slave/balance_state", _balance(t)), ("/slave/sensors",
                _sensors(t, k, joint_names, positions)), ("/master/haptic_state", _haptic(t))]  # fmt: skip
        if k % 5 == 0:
            msgs.append(("/slave/ground_truth", _truth(t)))
        msgs.extend(_delay(k))
        for topic, msg in msgs:
            if topic in topics:
                rec.write(topic, T0_NS + k * 10_000_000, serialize_message(msg))
    rec.count_lost("/slave/sensors", 7) if "/slave/sensors" in topics else None
    (root / "run.yaml").write_text(yaml.safe_dump(run_plan(robot is not None)))
    if close:
        rec.close()
    return rec
