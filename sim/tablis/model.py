"""TABLIS from one parametric description: ``tablis.yaml`` → URDF → Pinocchio model.

The description (``sim/tablis/tablis.yaml``, documented there) holds the
dimensions, link masses, motors and the 14 joint kinds of thesis Fig 4.8;
:func:`load_tablis` checks it, writes the URDF under ``build/tablis/``
(named by the hash of its text, written atomically, so concurrent processes
share it) and builds a :class:`TablisModel`: the core's
:class:`~tablis_teleop.core.haptics.model.MasterModel` plus what only the
simulator needs (armature, friction, gear ratios, motors).

The kinematic tree (zero posture: legs straight down, upper arms down,
forearms forward)::

    base_frame (stand, fixed to the world) ─ pelvis (saddle)
      ├ {left,right}: hip_yaw(z) hip_roll(x) hip_pitch(y) knee_pitch(y)
      │               ankle_pitch(y) ankle_roll(x) ─ pedal   (sole frame)
      └ waist_yaw(z) ─ torso
          └ {left,right}: shoulder_pitch(y) shoulder_roll(x) shoulder_yaw(z)
                          elbow_pitch(y) wrist_yaw(z) wrist_pitch(y) wrist_roll(x) ─ grip

Per joint: continuous torque = motor continuous torque x gear ratio (Tab 4.6);
URDF effort limit = ``peak_torque_ratio`` x continuous; armature from Tab 4.7
(``armature_rule``); Coulomb and viscous friction (URDF ``<dynamics>``).
The home posture is solved from the home end-effector positions (level
feet and grips) by damped least squares.

Every problem in the description raises
:class:`~tablis_teleop.core.errors.ConfigError` naming the file and the key
(``joints.knee_pitch.upper_deg``, ``masses``, ...), before anything is written.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import yaml

from sim.tablis.intents import HomePose
from tablis_teleop.core.config import config_from_mapping, param, require, safe_load_unique
from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.haptics.controller import JointThermal
from tablis_teleop.core.haptics.model import MasterModel
from tablis_teleop.core.haptics.thermal import MOTOR_THERMAL
from tablis_teleop.core.types import LIMBS
from tablis_teleop.paths import REPO_ROOT

DEFAULT_DESCRIPTION = Path(__file__).resolve().parent / "tablis.yaml"
DEFAULT_CACHE_DIR = REPO_ROOT / "build" / "tablis"

LEG_KINDS = ("hip_yaw", "hip_roll", "hip_pitch", "knee_pitch", "ankle_pitch", "ankle_roll")
ARM_KINDS = (
    "shoulder_pitch",
    "shoulder_roll",
    "shoulder_yaw",
    "elbow_pitch",
    "wrist_yaw",
    "wrist_pitch",
    "wrist_roll",
)
JOINT_KINDS = (*LEG_KINDS, "waist_yaw", *ARM_KINDS)
SIDES = ("left", "right")
#: The 27 joints in Pinocchio (depth-first) order.
JOINT_NAMES = (
    *(f"left_{k}" for k in LEG_KINDS),
    *(f"right_{k}" for k in LEG_KINDS),
    "waist_yaw",
    *(f"left_{k}" for k in ARM_KINDS),
    *(f"right_{k}" for k in ARM_KINDS),
)
#: End-effector frames (URDF links) in ``LIMBS`` order.
EE_FRAMES = ("left_grip", "right_grip", "left_pedal", "right_pedal")
SADDLE_FRAME = "saddle"
ARMATURE_RULES = ("tab_4_7", "n_squared")
_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
_GCM2_TO_KGM2 = 1e-7


def _require_point(cls_name: str, key: str, value: tuple[float, ...]) -> None:
    # (A fixed-length tuple[float, float, float] field would be the natural
    # type, but config_from_mapping mis-coerces those; see the issue note.)
    require(len(value) == 3, cls_name, key, value, "expected 3 numbers [x, y, z] (m)")


@dataclass(frozen=True)
class MotorSpec:
    """A motor type (Tab 4.5 / 4.6)."""

    continuous_torque_nm: float = param(description="max continuous motor torque (N m)", lo=1e-6)
    rotor_inertia_gcm2: float = param(description="rotor inertia (g cm^2)", lo=0.0)
    mass_kg: float = param(description="motor mass (kg)", lo=0.0)


@dataclass(frozen=True)
class JointSpec:
    """One joint kind; limits are the left side's."""

    axis: str = param(description="rotation axis in the link frame", choices=("x", "y", "z"))
    lower_deg: float = param(description="lower position limit (deg)", lo=-180.0, hi=180.0)
    upper_deg: float = param(description="upper position limit (deg)", lo=-180.0, hi=180.0)
    gear_ratio: float = param(description="motor turns per joint turn (Tab 4.6)", lo=1.0)
    motor: str = param(description="key into motors")
    rotor_inertia_gcm2: float = param(description="Tab 4.7 total (g cm^2)", lo=0.0)
    coulomb_friction_nm: float = param(description="Coulomb friction (N m)", lo=0.0)
    viscous_friction_nms: float = param(description="viscous friction (N m s/rad)", lo=0.0)
    velocity_radps: float = param(description="velocity limit (rad/s)", lo=0.1)
    forced_air: bool = param(False, "motor cooled by a fan (thesis 4.6.1)")

    def __post_init__(self) -> None:
        require(
            self.lower_deg < self.upper_deg,
            "JointSpec",
            "upper_deg",
            self.upper_deg,
            f"must be above lower_deg {self.lower_deg}",
        )


