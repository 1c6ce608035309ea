"""The TABLIS source: master end effectors and virtual-floor odometry → operator samples.

Input: the newest :class:`~tablis_teleop.core.haptics.types.MasterState`
pushed by the node (:meth:`TablisSource.push`). Output, when the tracker
polls (:meth:`TablisSource.sample`), an
:class:`~tablis_teleop.core.operator.sample.OperatorSample`:

* hands and feet: the ``*_world`` poses (the master poses mapped into the
  world by the virtual-floor odometry, so walking on the master advances
  them);
* foot forces: the virtual-floor normal forces under the feet — the
  tracker's contact intent (lifted below 20 N, landed above 50 N) comes from
  them;
* waist (the COM target; thesis 6.2: the operator's own COM is not used in
  TABLIS mode): in the floor plane the middle of both feet in double
  support, the stance foot in single support, held where it was with both
  feet in the air; at the constant ``waist_height_m``. "Over the stance
  foot" is meant on the robot: the tracker moves the robot's COM and feet by
  the operator's displacements, and the master's feet are further apart
  than the robot's, so across the walking direction (the odometry's axes)
  the COM goes only ``support_lateral_ratio`` of the way from the feet's
  middle (at the last double support, so a swing foot stepping sideways
  does not drag it) to the stance foot (robot half stance width / (tracker scale ×
  master half stance width); TALOS on TABLIS: 0.085 / (0.96 × 0.17) ≈ 0.52). The goal jumps by
  half the step width when a foot lifts or lands; the raw target follows
  it at most at ``com_max_speed_mps`` (master sim time), so the sample does
  not jump more than that and the assist's COM low-pass smooths the rest.
  Orientation: the odometry's yaw;
* head: ``head_above_waist_m`` above the waist, waist orientation.

Time: a master state with a stamp not seen before becomes a new sample
stamped with the tracker time of the poll that first sees it (the tracker's
time line, strictly increasing even when the master restarts and its clock
goes back); a poll without a newer master state returns the previous
sample again, which the tracker reads as "no new data", so its dropout
logic holds the robot when the master stream stops.

Master restart (its stamp goes back, or its walked distance does: the
odometry started over at the origin): the new states are re-anchored in
the world — moved and turned in the floor plane so that the middle of the
feet and the heading continue where the last state before the restart
left them — so the robot's targets do not jump back to where the walk
began; ``restarts`` counts them. The same after a gap of at least
``resume_gap_s`` of master time between two states (a link outage while
the operator walked on): the robot resumes from where it held, not with a
leap to where the operator has gone; ``resumes`` counts those.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from tablis_teleop.core.config import param
from tablis_teleop.core.haptics.types import MasterState
from tablis_teleop.core.operator.sample import (
    HEAD,
    LEFT_FOOT,
    LEFT_HAND,
    RIGHT_FOOT,
    RIGHT_HAND,
    WAIST,
    OperatorSample,
    Vec,
    quat_from_rpy,
    quat_multiply,
    yaw_from_quat,
)
from tablis_teleop.core.operator.source import OperatorSource
from tablis_teleop.core.types import Pose

# MasterState.LIMBS order: left_hand, right_hand, left_foot, right_foot.
_ROWS_FROM_LIMBS = (LEFT_HAND, RIGHT_HAND, LEFT_FOOT, RIGHT_FOOT)
_LEFT_FOOT_LIMB, _RIGHT_FOOT_LIMB = 2, 3


@dataclass(frozen=True)
class TablisSourceConfig:
    """How master states become operator samples (module docstring)."""

    waist_height_m: float = param(1.05, "constant waist (COM target) height (m)", lo=0.3, hi=2.0)
    head_above_waist_m: float = param(0.62, "head above the waist (m)", lo=0.0, hi=1.5)
    com_max_speed_mps: float = param(
        0.5, "how fast the raw COM target moves to its goal (m/s, master time)", lo=0.01, hi=100.0
    )
    support_lateral_ratio: float = param(
        1.0, "single support: share of the lateral way from mid-feet to the stance foot",
        lo=0.0, hi=1.0,
    )  # fmt: skip
    resume_gap_s: float = param(
        0.5, "a master-time gap this long (link outage) re-anchors like a restart (s)",
        lo=0.01, hi=60.0,
    )  # fmt: skip


def com_goal_xy(
    state: MasterState,
    previous_xy: Vec | None,
    lateral_ratio: float = 1.0,
    stance_mid_xy: Vec | None = None,
) -> Vec:
    """Floor-plane COM goal: mid-feet (double support), stance foot (single), else held.

    With both feet in the air and no previous target, the mid-feet point. In
    single support the goal is ``mid + R (d_forward, lateral_ratio d_lateral)``
    with ``d`` the stance foot's offset from ``mid`` in the odometry's axes
    (``R`` its yaw), where ``mid`` is ``stance_mid_xy`` — the middle of the
    feet when both were last down — if given, else the current middle. With
    the last double-support middle the goal stays over the stance foot
    wherever the swing foot goes: a swing foot stepping sideways would
    otherwise drag the current middle, and the COM goal with it, off the
    stance foot (house work: a 0.13 m side step pulled the robot's COM 3 cm
    inboard of its stance sole, and the measured ZMP forced the swing foot
    down).
    """
    left = state.poses_world[_LEFT_FOOT_LIMB].position_m[:2]
    right = state.poses_world[_RIGHT_FOOT_LIMB].position_m[:2]
    mid = 0.5 * (left + right)
    left_down, right_down = (bool(c) for c in state.foot_contact)
    if left_down != right_down:
        stance = left if left_down else right
        ref = mid if stance_mid_xy is None else stance_mid_xy
        yaw = yaw_from_quat(state.odometry.quaternion_xyzw)
        c, s = math.cos(yaw), math.sin(yaw)
        d = stance - ref
        forward, lateral = c * d[0] + s * d[1], -s * d[0] + c * d[1]
        lateral *= lateral_ratio
        return ref + np.array([c * forward - s * lateral, s * forward + c * lateral])
    if not left_down and not right_down and previous_xy is not None:
        return previous_xy.copy()
    return mid


def step_toward(current: Vec, goal: Vec, max_step: float) -> Vec:
    """``current`` moved toward ``goal`` by at most ``max_step`` (Euclidean)."""
    delta = goal - current
    distance = float(np.linalg.norm(delta))
    if distance <= max_step:
        return goal.copy()
    return current + delta * (max_step / distance)


def feet_frame(state: MasterState) -> tuple[Vec, float]:
    """(middle of the feet in the floor plane (m), odometry heading (rad)) of ``state``."""
    left = state.poses_world[_LEFT_FOOT_LIMB].position_m[:2]
    right = state.poses_world[_RIGHT_FOOT_LIMB].position_m[:2]
    return 0.5 * (left + right), yaw_from_quat(state.odometry.quaternion_xyzw)


def moved_in_floor_plane(state: MasterState, yaw_rad: float, shift_xy: Vec) -> MasterState:
    """``state`` with its world poses and odometry turned by ``yaw_rad``, then shifted."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    rot = np.array([[c, -s], [s, c]])
    q = quat_from_rpy(0.0, 0.0, yaw_rad)

    def move(pose: Pose) -> Pose:
        p = pose.position_m.copy()
        p[:2] = rot @ p[:2] + shift_xy
        return Pose(p, quat_multiply(q, pose.quaternion_xyzw))

    return replace(
        state, poses_world=tuple(move(p) for p in state.poses_world), odometry=move(state.odometry)
    )


