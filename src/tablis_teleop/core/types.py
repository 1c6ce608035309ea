"""Plain data types shared by the cores: numpy arrays, SI units, world frame.

These mirror the messages of ``tablis_interfaces`` one to one;
:mod:`tablis_teleop.conversions` is the only module that maps between them.
Arrays are float64; quaternions are (x, y, z, w) and unit length.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

from tablis_teleop.core.errors import InputRejected

Vec = NDArray[np.float64]

QUATERNION_NORM_TOLERANCE = 1e-3


def _vec(values: object, size: int) -> Vec:
    array = np.asarray(values, dtype=np.float64).reshape(-1)
    if array.shape != (size,):
        raise ValueError(f"expected {size} values, got shape {array.shape}")
    return array


@dataclass(frozen=True, eq=False)
class Pose:
    """Rigid pose: ``position_m`` (3,) and unit quaternion ``quaternion_xyzw`` (4,)."""

    position_m: Vec
    quaternion_xyzw: Vec

    @staticmethod
    def identity() -> Pose:
        """Pose at the origin with no rotation."""
        return Pose(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))

    @staticmethod
    def of(position_m: object, quaternion_xyzw: object = (0.0, 0.0, 0.0, 1.0)) -> Pose:
        """Build a pose from any array-likes (copied to float64)."""
        return Pose(_vec(position_m, 3), _vec(quaternion_xyzw, 4))

    def validated(self, name: str) -> Pose:
        """Return self, or raise :class:`InputRejected` naming ``name`` if unusable."""
        if not np.all(np.isfinite(self.position_m)):
            raise InputRejected(f"{name}.position", self.position_m.tolist(), "non-finite")
        if not np.all(np.isfinite(self.quaternion_xyzw)):
            raise InputRejected(f"{name}.orientation", self.quaternion_xyzw.tolist(), "non-finite")
        norm = float(np.linalg.norm(self.quaternion_xyzw))
        if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
            raise InputRejected(
                f"{name}.orientation", self.quaternion_xyzw.tolist(), f"quaternion norm {norm:.6f}"
            )
        return self

    def allclose(self, other: Pose, atol: float = 1e-12) -> bool:
        """Compare positions and rotations (q and -q are the same rotation)."""
        same_rotation = np.allclose(self.quaternion_xyzw, other.quaternion_xyzw, atol=atol) or (
            np.allclose(self.quaternion_xyzw, -other.quaternion_xyzw, atol=atol)
        )
        return bool(np.allclose(self.position_m, other.position_m, atol=atol) and same_rotation)


@dataclass(frozen=True)
class StageStamp:
    """One pipeline stage a sample passed through (wall times in ns, sim time in ns)."""

    stage: str
    received_wall_ns: int
    published_wall_ns: int
    sim_time_ns: int


class ContactIntent(IntEnum):
    """Operator foot contact intent (``WholeBodyTargets.CONTACT_*``)."""

    UNKNOWN = 0
    LANDED = 1
    LIFTED = 2


class FootMode(IntEnum):
    """Balance-assist foot state (``FootState.*``)."""

    SUPPORT = 0
    SWING = 1
    LOCKED_FOR_LANDING = 2
    LANDING = 3


@dataclass(frozen=True, eq=False)
class WholeBodyTargets:
    """Operator intent for COM, head, hands and feet in the world frame."""

    stamp_ns: int
    seq: int
    com: Pose
    head: Pose
    left_hand: Pose
    right_hand: Pose
    left_foot: Pose
    right_foot: Pose
    left_foot_force_n: float = 0.0
    right_foot_force_n: float = 0.0
    left_contact_intent: ContactIntent = ContactIntent.UNKNOWN
    right_contact_intent: ContactIntent = ContactIntent.UNKNOWN
    trace: tuple[StageStamp, ...] = ()
    held_s: float = 0.0  # operator input lost this long, targets held (0 while following)

    POSE_FIELDS = ("com", "head", "left_hand", "right_hand", "left_foot", "right_foot")

    def validated(self) -> WholeBodyTargets:
        """Return self, or raise :class:`InputRejected` on the first unusable field."""
        for name in self.POSE_FIELDS:
            getattr(self, name).validated(name)
        for name in ("left_foot_force_n", "right_foot_force_n", "held_s"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0.0:
                raise InputRejected(name, value, "must be finite and >= 0")
        return self


@dataclass(frozen=True, eq=False)
class FootStateData:
    """One foot's balance-assist state."""

    mode: FootMode
    height_above_floor_m: float
    floor_height_m: float
    measured_contact: bool


@dataclass(frozen=True, eq=False)
class BalanceState:
    """Balance-assist state: COM, DCM/CCM, ZMPs and the predicted support region."""

    stamp_ns: int
    com_m: Vec
    com_velocity_mps: Vec
    dcm_m: Vec
    extended_dcm_m: Vec
    ccm_m: Vec
    zmp_ref_m: Vec
    zmp_measured_m: Vec
    zmp_measured_valid: bool
    support_region_m: Vec  # (N, 2) polygon vertices, counter-clockwise
    omega_radps: float
    landing_delay_s: float
    dcm_margin_m: float
    ccm_margin_m: float
    com_velocity_limited: bool
    left_foot: FootStateData
    right_foot: FootStateData
    rejected_inputs: int = 0
    trace: tuple[StageStamp, ...] = ()