@dataclass(frozen=True)
class OperatorDims:
    """The operator the cockpit is sized for (master frame, seated)."""

    height_m: float = param(1.70, "stature (m)", lo=1.0, hi=2.2)
    hip_height_m: float = param(0.80, "seated hip joint centre height (m)", lo=0.3, hi=1.2)
    hip_half_width_m: float = param(0.10, "hip joint centre |y| (m)", lo=0.0, hi=0.3)
    thigh_m: float = param(0.42, "hip to knee (m)", lo=0.1, hi=1.0)
    shank_m: float = param(0.42, "knee to ankle (m)", lo=0.1, hi=1.0)
    ankle_height_m: float = param(0.08, "ankle above the sole (m)", lo=0.0, hi=0.3)
    shoulder_m: tuple[float, ...] = param((0.0, 0.19, 1.35), "left shoulder centre (m)")
    upper_arm_m: float = param(0.32, "shoulder to elbow (m)", lo=0.1, hi=1.0)
    forearm_to_grip_m: float = param(0.29, "elbow to the grip centre (m)", lo=0.1, hi=1.0)

    def __post_init__(self) -> None:
        _require_point("OperatorDims", "shoulder_m", self.shoulder_m)


@dataclass(frozen=True)
class Geometry:
    """Exoskeleton dimensions (see tablis.yaml)."""

    saddle_height_m: float = param(description="saddle surface height (m)", lo=0.1, hi=2.0)
    hip_height_m: float = param(description="hip axes height (m)", lo=0.1, hi=2.0)
    hip_half_width_m: float = param(description="hip axes |y| (m)", lo=0.0, hi=0.5)
    thigh_m: float = param(description="hip to knee axis (m)", lo=0.05, hi=1.5)
    shank_m: float = param(description="knee to ankle axis (m)", lo=0.05, hi=1.5)
    ankle_to_sole_m: float = param(description="ankle axes to the sole frame (m)", lo=0.0, hi=0.5)
    waist_height_m: float = param(description="waist yaw joint height (m)", lo=0.1, hi=2.0)
    shoulder_m: tuple[float, ...] = param(description="left shoulder from waist (m)")
    upper_arm_m: float = param(description="shoulder to elbow axis (m)", lo=0.05, hi=1.5)
    forearm_m: float = param(description="elbow to wrist axes (m)", lo=0.05, hi=1.5)
    wrist_to_grip_m: float = param(description="wrist axes to the grip frame (m)", lo=0.0, hi=0.5)
    torso_top_m: float = param(description="top of the upper body above the waist (m)", lo=0.1)
    link_radius_m: float = param(0.04, "cylinder radius for inertia and visuals (m)", lo=0.005)

    def __post_init__(self) -> None:
        _require_point("Geometry", "shoulder_m", self.shoulder_m)


@dataclass(frozen=True)
class Masses:
    """Link masses (kg); limb links count twice (left and right)."""

    pelvis: float = param(description="kg", lo=0.0)
    torso: float = param(description="kg", lo=0.0)
    hip_yaw_link: float = param(description="kg", lo=1e-3)
    hip_roll_link: float = param(description="kg", lo=1e-3)
    thigh: float = param(description="kg", lo=1e-3)
    shank: float = param(description="kg", lo=1e-3)
    ankle_link: float = param(description="kg", lo=1e-3)
    pedal_plate: float = param(description="kg", lo=1e-3)
    pedal: float = param(description="kg", lo=1e-3)
    shoulder_pitch_link: float = param(description="kg", lo=1e-3)
    shoulder_roll_link: float = param(description="kg", lo=1e-3)
    upper_arm: float = param(description="kg", lo=1e-3)
    forearm: float = param(description="kg", lo=1e-3)
    wrist_yaw_link: float = param(description="kg", lo=1e-3)
    wrist_pitch_link: float = param(description="kg", lo=1e-3)
    wrist_roll_link: float = param(description="kg", lo=1e-3)
    grip: float = param(description="kg", lo=1e-3)

    CENTRAL = ("pelvis", "torso")

    def total_kg(self) -> float:
        """Moving-structure mass: central links once, limb links twice."""
        return sum(
            getattr(self, f.name) * (1 if f.name in self.CENTRAL else 2)
            for f in dataclasses.fields(self)
        )