class TablisSource(OperatorSource):
    """Operator samples from the newest master state (module docstring)."""

    def __init__(self, config: TablisSourceConfig | None = None) -> None:
        self.config = config or TablisSourceConfig()
        self.description = "tablis master"
        self._latest: MasterState | None = None
        self._converted_stamp_ns: int | None = None
        self._sample: OperatorSample | None = None
        self._com_xy: Vec | None = None
        self._stance_mid_xy: Vec | None = None  # mid-feet at the last double support
        self._anchor_yaw_rad = 0.0  # re-anchoring after master restarts (module docstring)
        self._anchor_xy = np.zeros(2)
        self._last_raw: MasterState | None = None
        self._last_anchored: MasterState | None = None
        #: Master states pushed in total, and master restarts seen.
        self.pushed = 0
        self.restarts = 0
        self.resumes = 0

    def reset(self) -> None:
        """Forget every master state (the tracker restarted)."""
        self._latest = None
        self._converted_stamp_ns = None
        self._sample = None
        self._com_xy = self._stance_mid_xy = None
        self._anchor_yaw_rad, self._anchor_xy = 0.0, np.zeros(2)
        self._last_raw = self._last_anchored = None

    @property
    def latest(self) -> MasterState | None:
        """The newest master state pushed (None before the first)."""
        return self._latest

    @property
    def sample_stamp_ns(self) -> int | None:
        """Master stamp (ns, master sim time) of the sample ``sample`` returns."""
        return self._converted_stamp_ns

    def push(self, state: MasterState) -> None:
        """Store ``state`` as the newest master state (called by the subscription)."""
        self.pushed += 1
        self._latest = state

    def sample(self, t_s: float) -> OperatorSample | None:
        """The sample of the newest master state; a new one only for a new stamp."""
        state = self._latest
        if state is None or state.stamp_ns == self._converted_stamp_ns:
            return self._sample
        previous_ns = self._converted_stamp_ns
        last = self._last_raw
        if last is not None and (
            state.stamp_ns < last.stamp_ns
            or state.walked_distance_m < last.walked_distance_m - 1e-9
        ):
            self._reanchor(state)
        elif last is not None and state.stamp_ns - last.stamp_ns >= self.config.resume_gap_s * 1e9:
            self._reanchor(state)
            self.restarts -= 1
            self.resumes += 1
        dt_s = 0.0 if previous_ns is None else max(state.stamp_ns - previous_ns, 0) * 1e-9
        anchored = moved_in_floor_plane(state, self._anchor_yaw_rad, self._anchor_xy)
        self._sample = self._convert(t_s, anchored, dt_s)
        self._converted_stamp_ns = state.stamp_ns
        self._last_raw, self._last_anchored = state, anchored
        return self._sample

    def _reanchor(self, state: MasterState) -> None:
        """Place the restarted master's frame where the last state left the feet."""
        self.restarts += 1
        self._stance_mid_xy = None
        if self._last_anchored is None:
            return
        last_mid, last_yaw = feet_frame(self._last_anchored)
        new_mid, new_yaw = feet_frame(state)
        if not (np.isfinite(last_mid).all() and np.isfinite(new_mid).all()):
            return  # keep the old anchor; the tracker rejects non-finite samples anyway
        yaw = last_yaw - new_yaw
        c, s = math.cos(yaw), math.sin(yaw)
        self._anchor_yaw_rad = yaw
        self._anchor_xy = last_mid - np.array([[c, -s], [s, c]]) @ new_mid

    def _convert(self, t_s: float, state: MasterState, dt_s: float) -> OperatorSample:
        c = self.config
        if all(state.foot_contact):
            mid, _ = feet_frame(state)
            if np.isfinite(mid).all():
                self._stance_mid_xy = mid
        goal = com_goal_xy(state, self._com_xy, c.support_lateral_ratio, self._stance_mid_xy)
        if not np.isfinite(goal).all():
            # Bad feet: the tracker rejects this sample (its foot rows are not finite);
            # the COM target must not take the NaN into the next samples.
            com_xy = goal if self._com_xy is None else self._com_xy
        elif self._com_xy is None:
            com_xy = self._com_xy = goal
        else:
            com_xy = self._com_xy = step_toward(self._com_xy, goal, c.com_max_speed_mps * dt_s)
        yaw = yaw_from_quat(state.odometry.quaternion_xyzw)
        waist_q = quat_from_rpy(0.0, 0.0, yaw)
        poses = np.empty((6, 7))
        poses[WAIST, :2] = com_xy
        poses[WAIST, 2] = c.waist_height_m
        poses[WAIST, 3:] = waist_q
        poses[HEAD, :3] = poses[WAIST, :3] + np.array([0.0, 0.0, c.head_above_waist_m])
        poses[HEAD, 3:] = waist_q
        for limb, row in enumerate(_ROWS_FROM_LIMBS):
            pose = state.poses_world[limb]
            poses[row, :3] = pose.position_m
            poses[row, 3:] = pose.quaternion_xyzw
        left_n, right_n = (_force(f) for f in state.floor_force_n)
        return OperatorSample(t_s, poses, left_n, right_n)


def _force(value: float) -> float:
    """A floor force as the sample's sole force: non-finite stays (the tracker rejects it)."""
    value = float(value)
    return value if not math.isfinite(value) else max(value, 0.0)
