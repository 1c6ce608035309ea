"""The only module that knows both the ROS messages and the numpy/dataclass types.

``to_msg(data)`` turns any :mod:`tablis_teleop.core.types` value into its
``tablis_interfaces`` message; ``from_msg(msg)`` does the reverse. Arrays are
copied; nothing here validates beyond shape (validation is the cores' job via
``.validated()``), so a NaN arrives as a NaN and is rejected by the caller.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Point32, Polygon, Quaternion, Vector3, Wrench
from geometry_msgs.msg import Pose as PoseMsg
from std_msgs.msg import Header
from tablis_interfaces import msg as tm

from tablis_teleop.core import types as ct

WORLD_FRAME = "world"


# --- primitives ------------------------------------------------------------
def time_from_ns(stamp_ns: int) -> Time:
    """builtin_interfaces/Time from integer nanoseconds."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def ns_from_time(stamp: Time) -> int:
    """Integer nanoseconds from builtin_interfaces/Time."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def header(stamp_ns: int, frame_id: str = WORLD_FRAME) -> Header:
    """A std_msgs/Header in ``frame_id`` at ``stamp_ns``."""
    return Header(stamp=time_from_ns(stamp_ns), frame_id=frame_id)


def point(values: Iterable[float]) -> Point:
    """geometry_msgs/Point from a 3-vector."""
    x, y, z = (float(v) for v in values)
    return Point(x=x, y=y, z=z)


def vector3(values: Iterable[float]) -> Vector3:
    """geometry_msgs/Vector3 from a 3-vector."""
    x, y, z = (float(v) for v in values)
    return Vector3(x=x, y=y, z=z)


def xyz(msg: Point | Vector3) -> ct.Vec:
    """3-vector from a Point or Vector3."""
    return np.array([msg.x, msg.y, msg.z], dtype=np.float64)


def pose_to_msg(pose: ct.Pose) -> PoseMsg:
    """geometry_msgs/Pose from :class:`~tablis_teleop.core.types.Pose`."""
    qx, qy, qz, qw = (float(v) for v in pose.quaternion_xyzw)
    return PoseMsg(position=point(pose.position_m), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))


def pose_from_msg(msg: PoseMsg) -> ct.Pose:
    """:class:`~tablis_teleop.core.types.Pose` from geometry_msgs/Pose."""
    q = msg.orientation
    return ct.Pose(xyz(msg.position), np.array([q.x, q.y, q.z, q.w], dtype=np.float64))


def wrench_to_msg(force: ct.Vec, torque: ct.Vec) -> Wrench:
    """geometry_msgs/Wrench from force (N) and torque (N m) 3-vectors."""
    return Wrench(force=vector3(force), torque=vector3(torque))


def wrench6_to_msg(wrench: ct.Vec) -> Wrench:
    """geometry_msgs/Wrench from a (6,) [force, torque] vector."""
    return wrench_to_msg(wrench[:3], wrench[3:])


def wrench6_from_msg(msg: Wrench) -> ct.Vec:
    """(6,) [force (N), torque (N m)] from geometry_msgs/Wrench."""
    return np.concatenate([xyz(msg.force), xyz(msg.torque)])


def trace_to_msg(trace: Iterable[ct.StageStamp]) -> list[tm.StageStamp]:
    """StageStamp messages from stage records."""
    return [
        tm.StageStamp(
            stage=s.stage,
            received_wall_ns=int(s.received_wall_ns),
            published_wall_ns=int(s.published_wall_ns),
            sim_stamp=time_from_ns(s.sim_time_ns),
        )
        for s in trace
    ]


def trace_from_msg(trace: Iterable[tm.StageStamp]) -> tuple[ct.StageStamp, ...]:
    """Stage records from StageStamp messages."""
    return tuple(
        ct.StageStamp(s.stage, s.received_wall_ns, s.published_wall_ns, ns_from_time(s.sim_stamp))
        for s in trace
    )


# --- whole-body targets ------------------------------------------------------
def _targets_to_msg(d: ct.WholeBodyTargets) -> tm.WholeBodyTargets:
    msg = tm.WholeBodyTargets(header=header(d.stamp_ns), trace=trace_to_msg(d.trace), seq=d.seq)
    for name in ct.WholeBodyTargets.POSE_FIELDS:
        setattr(msg, name, pose_to_msg(getattr(d, name)))
    msg.left_foot_force_n = float(d.left_foot_force_n)
    msg.right_foot_force_n = float(d.right_foot_force_n)
    msg.left_contact_intent = int(d.left_contact_intent)
    msg.right_contact_intent = int(d.right_contact_intent)
    msg.held_s = float(d.held_s)
    return msg


def _targets_from_msg(m: tm.WholeBodyTargets) -> ct.WholeBodyTargets:
    poses = {name: pose_from_msg(getattr(m, name)) for name in ct.WholeBodyTargets.POSE_FIELDS}
    return ct.WholeBodyTargets(
        stamp_ns=ns_from_time(m.header.stamp),
        seq=m.seq,
        left_foot_force_n=m.left_foot_force_n,
        right_foot_force_n=m.right_foot_force_n,
        left_contact_intent=ct.ContactIntent(m.left_contact_intent),
        right_contact_intent=ct.ContactIntent(m.right_contact_intent),
        trace=trace_from_msg(m.trace),
        held_s=m.held_s,
        **poses,
    )


# --- balance state -------------------------------------------------------------
def _foot_to_msg(d: ct.FootStateData) -> tm.FootState:
    return tm.FootState(
        state=int(d.mode),
        height_above_floor_m=float(d.height_above_floor_m),
        floor_height_m=float(d.floor_height_m),
        measured_contact=bool(d.measured_contact),
    )


def _foot_from_msg(m: tm.FootState) -> ct.FootStateData:
    return ct.FootStateData(
        ct.FootMode(m.state), m.height_above_floor_m, m.floor_height_m, m.measured_contact
    )


_BALANCE_POINTS = ("com_m", "dcm_m", "extended_dcm_m", "ccm_m", "zmp_ref_m", "zmp_measured_m")
_BALANCE_SCALARS = ("omega_radps", "landing_delay_s", "dcm_margin_m", "ccm_margin_m")


def _balance_to_msg(d: ct.BalanceState) -> tm.BalanceState:
    msg = tm.BalanceState(header=header(d.stamp_ns), trace=trace_to_msg(d.trace))
    for name in _BALANCE_POINTS:
        setattr(msg, name.removesuffix("_m"), point(getattr(d, name)))
    msg.com_velocity = vector3(d.com_velocity_mps)
    msg.zmp_measured_valid = bool(d.zmp_measured_valid)
    msg.support_region = Polygon(
        points=[Point32(x=float(x), y=float(y), z=0.0) for x, y in np.asarray(d.support_region_m)]
    )
    for name in _BALANCE_SCALARS:
        setattr(msg, name, float(getattr(d, name)))
    msg.com_velocity_limited = bool(d.com_velocity_limited)
    msg.left_foot = _foot_to_msg(d.left_foot)
    msg.right_foot = _foot_to_msg(d.right_foot)
    msg.rejected_inputs = int(d.rejected_inputs)
    return msg


def _balance_from_msg(m: tm.BalanceState) -> ct.BalanceState:
    points = {name: xyz(getattr(m, name.removesuffix("_m"))) for name in _BALANCE_POINTS}
    scalars = {name: getattr(m, name) for name in _BALANCE_SCALARS}
    region = np.array([[p.x, p.y] for p in m.support_region.points], dtype=np.float64).reshape(
        -1, 2
    )
    return ct.BalanceState(
        stamp_ns=ns_from_time(m.header.stamp),
        com_velocity_mps=xyz(m.com_velocity),
        zmp_measured_valid=m.zmp_measured_valid,
        support_region_m=region,
        com_velocity_limited=m.com_velocity_limited,
        left_foot=_foot_from_msg(m.left_foot),
        right_foot=_foot_from_msg(m.right_foot),
        rejected_inputs=m.rejected_inputs,
        trace=trace_from_msg(m.trace),
        **points,
        **scalars,
    )


# --- whole-body command ---------------------------------------------------------
def _command_to_msg(d: ct.WholeBodyCommand) -> tm.WholeBodyCommand:
    return tm.WholeBodyCommand(
        header=header(d.stamp_ns),
        trace=trace_to_msg(d.trace),
        seq=d.seq,
        joint_names=list(d.joint_names),
        positions_rad=np.asarray(d.positions_rad, dtype=np.float64),
        velocities_radps=np.asarray(d.velocities_radps, dtype=np.float64),
        base_pose=pose_to_msg(d.base_pose),
        com_ref=point(d.com_ref_m),
        zmp_ref=point(d.zmp_ref_m),
    )


def _command_from_msg(m: tm.WholeBodyCommand) -> ct.WholeBodyCommand:
    return ct.WholeBodyCommand(
        stamp_ns=ns_from_time(m.header.stamp),
        seq=m.seq,
        joint_names=tuple(m.joint_names),
        positions_rad=np.array(m.positions_rad, dtype=np.float64),
        velocities_radps=np.array(m.velocities_radps, dtype=np.float64),
        base_pose=pose_from_msg(m.base_pose),
        com_ref_m=xyz(m.com_ref),
        zmp_ref_m=xyz(m.zmp_ref),
        trace=trace_from_msg(m.trace),
    )


# --- limb wrenches -------------------------------------------------------------
def _limb_wrench_to_msg(d: ct.LimbWrench) -> tm.LimbWrench:
    return tm.LimbWrench(
        local=wrench_to_msg(d.force_local_n, d.torque_local_nm),
        world=wrench_to_msg(d.force_world_n, d.torque_world_nm),
        in_contact=bool(d.in_contact),
    )


def _limb_wrench_from_msg(m: tm.LimbWrench) -> ct.LimbWrench:
    return ct.LimbWrench(
        xyz(m.local.force), xyz(m.local.torque), xyz(m.world.force), xyz(m.world.torque),
        m.in_contact,
    )  # fmt: skip


def _wrenches_to_msg(d: ct.LimbWrenches) -> tm.LimbWrenches:
    msg = tm.LimbWrenches(header=header(d.stamp_ns), trace=trace_to_msg(d.trace))
    for limb in ct.LIMBS:
        setattr(msg, limb, _limb_wrench_to_msg(getattr(d, limb)))
    return msg


def _wrenches_from_msg(m: tm.LimbWrenches) -> ct.LimbWrenches:
    limbs = {limb: _limb_wrench_from_msg(getattr(m, limb)) for limb in ct.LIMBS}
    return ct.LimbWrenches(
        stamp_ns=ns_from_time(m.header.stamp), trace=trace_from_msg(m.trace), **limbs
    )


# --- floor heights, delay -------------------------------------------------------
def _floor_to_msg(d: ct.FloorHeights) -> tm.FloorHeights:
    return tm.FloorHeights(
        header=header(d.stamp_ns),
        trace=trace_to_msg(d.trace),
        left_floor_height_m=float(d.left_floor_height_m),
        right_floor_height_m=float(d.right_floor_height_m),
        left_detected=bool(d.left_detected),
        right_detected=bool(d.right_detected),
    )


def _floor_from_msg(m: tm.FloorHeights) -> ct.FloorHeights:
    return ct.FloorHeights(
        ns_from_time(m.header.stamp), m.left_floor_height_m, m.right_floor_height_m,
        m.left_detected, m.right_detected, trace_from_msg(m.trace),
    )  # fmt: skip


_PROBE_FIELDS = tuple(f.name for f in dataclasses.fields(ct.DelayProbe))


def _probe_to_msg(d: ct.DelayProbe) -> tm.DelayProbe:
    return tm.DelayProbe(**{name: getattr(d, name) for name in _PROBE_FIELDS})


def _probe_from_msg(m: tm.DelayProbe) -> ct.DelayProbe:
    return ct.DelayProbe(**{name: getattr(m, name) for name in _PROBE_FIELDS})


_STAT_FIELDS = ("window_s", "sent", "received", "lost", "loss_ratio", "mean_s", "p50_s", "p99_s",
                "max_s", "min_s")  # fmt: skip


def _stats_to_msg(d: ct.DelayStatistics) -> tm.DelayStatistics:
    msg = tm.DelayStatistics(header=header(d.stamp_ns), segment=d.segment, clock=d.clock)
    for name in _STAT_FIELDS:
        value = getattr(d, name)
        setattr(msg, name, float(value) if isinstance(getattr(msg, name), float) else int(value))
    return msg


def _stats_from_msg(m: tm.DelayStatistics) -> ct.DelayStatistics:
    values = {name: getattr(m, name) for name in _STAT_FIELDS}
    return ct.DelayStatistics(
        stamp_ns=ns_from_time(m.header.stamp), segment=m.segment, clock=m.clock or "wall", **values
    )


# --- haptic state ---------------------------------------------------------------
def _limb_haptics_to_msg(d: ct.LimbHaptics) -> tm.LimbHaptics:
    msg = tm.LimbHaptics(limb=d.limb)
    for term in ct.LimbHaptics.TERMS:
        setattr(msg, term, wrench6_to_msg(getattr(d, term)))
    return msg


def _limb_haptics_from_msg(m: tm.LimbHaptics) -> ct.LimbHaptics:
    terms = {term: wrench6_from_msg(getattr(m, term)) for term in ct.LimbHaptics.TERMS}
    return ct.LimbHaptics(limb=m.limb, **terms)


def _haptic_to_msg(d: ct.HapticState) -> tm.HapticState:
    msg = tm.HapticState(
        header=header(d.stamp_ns), trace=trace_to_msg(d.trace), joint_names=list(d.joint_names),
        limbs=[_limb_haptics_to_msg(limb) for limb in d.limbs],
        feedback_age_s=float(d.feedback_age_s), feedback_stale=bool(d.feedback_stale),
    )  # fmt: skip
    for name in ct.HapticState.TAU_FIELDS:
        setattr(msg, name, np.asarray(getattr(d, name), dtype=np.float64))
    return msg


def _haptic_from_msg(m: tm.HapticState) -> ct.HapticState:
    taus = {
        name: np.array(getattr(m, name), dtype=np.float64) for name in ct.HapticState.TAU_FIELDS
    }
    return ct.HapticState(
        stamp_ns=ns_from_time(m.header.stamp), joint_names=tuple(m.joint_names),
        limbs=tuple(_limb_haptics_from_msg(limb) for limb in m.limbs),
        feedback_age_s=m.feedback_age_s, feedback_stale=m.feedback_stale,
        trace=trace_from_msg(m.trace), **taus,
    )  # fmt: skip


_TO_MSG: dict[type, Callable[[Any], Any]] = {
    ct.WholeBodyTargets: _targets_to_msg,
    ct.BalanceState: _balance_to_msg,
    ct.WholeBodyCommand: _command_to_msg,
    ct.LimbWrenches: _wrenches_to_msg,
    ct.FloorHeights: _floor_to_msg,
    ct.DelayProbe: _probe_to_msg,
    ct.DelayStatistics: _stats_to_msg,
    ct.HapticState: _haptic_to_msg,
}
_FROM_MSG: dict[type, Callable[[Any], Any]] = {
    tm.WholeBodyTargets: _targets_from_msg,
    tm.BalanceState: _balance_from_msg,
    tm.WholeBodyCommand: _command_from_msg,
    tm.LimbWrenches: _wrenches_from_msg,
    tm.FloorHeights: _floor_from_msg,
    tm.DelayProbe: _probe_from_msg,
    tm.DelayStatistics: _stats_from_msg,
    tm.HapticState: _haptic_from_msg,
}


def to_msg(data: Any) -> Any:
    """Message for a core data value (see module docstring)."""
    try:
        return _TO_MSG[type(data)](data)
    except KeyError:
        raise TypeError(f"no message for {type(data).__name__}") from None


def from_msg(msg: Any) -> Any:
    """Core data value for a message (see module docstring)."""
    try:
        return _FROM_MSG[type(msg)](msg)
    except KeyError:
        raise TypeError(f"no core type for {type(msg).__name__}") from None


def append_stage(
    trace: Iterable[ct.StageStamp], stage: str, received_wall_ns: int, published_wall_ns: int,
    sim_time_ns: int,
) -> tuple[ct.StageStamp, ...]:  # fmt: skip
    """Return ``trace`` with one more stage record at the end."""
    return (*trace, ct.StageStamp(stage, received_wall_ns, published_wall_ns, sim_time_ns))


# === TABLIS master side (issue 7): MasterState, MotorThermalState, VirtualOperatorState ===
# Added as its own section; the data types live in tablis_teleop.core.haptics.types.
from geometry_msgs.msg import Twist  # noqa: E402

from tablis_teleop.core.haptics import types as ht  # noqa: E402

_MASTER_LIMBS = ct.LIMBS  # left_hand, right_hand, left_foot, right_foot
MASTER_FRAME = "tablis_base"


def twist6_to_msg(twist: ct.Vec) -> Twist:
    """geometry_msgs/Twist from a (6,) [linear (m/s), angular (rad/s)] vector."""
    return Twist(linear=vector3(twist[:3]), angular=vector3(twist[3:]))


def twist6_from_msg(msg: Twist) -> ct.Vec:
    """(6,) [linear, angular] from geometry_msgs/Twist."""
    return np.concatenate([xyz(msg.linear), xyz(msg.angular)])


def _master_state_to_msg(d: ht.MasterState) -> tm.MasterState:
    msg = tm.MasterState(header=header(d.stamp_ns, MASTER_FRAME), trace=trace_to_msg(d.trace))
    for i, limb in enumerate(_MASTER_LIMBS):
        setattr(msg, limb, pose_to_msg(d.poses_master[i]))
        setattr(msg, f"{limb}_twist", twist6_to_msg(d.twists_master[i]))
        setattr(msg, f"{limb}_world", pose_to_msg(d.poses_world[i]))
    msg.odometry = pose_to_msg(d.odometry)
    msg.walked_distance_m = float(d.walked_distance_m)
    msg.left_foot_contact, msg.right_foot_contact = (bool(c) for c in d.foot_contact)
    msg.left_floor_force_n, msg.right_floor_force_n = (float(f) for f in d.floor_force_n)
    msg.left_floor_height_m, msg.right_floor_height_m = (float(h) for h in d.floor_height_m)
    return msg


def _master_state_from_msg(m: tm.MasterState) -> ht.MasterState:
    return ht.MasterState(
        stamp_ns=ns_from_time(m.header.stamp),
        poses_master=tuple(pose_from_msg(getattr(m, limb)) for limb in _MASTER_LIMBS),
        twists_master=np.array([twist6_from_msg(getattr(m, f"{limb}_twist"))
                                for limb in _MASTER_LIMBS]),
        poses_world=tuple(pose_from_msg(getattr(m, f"{limb}_world")) for limb in _MASTER_LIMBS),
        odometry=pose_from_msg(m.odometry), walked_distance_m=m.walked_distance_m,
        foot_contact=(m.left_foot_contact, m.right_foot_contact),
        floor_force_n=(m.left_floor_force_n, m.right_floor_force_n),
        floor_height_m=(m.left_floor_height_m, m.right_floor_height_m),
        trace=trace_from_msg(m.trace),
    )  # fmt: skip


def _thermal_to_msg(d: ht.MotorThermalState) -> tm.MotorThermalState:
    return tm.MotorThermalState(
        header=header(d.stamp_ns, MASTER_FRAME), joint_names=list(d.joint_names),
        winding_temperature_c=np.asarray(d.winding_c, dtype=np.float64),
        housing_temperature_c=np.asarray(d.housing_c, dtype=np.float64),
        current_a=np.asarray(d.current_a, dtype=np.float64),
        torque_limit_nm=np.asarray(d.torque_limit_nm, dtype=np.float64),
        forced_air=[bool(f) for f in d.forced_air],
    )  # fmt: skip


def _thermal_from_msg(m: tm.MotorThermalState) -> ht.MotorThermalState:
    return ht.MotorThermalState(
        stamp_ns=ns_from_time(m.header.stamp), joint_names=tuple(m.joint_names),
        winding_c=np.array(m.winding_temperature_c, dtype=np.float64),
        housing_c=np.array(m.housing_temperature_c, dtype=np.float64),
        current_a=np.array(m.current_a, dtype=np.float64),
        torque_limit_nm=np.array(m.torque_limit_nm, dtype=np.float64),
        forced_air=tuple(bool(f) for f in m.forced_air),
    )  # fmt: skip


def _operator_to_msg(d: ht.VirtualOperatorState) -> tm.VirtualOperatorState:
    return tm.VirtualOperatorState(
        header=header(d.stamp_ns, MASTER_FRAME), intent=d.intent, limbs=list(_MASTER_LIMBS),
        felt=[wrench6_to_msg(w) for w in d.felt_wrench],
        intent_pose=[pose_to_msg(p) for p in d.intent_poses],
        device_pose=[pose_to_msg(p) for p in d.device_poses],
        position_deviation_m=np.asarray(d.position_deviation_m, dtype=np.float64),
        rotation_deviation_rad=np.asarray(d.rotation_deviation_rad, dtype=np.float64),
    )  # fmt: skip


def _operator_from_msg(m: tm.VirtualOperatorState) -> ht.VirtualOperatorState:
    return ht.VirtualOperatorState(
        stamp_ns=ns_from_time(m.header.stamp), intent=m.intent,
        felt_wrench=np.array([wrench6_from_msg(w) for w in m.felt]).reshape(-1, 6),
        intent_poses=tuple(pose_from_msg(p) for p in m.intent_pose),
        device_poses=tuple(pose_from_msg(p) for p in m.device_pose),
        position_deviation_m=np.array(m.position_deviation_m, dtype=np.float64),
        rotation_deviation_rad=np.array(m.rotation_deviation_rad, dtype=np.float64),
    )  # fmt: skip


_TO_MSG[ht.MasterState] = _master_state_to_msg
_TO_MSG[ht.MotorThermalState] = _thermal_to_msg
_TO_MSG[ht.VirtualOperatorState] = _operator_to_msg
_FROM_MSG[tm.MasterState] = _master_state_from_msg
_FROM_MSG[tm.MotorThermalState] = _thermal_from_msg
_FROM_MSG[tm.VirtualOperatorState] = _operator_from_msg
# === end of the TABLIS master section ===


# === slave robot side (issue 4): SlaveSensors, SlaveGroundTruth, StabilizerState ===
# Added as its own section; the data types live in tablis_teleop.core.stabilizer.types.
from geometry_msgs.msg import Twist as _SlaveTwist  # noqa: E402

from tablis_teleop.core.stabilizer import types as st  # noqa: E402


def _quaternion_msg(q: ct.Vec) -> Quaternion:
    x, y, z, w = (float(v) for v in q)
    return Quaternion(x=x, y=y, z=z, w=w)


def _quaternion_xyzw(m: Quaternion) -> ct.Vec:
    return np.array([m.x, m.y, m.z, m.w], dtype=np.float64)


def _slave_sensors_to_msg(d: st.SlaveSensors) -> tm.SlaveSensors:
    msg = tm.SlaveSensors(
        header=header(d.stamp_ns), trace=trace_to_msg(d.trace), joint_names=list(d.joint_names),
        positions_rad=np.asarray(d.positions_rad, dtype=np.float64),
        velocities_radps=np.asarray(d.velocities_radps, dtype=np.float64),
        efforts_nm=np.asarray(d.efforts_nm, dtype=np.float64),
        imu_orientation=_quaternion_msg(d.imu.orientation_xyzw),
        imu_angular_velocity_radps=vector3(d.imu.angular_velocity_radps),
        imu_linear_acceleration_mps2=vector3(d.imu.linear_acceleration_mps2),
        zmp_measured=point(d.zmp_measured_m), zmp_measured_valid=bool(d.zmp_measured_valid),
        command_timeouts=int(d.command_timeouts), rejected_commands=int(d.rejected_commands),
    )  # fmt: skip
    for limb in ct.LIMBS:
        setattr(msg, limb, _limb_wrench_to_msg(getattr(d, limb)))
    return msg


def _slave_sensors_from_msg(m: tm.SlaveSensors) -> st.SlaveSensors:
    imu = st.ImuSample(_quaternion_xyzw(m.imu_orientation), xyz(m.imu_angular_velocity_radps),
                       xyz(m.imu_linear_acceleration_mps2))  # fmt: skip
    return st.SlaveSensors(
        stamp_ns=ns_from_time(m.header.stamp), joint_names=tuple(m.joint_names),
        positions_rad=np.array(m.positions_rad, dtype=np.float64),
        velocities_radps=np.array(m.velocities_radps, dtype=np.float64),
        efforts_nm=np.array(m.efforts_nm, dtype=np.float64), imu=imu,
        zmp_measured_m=xyz(m.zmp_measured), zmp_measured_valid=m.zmp_measured_valid,
        command_timeouts=m.command_timeouts, rejected_commands=m.rejected_commands,
        trace=trace_from_msg(m.trace),
        **{limb: _limb_wrench_from_msg(getattr(m, limb)) for limb in ct.LIMBS},
    )  # fmt: skip


def _ground_truth_to_msg(d: st.SlaveGroundTruth) -> tm.SlaveGroundTruth:
    polygon = Polygon(
        points=[Point32(x=float(x), y=float(y), z=0.0) for x, y in np.asarray(d.support_polygon_m)]
    )
    return tm.SlaveGroundTruth(
        header=header(d.stamp_ns), base_pose=pose_to_msg(d.base_pose),
        base_twist=_SlaveTwist(linear=vector3(d.base_linear_velocity_mps),
                               angular=vector3(d.base_angular_velocity_radps)),
        com=point(d.com_m), com_velocity=vector3(d.com_velocity_mps), support_polygon=polygon,
        zmp_margin_m=float(d.zmp_margin_m), torso_tilt_rad=float(d.torso_tilt_rad),
        fallen=bool(d.fallen), fall_reason=int(d.fall_reason), fall_time_s=float(d.fall_time_s),
    )  # fmt: skip


def _ground_truth_from_msg(m: tm.SlaveGroundTruth) -> st.SlaveGroundTruth:
    polygon = np.array([[p.x, p.y] for p in m.support_polygon.points], dtype=np.float64)
    return st.SlaveGroundTruth(
        stamp_ns=ns_from_time(m.header.stamp), base_pose=pose_from_msg(m.base_pose),
        base_linear_velocity_mps=xyz(m.base_twist.linear),
        base_angular_velocity_radps=xyz(m.base_twist.angular), com_m=xyz(m.com),
        com_velocity_mps=xyz(m.com_velocity), support_polygon_m=polygon.reshape(-1, 2),
        zmp_margin_m=m.zmp_margin_m, torso_tilt_rad=m.torso_tilt_rad, fallen=m.fallen,
        fall_reason=st.FallReason(m.fall_reason), fall_time_s=m.fall_time_s,
    )  # fmt: skip


_STABILIZER_POINTS = ("zmp_ref_m", "zmp_desired_m", "zmp_measured_m", "com_ref_m",
                      "com_measured_m", "dcm_ref_m", "dcm_measured_m")  # fmt: skip
_STABILIZER_VECTORS = ("com_offset_m", "left_foot_rotation_offset_rad",
                       "right_foot_rotation_offset_rad")  # fmt: skip
_STABILIZER_SCALARS = ("left_foot_z_offset_m", "right_foot_z_offset_m", "ik_com_residual_m",
                       "ik_feet_residual_m", "compute_time_s")  # fmt: skip
_STABILIZER_COUNTERS = ("rejected_commands", "command_misses", "stale_holds")


def _stabilizer_field(name: str) -> str:
    """Message field of a record field: points drop their ``_m``, vectors keep their unit."""
    return name.removesuffix("_m") if name in _STABILIZER_POINTS or name == "com_offset_m" else name


def _stabilizer_to_msg(d: st.StabilizerStateData) -> tm.StabilizerState:
    msg = tm.StabilizerState(
        header=header(d.stamp_ns), trace=trace_to_msg(d.trace), mode=int(d.mode),
        support=int(d.support), zmp_measured_valid=bool(d.zmp_measured_valid),
        zmp_error=vector3(d.zmp_error_m), dcm_error=vector3(d.dcm_error_m),
    )  # fmt: skip
    for name in _STABILIZER_POINTS:
        setattr(msg, _stabilizer_field(name), point(getattr(d, name)))
    for name in _STABILIZER_VECTORS:
        setattr(msg, _stabilizer_field(name), vector3(getattr(d, name)))
    for name in _STABILIZER_SCALARS:
        setattr(msg, name, float(getattr(d, name)))
    for name in _STABILIZER_COUNTERS:
        setattr(msg, name, int(getattr(d, name)))
    return msg


def _stabilizer_from_msg(m: tm.StabilizerState) -> st.StabilizerStateData:
    values: dict[str, Any] = {}
    for name in _STABILIZER_POINTS + _STABILIZER_VECTORS:
        values[name] = xyz(getattr(m, _stabilizer_field(name)))
    for name in _STABILIZER_SCALARS + _STABILIZER_COUNTERS:
        values[name] = getattr(m, name)
    return st.StabilizerStateData(
        stamp_ns=ns_from_time(m.header.stamp), mode=st.StabilizerMode(m.mode),
        support=st.SupportState(m.support), zmp_measured_valid=m.zmp_measured_valid,
        trace=trace_from_msg(m.trace), **values,
    )  # fmt: skip


_TO_MSG[st.SlaveSensors] = _slave_sensors_to_msg
_TO_MSG[st.SlaveGroundTruth] = _ground_truth_to_msg
_TO_MSG[st.StabilizerStateData] = _stabilizer_to_msg
_FROM_MSG[tm.SlaveSensors] = _slave_sensors_from_msg
_FROM_MSG[tm.SlaveGroundTruth] = _ground_truth_from_msg
_FROM_MSG[tm.StabilizerState] = _stabilizer_from_msg
# === end of the slave robot section ===


# === teleoperation mode (issue 8): TeleopMode ===
# Added as its own section; the data type lives in tablis_teleop.core.types.
def _teleop_mode_to_msg(d: ct.TeleopMode) -> tm.TeleopMode:
    return tm.TeleopMode(
        header=header(d.stamp_ns), state=int(d.state), dual_arm=bool(d.dual_arm),
        unknown_terrain=bool(d.unknown_terrain), reason=str(d.reason),
        last_request_refused=bool(d.last_request_refused),
        accepted_changes=int(d.accepted_changes), refused_requests=int(d.refused_requests),
    )  # fmt: skip


def _teleop_mode_from_msg(m: tm.TeleopMode) -> ct.TeleopMode:
    return ct.TeleopMode(
        stamp_ns=ns_from_time(m.header.stamp), state=ct.TeleopState(m.state),
        dual_arm=m.dual_arm, unknown_terrain=m.unknown_terrain, reason=m.reason,
        last_request_refused=m.last_request_refused, accepted_changes=m.accepted_changes,
        refused_requests=m.refused_requests,
    )  # fmt: skip


_TO_MSG[ct.TeleopMode] = _teleop_mode_to_msg
_FROM_MSG[tm.TeleopMode] = _teleop_mode_from_msg
# === end of the teleoperation mode section ===