@dataclass(frozen=True)
class Home:
    """Home end-effector positions of the left limbs (right mirrored), master frame."""

    left_foot_m: tuple[float, ...] = param(description="left pedal sole (m)")
    left_hand_m: tuple[float, ...] = param(description="left grip (m)")

    def __post_init__(self) -> None:
        _require_point("Home", "left_foot_m", self.left_foot_m)
        _require_point("Home", "left_hand_m", self.left_hand_m)


@dataclass(frozen=True, eq=False)
class TablisDescription:
    """The validated contents of tablis.yaml."""

    source: str
    name: str
    total_mass_kg: float
    base_frame_mass_kg: float
    standing_height_m: float
    peak_torque_ratio: float
    armature_rule: str
    operator: OperatorDims
    geometry: Geometry
    masses: Masses
    com_fraction: float
    motors: Mapping[str, MotorSpec]
    joints: Mapping[str, JointSpec]
    home: Home


@dataclass(frozen=True, eq=False)
class TablisModel:
    """The generated TABLIS: URDF on disk, core master model and simulator data.

    Arrays are indexed like :data:`JOINT_NAMES` (= ``master.joint_names``).
    """

    description: TablisDescription
    urdf_path: Path
    master: MasterModel
    joint_kinds: tuple[str, ...]
    armature_kgm2: np.ndarray
    coulomb_friction_nm: np.ndarray
    viscous_friction_nms: np.ndarray
    gear_ratio: np.ndarray
    motors: tuple[str, ...]
    forced_air: tuple[bool, ...]
    ee_frames: tuple[str, ...] = EE_FRAMES

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The 27 joint names."""
        return self.master.joint_names

    def ee_frame(self, limb: str) -> str:
        """URDF link / Pinocchio frame of ``limb`` (one of ``LIMBS``)."""
        return self.ee_frames[LIMBS.index(limb)]


# --- description ---------------------------------------------------------------
_TOP_KEYS = {
    "name",
    "total_mass_kg",
    "base_frame_mass_kg",
    "standing_height_m",
    "peak_torque_ratio",
    "armature_rule",
    "operator",
    "geometry",
    "masses",
    "com_fraction",
    "motors",
    "joints",
    "home",
}


def _number(data: Mapping[str, Any], key: str, source: str, lo: float, hi: float) -> float:
    value = data.get(key)
    if value is None:
        raise ConfigError(source, key, None, "required key is missing")
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(source, key, value, "expected a finite number")
    if not lo <= value <= hi:
        raise ConfigError(source, key, value, f"must be within [{lo}, {hi}]")
    return float(value)


def _section(data: Mapping[str, Any], key: str, source: str) -> Mapping[str, Any]:
    value = data.get(key)
    if not isinstance(value, Mapping):
        raise ConfigError(source, key, value, "expected a mapping")
    return value


def description_from_mapping(data: Any, source: str) -> TablisDescription:
    """Validate a parsed tablis.yaml (see module docstring); ConfigError names the key."""
    if not isinstance(data, Mapping):
        raise ConfigError(source, "<root>", data, "expected a mapping")
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise ConfigError(
            source, unknown[0], data[unknown[0]], f"unknown key (known: {sorted(_TOP_KEYS)})"
        )
    rule = data.get("armature_rule", "tab_4_7")
    if rule not in ARMATURE_RULES:
        raise ConfigError(source, "armature_rule", rule, f"not one of {list(ARMATURE_RULES)}")
    motors_raw = _section(data, "motors", source)
    motors = {
        str(name): config_from_mapping(
            MotorSpec, _section(motors_raw, name, f"{source}"), source, prefix=f"motors.{name}."
        )
        for name in motors_raw
    }
    joints_raw = _section(data, "joints", source)
    for kind in JOINT_KINDS:
        if kind not in joints_raw:
            raise ConfigError(
                source,
                f"joints.{kind}",
                None,
                f"required joint missing (TABLIS has 27 DOF: {', '.join(JOINT_KINDS)})",
            )
    for kind in joints_raw:
        if kind not in JOINT_KINDS:
            raise ConfigError(
                source,
                f"joints.{kind}",
                joints_raw[kind],
                f"unknown joint kind (known: {', '.join(JOINT_KINDS)})",
            )
    joints = {}
    for kind in JOINT_KINDS:
        spec = config_from_mapping(
            JointSpec, _section(joints_raw, kind, source), source, prefix=f"joints.{kind}."
        )
        if spec.motor not in motors:
            raise ConfigError(
                source,
                f"joints.{kind}.motor",
                spec.motor,
                f"unknown motor (known: {sorted(motors)})",
            )
        joints[kind] = spec
    desc = TablisDescription(
        source=source,
        name=str(data.get("name", "tablis")),
        total_mass_kg=_number(data, "total_mass_kg", source, 1.0, 1000.0),
        base_frame_mass_kg=_number(data, "base_frame_mass_kg", source, 0.0, 1000.0),
        standing_height_m=_number(data, "standing_height_m", source, 0.5, 3.0),
        peak_torque_ratio=_number(data, "peak_torque_ratio", source, 1.0, 5.0),
        armature_rule=rule,
        operator=config_from_mapping(OperatorDims, data.get("operator") or {}, source, "operator."),
        geometry=config_from_mapping(
            Geometry, _section(data, "geometry", source), source, "geometry."
        ),
        masses=config_from_mapping(Masses, _section(data, "masses", source), source, "masses."),
        com_fraction=_number(data, "com_fraction", source, 0.0, 1.0),
        motors=motors,
        joints=joints,
        home=config_from_mapping(Home, _section(data, "home", source), source, "home."),
    )
    _check_consistency(desc)
    return desc


def _check_consistency(d: TablisDescription) -> None:
    """Cross-key checks: mass budget, longer-than-operator limbs, leg alignment, height."""
    g, op, src = d.geometry, d.operator, d.source
    total = d.masses.total_kg()
    if abs(total - d.total_mass_kg) > 1e-6 * d.total_mass_kg:
        raise ConfigError(
            src,
            "masses",
            round(total, 6),
            f"link masses sum to {total:.3f} kg, total_mass_kg is {d.total_mass_kg}",
        )
    longer = (
        ("thigh_m", g.thigh_m, op.thigh_m),
        ("shank_m", g.shank_m, op.shank_m),
        ("upper_arm_m", g.upper_arm_m, op.upper_arm_m),
        ("forearm_m", g.forearm_m + g.wrist_to_grip_m, op.forearm_to_grip_m),
    )
    for key, exo, human in longer:
        if exo <= human:
            raise ConfigError(
                src,
                f"geometry.{key}",
                exo,
                f"must exceed the operator's {human} m so joints stay bent (thesis 4.3)",
            )
    if g.ankle_to_sole_m < op.ankle_height_m:
        raise ConfigError(
            src,
            "geometry.ankle_to_sole_m",
            g.ankle_to_sole_m,
            f"below the operator's ankle height {op.ankle_height_m} m",
        )
    for key in ("hip_height_m", "hip_half_width_m"):
        if abs(getattr(g, key) - getattr(op, key)) > 0.01:
            raise ConfigError(
                src,
                f"geometry.{key}",
                getattr(g, key),
                f"leg joints must align with the operator's ({getattr(op, key)} m)",
            )
    if not g.saddle_height_m < g.hip_height_m:
        raise ConfigError(
            src,
            "geometry.saddle_height_m",
            g.saddle_height_m,
            "the saddle must be below the hip joints",
        )
    span = (
        g.waist_height_m
        + g.torso_top_m
        - (g.hip_height_m - g.thigh_m - g.shank_m - g.ankle_to_sole_m)
    )
    if abs(span - d.standing_height_m) > 0.05:
        raise ConfigError(
            src,
            "standing_height_m",
            d.standing_height_m,
            f"the geometry stands {span:.3f} m tall (sole to torso top, legs stretched)",
        )


def load_description(path: Path | str = DEFAULT_DESCRIPTION) -> TablisDescription:
    """Read and validate a TABLIS description YAML."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(str(path), "<file>", None, f"cannot read: {exc.strerror}") from None
    try:
        data = safe_load_unique(text)
    except yaml.YAMLError as exc:
        raise ConfigError(str(path), "<file>", None, f"invalid YAML: {exc}") from None
    return description_from_mapping(data, str(path))