@dataclass(frozen=True, eq=False)
class WholeBodyCommand:
    """Joint-space command with the COM and ZMP of the smoothed posture."""

    stamp_ns: int
    seq: int
    joint_names: tuple[str, ...]
    positions_rad: Vec
    velocities_radps: Vec
    base_pose: Pose
    com_ref_m: Vec
    zmp_ref_m: Vec
    trace: tuple[StageStamp, ...] = ()


@dataclass(frozen=True, eq=False)
class LimbWrench:
    """A 6-axis wrench: ``*_local`` in the sensor frame, ``*_world`` in world axes."""

    force_local_n: Vec = field(default_factory=lambda: np.zeros(3))
    torque_local_nm: Vec = field(default_factory=lambda: np.zeros(3))
    force_world_n: Vec = field(default_factory=lambda: np.zeros(3))
    torque_world_nm: Vec = field(default_factory=lambda: np.zeros(3))
    in_contact: bool = False


LIMBS = ("left_hand", "right_hand", "left_foot", "right_foot")


@dataclass(frozen=True, eq=False)
class LimbWrenches:
    """Wrenches of the four end effectors."""

    stamp_ns: int
    left_hand: LimbWrench
    right_hand: LimbWrench
    left_foot: LimbWrench
    right_foot: LimbWrench
    trace: tuple[StageStamp, ...] = ()


@dataclass(frozen=True)
class FloorHeights:
    """Floor height under each slave foot."""

    stamp_ns: int
    left_floor_height_m: float
    right_floor_height_m: float
    left_detected: bool
    right_detected: bool
    trace: tuple[StageStamp, ...] = ()


@dataclass(frozen=True)
class DelayProbe:
    """A round-trip probe; the reflected/returned wall times are 0 until they happen."""

    seq: int
    segment: str
    sent_wall_ns: int
    reflected_wall_ns: int = 0
    returned_wall_ns: int = 0
    reflected_by: str = ""
    sim_time: bool = False  # the *_sim_ns fields are set (link in sim time)
    sent_sim_ns: int = 0
    due_sim_ns: int = 0  # -1: lost on the way out
    reflected_sim_ns: int = 0  # -1: lost on the way out
    returned_sim_ns: int = 0  # -1: lost on the way back


@dataclass(frozen=True)
class DelayStatistics:
    """Round-trip statistics of one segment over a window (seconds)."""

    stamp_ns: int
    segment: str
    window_s: float
    sent: int
    received: int
    lost: int
    loss_ratio: float
    mean_s: float
    p50_s: float
    p99_s: float
    max_s: float
    min_s: float
    clock: str = "wall"  # the time the round trips are measured in: wall or sim


@dataclass(frozen=True, eq=False)
class LimbHaptics:
    """Cartesian force terms of Eq 5.1 for one limb; each a (6,) wrench [f (N), tau (N m)]."""

    limb: str
    f_slave: Vec = field(default_factory=lambda: np.zeros(6))
    f_react: Vec = field(default_factory=lambda: np.zeros(6))
    f_avoid: Vec = field(default_factory=lambda: np.zeros(6))
    f_horizon: Vec = field(default_factory=lambda: np.zeros(6))
    f_friction: Vec = field(default_factory=lambda: np.zeros(6))
    f_wlimit: Vec = field(default_factory=lambda: np.zeros(6))

    TERMS = ("f_slave", "f_react", "f_avoid", "f_horizon", "f_friction", "f_wlimit")


@dataclass(frozen=True, eq=False)
class HapticState:
    """Every joint-torque term of the TABLIS controller (N m) and the limb force terms."""

    stamp_ns: int
    joint_names: tuple[str, ...]
    tau_gcomp_nm: Vec
    tau_jlimit_nm: Vec
    tau_refpos_nm: Vec
    tau_feedback_nm: Vec
    tau_total_nm: Vec
    limbs: tuple[LimbHaptics, ...]
    feedback_age_s: float
    feedback_stale: bool
    trace: tuple[StageStamp, ...] = ()

    TAU_FIELDS = (
        "tau_gcomp_nm",
        "tau_jlimit_nm",
        "tau_refpos_nm",
        "tau_feedback_nm",
        "tau_total_nm",
    )


# === teleoperation mode (issue 8): /teleop/mode, see core/modes.py ===
class TeleopState(IntEnum):
    """Exclusive teleoperation states (``TeleopMode.*`` / ``SetTeleopMode.*`` constants)."""

    IDLE = 0
    SYNC = 1
    HOLD = 4
    ESTOP = 5


@dataclass(frozen=True)
class TeleopMode:
    """The slave side's current mode: state, options, and why it is so."""

    stamp_ns: int
    state: TeleopState
    dual_arm: bool
    unknown_terrain: bool
    reason: str = ""
    last_request_refused: bool = False
    accepted_changes: int = 0
    refused_requests: int = 0