# --- URDF ----------------------------------------------------------------------
def _mirror_limits(side: str, spec: JointSpec) -> tuple[float, float]:
    lo, hi = math.radians(spec.lower_deg), math.radians(spec.upper_deg)
    if side == "right" and spec.axis in ("x", "z"):
        return -hi, -lo
    return lo, hi


def _cylinder_inertia(mass: float, length: float, radius: float, axis: str) -> tuple[float, ...]:
    along = 0.5 * mass * radius**2
    across = mass * (3.0 * radius**2 + length**2) / 12.0
    return tuple(along if a == axis else across for a in "xyz")


def _box_inertia(mass: float, size: tuple[float, float, float]) -> tuple[float, ...]:
    x, y, z = size
    return (
        mass * (y * y + z * z) / 12.0,
        mass * (x * x + z * z) / 12.0,
        mass * (x * x + y * y) / 12.0,
    )


def _fmt(values: tuple[float, ...] | list[float]) -> str:
    return " ".join(f"{v:.9g}" for v in values)


class _UrdfWriter:
    def __init__(self, name: str) -> None:
        self.root = ET.Element("robot", name=name)

    def link(
        self,
        name: str,
        mass: float,
        com: tuple[float, float, float],
        inertia: tuple[float, ...],
        visual: tuple[str, tuple[float, ...]] | None = None,
    ) -> None:
        link = ET.SubElement(self.root, "link", name=name)
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "origin", xyz=_fmt(com), rpy="0 0 0")
        ET.SubElement(inertial, "mass", value=f"{mass:.9g}")
        ixx, iyy, izz = inertia
        ET.SubElement(
            inertial,
            "inertia",
            ixx=f"{ixx:.9g}",
            ixy="0",
            ixz="0",
            iyy=f"{iyy:.9g}",
            iyz="0",
            izz=f"{izz:.9g}",
        )
        if visual is not None:
            kind, dims = visual
            vis = ET.SubElement(link, "visual")
            ET.SubElement(vis, "origin", xyz=_fmt(com), rpy="0 0 0")
            geom = ET.SubElement(vis, "geometry")
            if kind == "box":
                ET.SubElement(geom, "box", size=_fmt(dims))
            else:
                ET.SubElement(geom, "sphere", radius=f"{dims[0]:.9g}")

    def joint(
        self,
        name: str,
        kind: str,
        parent: str,
        child: str,
        xyz: tuple[float, float, float],
        axis: str | None = None,
        limits: tuple[float, float] | None = None,
        effort: float = 0.0,
        velocity: float = 0.0,
        damping: float = 0.0,
        friction: float = 0.0,
    ) -> None:
        joint = ET.SubElement(self.root, "joint", name=name, type=kind)
        ET.SubElement(joint, "parent", link=parent)
        ET.SubElement(joint, "child", link=child)
        ET.SubElement(joint, "origin", xyz=_fmt(xyz), rpy="0 0 0")
        if kind == "revolute":
            assert axis is not None and limits is not None
            ET.SubElement(joint, "axis", xyz=_fmt(_AXES[axis]))
            ET.SubElement(
                joint,
                "limit",
                lower=f"{limits[0]:.9g}",
                upper=f"{limits[1]:.9g}",
                effort=f"{effort:.9g}",
                velocity=f"{velocity:.9g}",
            )
            ET.SubElement(joint, "dynamics", damping=f"{damping:.9g}", friction=f"{friction:.9g}")

    def text(self) -> str:
        ET.indent(self.root)
        return '<?xml version="1.0"?>\n' + ET.tostring(self.root, encoding="unicode") + "\n"


def continuous_torque_nm(d: TablisDescription, kind: str) -> float:
    """Tab 4.6: motor continuous torque x gear ratio (N m)."""
    spec = d.joints[kind]
    return d.motors[spec.motor].continuous_torque_nm * spec.gear_ratio


def armature_kgm2(d: TablisDescription, kind: str) -> float:
    """Joint armature (kg m^2) under ``d.armature_rule`` (see tablis.yaml)."""
    spec = d.joints[kind]
    if d.armature_rule == "tab_4_7":
        return spec.rotor_inertia_gcm2 * _GCM2_TO_KGM2
    return d.motors[spec.motor].rotor_inertia_gcm2 * _GCM2_TO_KGM2 * spec.gear_ratio**2


def generate_urdf(d: TablisDescription) -> str:
    """The URDF text of description ``d`` (deterministic: same description, same text)."""
    g, m, cf, r = d.geometry, d.masses, d.com_fraction, d.geometry.link_radius_m
    w = _UrdfWriter(d.name)
    w.link(
        "base_frame",
        max(d.base_frame_mass_kg, 1e-6),
        (-0.4, 0.0, 0.6),
        _box_inertia(max(d.base_frame_mass_kg, 1e-6), (0.2, 0.6, 1.2)),
    )
    w.link(
        "pelvis",
        m.pelvis,
        (-0.05, 0.0, g.saddle_height_m),
        _box_inertia(m.pelvis, (0.4, 0.3, 0.2)),
        ("box", (0.3, 0.3, 0.06)),
    )
    w.joint("base_frame_to_pelvis", "fixed", "base_frame", "pelvis", (0.0, 0.0, 0.0))
    w.link(SADDLE_FRAME, 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    w.joint("pelvis_to_saddle", "fixed", "pelvis", SADDLE_FRAME, (0.0, 0.0, g.saddle_height_m))

    def revolute(side: str, kind: str, parent: str, child: str, xyz) -> None:
        spec = d.joints[kind]
        name = f"{side}_{kind}" if side else kind
        w.joint(
            name,
            "revolute",
            parent,
            child,
            xyz,
            spec.axis,
            _mirror_limits(side or "left", spec),
            d.peak_torque_ratio * continuous_torque_nm(d, kind),
            spec.velocity_radps,
            spec.viscous_friction_nms,
            spec.coulomb_friction_nm,
        )

    small = ("sphere", (r,))
    for side, s in (("left", 1.0), ("right", -1.0)):
        p = f"{side}_"
        w.link(
            p + "hip_yaw_link",
            m.hip_yaw_link,
            (0, 0, 0),
            _cylinder_inertia(m.hip_yaw_link, 0.10, r, "z"),
            small,
        )
        w.link(
            p + "hip_roll_link",
            m.hip_roll_link,
            (0, 0, 0),
            _cylinder_inertia(m.hip_roll_link, 0.12, r, "x"),
            small,
        )
        w.link(
            p + "thigh",
            m.thigh,
            (0, 0, -cf * g.thigh_m),
            _cylinder_inertia(m.thigh, g.thigh_m, r, "z"),
            ("box", (2 * r, 2 * r, g.thigh_m)),
        )
        w.link(
            p + "shank",
            m.shank,
            (0, 0, -cf * g.shank_m),
            _cylinder_inertia(m.shank, g.shank_m, r, "z"),
            ("box", (2 * r, 2 * r, g.shank_m)),
        )
        w.link(
            p + "ankle_link",
            m.ankle_link,
            (0, 0, 0),
            _cylinder_inertia(m.ankle_link, 0.08, r, "y"),
            small,
        )
        plate_com = (0.03, 0.0, -0.6 * g.ankle_to_sole_m)
        w.link(
            p + "pedal_plate",
            m.pedal_plate,
            plate_com,
            _box_inertia(m.pedal_plate, (0.25, 0.10, g.ankle_to_sole_m)),
            ("box", (0.25, 0.10, 0.02)),
        )
        w.link(p + "pedal", m.pedal, (0, 0, 0), _box_inertia(m.pedal, (0.2, 0.08, 0.02)))
        revolute(
            side,
            "hip_yaw",
            "pelvis",
            p + "hip_yaw_link",
            (0.0, s * g.hip_half_width_m, g.hip_height_m),
        )
        revolute(side, "hip_roll", p + "hip_yaw_link", p + "hip_roll_link", (0, 0, 0))
        revolute(side, "hip_pitch", p + "hip_roll_link", p + "thigh", (0, 0, 0))
        revolute(side, "knee_pitch", p + "thigh", p + "shank", (0, 0, -g.thigh_m))
        revolute(side, "ankle_pitch", p + "shank", p + "ankle_link", (0, 0, -g.shank_m))
        revolute(side, "ankle_roll", p + "ankle_link", p + "pedal_plate", (0, 0, 0))
        w.joint(
            p + "pedal_fixed",
            "fixed",
            p + "pedal_plate",
            p + "pedal",
            (0.0, 0.0, -g.ankle_to_sole_m),
        )

    torso_com = (-0.12, 0.0, 0.5 * g.torso_top_m)
    w.link(
        "torso",
        m.torso,
        torso_com,
        _box_inertia(m.torso, (0.2, 0.5, g.torso_top_m)),
        ("box", (0.1, 0.5, g.torso_top_m)),
    )
    revolute("", "waist_yaw", "pelvis", "torso", (0.0, 0.0, g.waist_height_m))
    sx, sy, sz = g.shoulder_m
    for side, s in (("left", 1.0), ("right", -1.0)):
        p = f"{side}_"
        w.link(
            p + "shoulder_pitch_link",
            m.shoulder_pitch_link,
            (0, 0, 0),
            _cylinder_inertia(m.shoulder_pitch_link, 0.08, r, "y"),
            small,
        )
        w.link(
            p + "shoulder_roll_link",
            m.shoulder_roll_link,
            (0, 0, 0),
            _cylinder_inertia(m.shoulder_roll_link, 0.08, r, "x"),
            small,
        )
        w.link(
            p + "upper_arm",
            m.upper_arm,
            (0, 0, -cf * g.upper_arm_m),
            _cylinder_inertia(m.upper_arm, g.upper_arm_m, 0.75 * r, "z"),
            ("box", (1.5 * r, 1.5 * r, g.upper_arm_m)),
        )
        w.link(
            p + "forearm",
            m.forearm,
            (cf * g.forearm_m, 0, 0),
            _cylinder_inertia(m.forearm, g.forearm_m, 0.75 * r, "x"),
            ("box", (g.forearm_m, 1.5 * r, 1.5 * r)),
        )
        for link, axis in (("wrist_yaw_link", "z"), ("wrist_pitch_link", "y")):
            mass = getattr(m, link)
            w.link(p + link, mass, (0, 0, 0), _cylinder_inertia(mass, 0.05, 0.5 * r, axis))
        w.link(
            p + "wrist_roll_link",
            m.wrist_roll_link,
            (0.5 * g.wrist_to_grip_m, 0, 0),
            _cylinder_inertia(m.wrist_roll_link, g.wrist_to_grip_m, 0.5 * r, "x"),
            small,
        )
        w.link(p + "grip", m.grip, (0, 0, 0), _cylinder_inertia(m.grip, 0.12, 0.02, "z"))
        revolute(side, "shoulder_pitch", "torso", p + "shoulder_pitch_link", (sx, s * sy, sz))
        revolute(
            side, "shoulder_roll", p + "shoulder_pitch_link", p + "shoulder_roll_link", (0, 0, 0)
        )
        revolute(side, "shoulder_yaw", p + "shoulder_roll_link", p + "upper_arm", (0, 0, 0))
        revolute(side, "elbow_pitch", p + "upper_arm", p + "forearm", (0, 0, -g.upper_arm_m))
        revolute(side, "wrist_yaw", p + "forearm", p + "wrist_yaw_link", (g.forearm_m, 0, 0))
        revolute(side, "wrist_pitch", p + "wrist_yaw_link", p + "wrist_pitch_link", (0, 0, 0))
        revolute(side, "wrist_roll", p + "wrist_pitch_link", p + "wrist_roll_link", (0, 0, 0))
        w.joint(
            p + "grip_fixed",
            "fixed",
            p + "wrist_roll_link",
            p + "grip",
            (g.wrist_to_grip_m, 0.0, 0.0),
        )
    return w.text()


def write_urdf(text: str, cache_dir: Path = DEFAULT_CACHE_DIR) -> Path:
    """Write ``text`` to ``cache_dir/tablis-<hash>.urdf`` atomically; return the path."""
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    path = Path(cache_dir) / f"tablis-{digest}.urdf"
    if path.is_file() and path.read_text() == text:
        return path
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)  # atomic: a concurrent reader sees the old file or the new one
    return path


# --- Pinocchio model and home posture -------------------------------------------
def _solve_home(model: pin.Model, d: TablisDescription) -> np.ndarray:
    """Joint angles putting feet and grips at the home positions, level (DLS IK)."""
    data = model.createData()
    q = np.zeros(model.nq)
    seed = {"hip_pitch": -0.6, "knee_pitch": 1.2, "ankle_pitch": -0.6, "elbow_pitch": 0.0}
    for i, name in enumerate(JOINT_NAMES):
        for kind, value in seed.items():
            if name.endswith(kind):
                q[i] = value
    (fx, fy, fz), (hx, hy, hz) = d.home.left_foot_m, d.home.left_hand_m
    targets = {
        "left_pedal": (fx, fy, fz),
        "right_pedal": (fx, -fy, fz),
        "left_grip": (hx, hy, hz),
        "right_grip": (hx, -hy, hz),
    }
    frames = {name: model.getFrameId(name) for name in targets}
    goals = {name: pin.SE3(np.eye(3), np.array(t, dtype=float)) for name, t in targets.items()}
    waist = JOINT_NAMES.index("waist_yaw")
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    for _ in range(300):
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        rows, jacs = [], []
        for name, fid in frames.items():
            err = pin.log6(data.oMf[fid].actInv(goals[name])).vector
            rows.append(err)
            jacs.append(pin.getFrameJacobian(model, data, fid, pin.LOCAL))
        err = np.concatenate(rows)
        if np.linalg.norm(err) < 1e-9:
            break
        jac = np.vstack(jacs)
        jac[:, waist] = 0.0  # the upper body faces forward at home
        dq = jac.T @ np.linalg.solve(jac @ jac.T + 1e-6 * np.eye(jac.shape[0]), err)
        q = np.clip(q + dq, lo, hi)
    residual = float(np.linalg.norm(err))
    if residual > 1e-5:
        raise ConfigError(
            d.source,
            "home",
            {"left_foot_m": d.home.left_foot_m, "left_hand_m": d.home.left_hand_m},
            f"home end-effector poses unreachable within the joint limits "
            f"(residual {residual:.3g})",
        )
    return q


def build_model(d: TablisDescription, cache_dir: Path = DEFAULT_CACHE_DIR) -> TablisModel:
    """Generate the URDF of ``d``, write it, and build the Pinocchio-based model."""
    text = generate_urdf(d)
    path = write_urdf(text, cache_dir)
    model = pin.buildModelFromXML(text)
    model.name = d.name
    names = tuple(model.names[1:])
    if names != JOINT_NAMES:
        raise ConfigError(d.source, "joints", names, f"unexpected joint order, want {JOINT_NAMES}")
    kinds = tuple(name.removeprefix("left_").removeprefix("right_") for name in names)
    specs = [d.joints[k] for k in kinds]
    armature = np.array([armature_kgm2(d, k) for k in kinds])
    model.armature = armature.copy()
    continuous = np.array([continuous_torque_nm(d, k) for k in kinds])
    master = MasterModel(
        model=model,
        ee_frames=EE_FRAMES,
        q_home_rad=_solve_home(model, d),
        tau_limit_nm=np.asarray(model.effortLimit, dtype=np.float64).copy(),
        tau_continuous_nm=continuous,
    )
    return TablisModel(
        description=d,
        urdf_path=path,
        master=master,
        joint_kinds=kinds,
        armature_kgm2=armature,
        coulomb_friction_nm=np.array([s.coulomb_friction_nm for s in specs]),
        viscous_friction_nms=np.array([s.viscous_friction_nms for s in specs]),
        gear_ratio=np.array([s.gear_ratio for s in specs]),
        motors=tuple(s.motor for s in specs),
        forced_air=tuple(s.forced_air for s in specs),
    )


def home_pose(tablis: TablisModel) -> HomePose:
    """Home end-effector positions of the generated model (``LIMBS`` order, master frame)."""
    master = tablis.master
    data = master.model.createData()
    pin.framesForwardKinematics(master.model, data, master.q_home_rad)
    return HomePose.of([data.oMf[master.model.getFrameId(f)].translation for f in tablis.ee_frames])


def joint_thermal(tablis: TablisModel) -> JointThermal:
    """Thermal data of the joints: leg and waist motors (EC 90 flat) have a model, arms none."""
    return JointThermal(
        params=tuple(MOTOR_THERMAL.get(m) for m in tablis.motors),
        gear_ratio=tuple(float(g) for g in tablis.gear_ratio),
        forced_air=tablis.forced_air,
    )


@lru_cache(maxsize=8)
def _load_cached(path: str, mtime_ns: int, armature_rule: str | None) -> TablisModel:
    d = load_description(path)
    if armature_rule is not None:
        d = dataclasses.replace(d, armature_rule=armature_rule)
    return build_model(d)


def load_tablis(
    path: Path | str = DEFAULT_DESCRIPTION,
    armature_rule: str | None = None,
) -> TablisModel:
    """Load (and cache per process) the TABLIS model of the description at ``path``.

    ``armature_rule`` overrides the description's (``tab_4_7`` or ``n_squared``).
    """
    path = Path(path)
    if armature_rule is not None and armature_rule not in ARMATURE_RULES:
        raise ConfigError(
            "load_tablis", "armature_rule", armature_rule, f"not one of {list(ARMATURE_RULES)}"
        )
    try:
        mtime_ns = path.stat().st_mtime_ns
    except OSError as exc:
        raise ConfigError(str(path), "<file>", None, f"cannot read: {exc.strerror}") from None
    return _load_cached(str(path.resolve()), mtime_ns, armature_rule)


__all__ = [
    "EE_FRAMES",
    "JOINT_NAMES",
    "LIMBS",
    "TablisDescription",
    "TablisModel",
    "build_model",
    "description_from_mapping",
    "generate_urdf",
    "home_pose",
    "joint_thermal",
    "load_description",
    "load_tablis",
]
