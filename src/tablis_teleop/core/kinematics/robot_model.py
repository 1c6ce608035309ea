"""Robot description for whole-body kinematics: robot YAML → frozen config → Pinocchio model.

A robot YAML (``config/robots/<name>.yaml``) names an URDF, the frames the
teleoperation constrains (both soles, both hands, head, base), which rows of
each constraint the IK uses and their weights ``W_p``, the joint weights
``W_q``, joint reference targets, joint limits, average maximum joint speeds
``V_avg`` and the initial posture. :func:`load_robot` checks all of it against
the URDF when it is loaded and raises :class:`~tablis_teleop.core.errors.ConfigError`
naming the YAML file and the key, so a typo fails at start-up.

The model has a floating base (``JointModelFreeFlyer``): configuration
``q`` has ``nq = 7 + n`` entries (base position, base quaternion xyzw, joint
angles) and the tangent space ``nv = 6 + n`` entries (base linear and angular
velocity in the base frame, joint velocities), exactly the unknowns of thesis
Fig 3.5 (``θ_JOINTS Δt`` and the base twist ``v_BASE Δt``).

Joints listed in ``locked_joints`` (e.g. grippers) are removed with
``pinocchio.buildReducedModel`` and stay at their initial value; every
remaining joint must have one degree of freedom. Frames the URDF lacks (a
sole frame below an ankle link) are added from ``extra_frames``.
"""

from __future__ import annotations

import dataclasses
import difflib
import importlib.metadata
import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import pinocchio as pin
import yaml
from numpy.typing import NDArray

from tablis_teleop.core.config import config_from_mapping, require, safe_load_unique
from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.kinematics.robot_names import DEFAULT_ROBOT as DEFAULT_ROBOT  # re-export
from tablis_teleop.core.kinematics.robot_names import ROBOT_CONFIG_DIR
from tablis_teleop.paths import REPO_ROOT

Vec = NDArray[np.float64]

#: Names of the six rows of a frame constraint: translation along the world
#: axes (m), then rotation about the frame's own axes (rad).
FRAME_ROWS = ("x", "y", "z", "rx", "ry", "rz")
#: Rows of the centre-of-mass constraint (world axes, m).
COM_ROWS = ("x", "y", "z")
#: End effectors constrained in 6 DOF by default (thesis Fig 3.5: RF, LF, RH, LH).
END_EFFECTORS = ("left_foot", "right_foot", "left_hand", "right_hand")
#: Every frame the IK knows about.
FRAME_KEYS = (*END_EFFECTORS, "head", "base")
FEET = ("left_foot", "right_foot")

#: Repository root (``config/``, ``src/``), for URDF paths relative to it.


def example_robot_data_share_dir() -> Path:
    """Return the ``share`` directory that holds ``example-robot-data/robots``.

    The pip package ``example-robot-data`` (a cmeel wheel) installs its models
    under ``site-packages/cmeel.prefix/share``; that directory is also the one
    to give Pinocchio as package dir for ``package://example-robot-data/...``
    mesh paths. Found through the installed distribution's file list, with the
    interpreter prefix as fallback; no ROS environment is needed.

    Raises:
        ConfigError: when the package is not installed.

    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
        for entry in dist.files or ():
            parts = Path(str(entry)).parts
            if "example-robot-data" in parts:
                index = parts.index("example-robot-data")
                candidate = Path(str(dist.locate_file(Path(*parts[:index]))))
                if (candidate / "example-robot-data" / "robots").is_dir():
                    return candidate
    except importlib.metadata.PackageNotFoundError:
        pass
    for prefix in (sys.prefix, sys.base_prefix):
        for candidate in Path(prefix).glob("lib/python*/site-packages/cmeel.prefix/share"):
            if (candidate / "example-robot-data" / "robots").is_dir():
                return candidate
    raise ConfigError(
        "example-robot-data",
        "share_dir",
        None,
        "package example-robot-data is not installed (pip install example-robot-data)",
    )


# --------------------------------------------------------------------------- config


def _require_finite_map(
    cls_name: str, key: str, mapping: Mapping[str, Any], low: float = -math.inf
) -> Mapping[str, float]:
    """Validate a ``{name: number}`` mapping and return a read-only float copy."""
    require(isinstance(mapping, Mapping), cls_name, key, mapping, "expected a mapping")
    out: dict[str, float] = {}
    for name, value in mapping.items():
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        require(ok and math.isfinite(value), cls_name, f"{key}.{name}", value, "expected a number")
        require(value >= low, cls_name, f"{key}.{name}", value, f"must be >= {low}")
        out[str(name)] = float(value)
    return MappingProxyType(out)


@dataclass(frozen=True)
class RowsConfig:
    """Rows of one constraint and their weights (one diagonal block of ``W_p``).

    Rows left out are deleted from the Jacobian (thesis Fig 3.6). ``weights``
    has one entry per row, or a single entry used for all rows. Translation
    rows weigh metres, rotation rows radians (angle-axis), so a weight ratio
    of 100 between position and rotation makes 1 cm as costly as 1 rad.
    """

    rows: tuple[str, ...] = FRAME_ROWS
    weights: tuple[float, ...] = (1.0,)

    def __post_init__(self) -> None:
        name = type(self).__name__
        require(len(set(self.rows)) == len(self.rows), name, "rows", self.rows, "duplicate row")
        for row in self.rows:
            require(row in FRAME_ROWS, name, "rows", row, f"unknown row (known: {FRAME_ROWS})")
        require(
            len(self.weights) in (1, len(self.rows)),
            name,
            "weights",
            self.weights,
            "one weight, or one per row",
        )
        for w in self.weights:
            require(w >= 0.0, name, "weights", self.weights, "weights must be >= 0")

    def weight_vector(self) -> Vec:
        """Return one weight per row."""
        return np.broadcast_to(np.asarray(self.weights, dtype=float), (len(self.rows),)).copy()

    def row_indices(self) -> tuple[int, ...]:
        """Return the indices of the rows in :data:`FRAME_ROWS` order."""
        return tuple(FRAME_ROWS.index(r) for r in self.rows)


@dataclass(frozen=True)
class JointReferenceConfig:
    """Joint-reference rows ``θ_ref − θ`` (thesis Fig 3.5, last block; arms only there).

    ``targets_rad`` overrides the reference per joint; joints without an entry
    use their initial-posture angle.
    """

    joints: tuple[str, ...] = ()
    weight: float = 1e-3
    targets_rad: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        name = type(self).__name__
        require(self.weight >= 0.0, name, "weight", self.weight, "must be >= 0")
        require(len(set(self.joints)) == len(self.joints), name, "joints", self.joints, "duplicate")
        object.__setattr__(
            self, "targets_rad", _require_finite_map(name, "targets_rad", self.targets_rad)
        )


@dataclass(frozen=True)
class ConstraintsConfig:
    """Per-constraint row selection and weights ``W_p`` (defaults: thesis layout).

    Thesis Fig 3.5/3.6: feet and hands 6 rows, head pitch and yaw (2), base
    rotation (3), COM (3), no angular momentum, arm joint references. Feet
    and COM are weighted high, hands and head low, so the balance-relevant
    constraints win when they conflict.
    """

    left_foot: RowsConfig = RowsConfig(FRAME_ROWS, (1000.0, 1000.0, 1000.0, 100.0, 100.0, 100.0))
    right_foot: RowsConfig = RowsConfig(FRAME_ROWS, (1000.0, 1000.0, 1000.0, 100.0, 100.0, 100.0))
    left_hand: RowsConfig = RowsConfig(FRAME_ROWS, (1.0, 1.0, 1.0, 0.1, 0.1, 0.1))
    right_hand: RowsConfig = RowsConfig(FRAME_ROWS, (1.0, 1.0, 1.0, 0.1, 0.1, 0.1))
    head: RowsConfig = RowsConfig(("ry", "rz"), (0.1,))
    base: RowsConfig = RowsConfig(("rx", "ry", "rz"), (10.0,))
    com: RowsConfig = RowsConfig(COM_ROWS, (1000.0,))
    joint_reference: JointReferenceConfig = JointReferenceConfig()

    def __post_init__(self) -> None:
        for row in self.com.rows:
            require(row in COM_ROWS, type(self).__name__, "com.rows", row, "COM rows are x, y, z")


@dataclass(frozen=True)
class FramesConfig:
    """URDF frame names of the constrained frames (sole frames at the sole surface)."""

    left_foot: str
    right_foot: str
    left_hand: str
    right_hand: str
    head: str
    base: str


@dataclass(frozen=True)
class JointWeightsConfig:
    """Diagonal of ``W_q`` (Eq 3.15): larger = that DOF moves less (e.g. the torso)."""

    default: float = 1.0
    base_translation: float = 1.0
    base_rotation: float = 1.0
    joints: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        name = type(self).__name__
        for key in ("default", "base_translation", "base_rotation"):
            require(getattr(self, key) > 0.0, name, key, getattr(self, key), "must be > 0")
        joints = _require_finite_map(name, "joints", self.joints, low=1e-12)
        object.__setattr__(self, "joints", joints)


@dataclass(frozen=True)
class JointSpeedConfig:
    """Average maximum speeds ``V_avg`` of Eq 3.32 for the spline smoother.

    Per joint: ``joints_radps[name]`` if given, else ``fraction_of_urdf_limit``
    times the URDF ``<limit velocity>``. The per-cycle re-planned spline
    peaks at about 1.5 ``V_avg`` (see ``smoother.py``), so a fraction of 0.6
    keeps the peak under the URDF limit. The base is interpolated too (its
    pose feeds the COM reference), with its own speeds.
    """

    fraction_of_urdf_limit: float = 0.6
    base_translation_mps: float = 1.0
    base_rotation_radps: float = 2.0
    joints_radps: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        name = type(self).__name__
        for key in ("fraction_of_urdf_limit", "base_translation_mps", "base_rotation_radps"):
            require(getattr(self, key) > 0.0, name, key, getattr(self, key), "must be > 0")
        joints = _require_finite_map(name, "joints_radps", self.joints_radps, low=1e-9)
        object.__setattr__(self, "joints_radps", joints)


@dataclass(frozen=True)
class InitialPostureConfig:
    """Initial posture: joint angles (rad); unlisted joints are 0 (clipped into limits).

    The base is placed with identity rotation so that the midpoint of the two
    sole frames is at the world origin, i.e. the robot stands on z = 0.
    """

    joints_rad: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        joints = _require_finite_map(type(self).__name__, "joints_rad", self.joints_rad)
        object.__setattr__(self, "joints_rad", joints)


@dataclass(frozen=True)
class ExtraFrameConfig:
    """A frame the URDF lacks, fixed to an URDF frame (like an URDF ``<origin>``).

    For a robot whose URDF has no link at the sole surface (e.g. the foot ends
    at the ankle-roll link), a sole frame is an extra frame below the ankle;
    ``frames.*`` may then name it. ``xyz_m`` (m) and ``rpy_rad`` (rad,
    fixed-axis roll, pitch, yaw) place it in the ``parent`` frame.
    """

    parent: str
    # Variable-length tuples checked to be triples: see Polygon below.
    xyz_m: tuple[float, ...] = (0.0, 0.0, 0.0)
    rpy_rad: tuple[float, ...] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        name = type(self).__name__
        require(bool(self.parent), name, "parent", self.parent, "must not be empty")
        for key in ("xyz_m", "rpy_rad"):
            value = getattr(self, key)
            require(len(value) == 3, name, key, value, "expected 3 numbers")

    def placement(self) -> pin.SE3:
        """Pose of this frame in its parent frame."""
        return pin.SE3(pin.rpy.rpyToMatrix(*self.rpy_rad), np.array(self.xyz_m, dtype=float))


# Vertices as variable-length tuples, checked to be pairs below (a vertex of
# the wrong length is then named with the polygon's key).
Polygon = tuple[tuple[float, ...], ...]


@dataclass(frozen=True)
class SolePolygonsConfig:
    """Sole contact polygons (m) in each sole frame, vertices counter-clockwise."""

    left_foot: Polygon
    right_foot: Polygon

    def __post_init__(self) -> None:
        for key in FEET:
            vertices = getattr(self, key)
            pairs = all(len(v) == 2 for v in vertices)
            require(pairs, type(self).__name__, key, vertices, "vertices must be [x, y] pairs")
            polygon = np.asarray(vertices, dtype=float).reshape(-1, 2)
            require(len(polygon) >= 3, type(self).__name__, key, polygon.tolist(), ">= 3 vertices")
            x, y = polygon[:, 0], polygon[:, 1]
            area = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
            require(area > 0.0, type(self).__name__, key, polygon.tolist(), "not counter-clockwise")


@dataclass(frozen=True)
class RobotConfig:
    """Everything a robot YAML holds (see ``config/robots/talos.yaml`` for the schema).

    ``urdf`` is resolved, in order: as an absolute path; ``package://P/...``
    under the example-robot-data share dir; relative to that share dir;
    relative to the repository root; relative to the YAML file.
    ``joint_limits_rad`` may only tighten the URDF limits;
    ``joint_limit_margin_rad`` tightens all of them by the same amount.
    ``extra_frames`` adds frames the URDF lacks (:class:`ExtraFrameConfig`),
    in order, so one may hang on an earlier one.
    """

    name: str
    urdf: str
    frames: FramesConfig
    sole_polygons_m: SolePolygonsConfig
    locked_joints: tuple[str, ...] = ()
    extra_frames: Mapping[str, ExtraFrameConfig] = field(default_factory=dict)
    constraints: ConstraintsConfig = ConstraintsConfig()
    joint_weights: JointWeightsConfig = JointWeightsConfig()
    joint_limits_rad: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    joint_limit_margin_rad: float = 0.0
    v_avg: JointSpeedConfig = JointSpeedConfig()
    initial_posture: InitialPostureConfig = InitialPostureConfig()

    def __post_init__(self) -> None:
        name = type(self).__name__
        require(bool(self.name), name, "name", self.name, "must not be empty")
        require(
            self.joint_limit_margin_rad >= 0.0,
            name,
            "joint_limit_margin_rad",
            self.joint_limit_margin_rad,
            "must be >= 0",
        )
        require(
            isinstance(self.joint_limits_rad, Mapping),
            name,
            "joint_limits_rad",
            self.joint_limits_rad,
            "expected a mapping",
        )
        limits: dict[str, tuple[float, float]] = {}
        for joint, pair in self.joint_limits_rad.items():
            key = f"joint_limits_rad.{joint}"
            ok = isinstance(pair, list | tuple) and len(pair) == 2
            ok = ok and all(isinstance(v, int | float) and math.isfinite(v) for v in pair)
            require(ok, name, key, pair, "expected [lower, upper] in rad")
            require(pair[0] < pair[1], name, key, pair, "lower must be < upper")
            limits[str(joint)] = (float(pair[0]), float(pair[1]))
        object.__setattr__(self, "joint_limits_rad", MappingProxyType(limits))
        require(
            isinstance(self.extra_frames, Mapping),
            name,
            "extra_frames",
            self.extra_frames,
            "expected a mapping {frame name: {parent, xyz_m, rpy_rad}}",
        )
        extra: dict[str, ExtraFrameConfig] = {}
        for frame, entry in self.extra_frames.items():
            key = f"extra_frames.{frame}"
            require(isinstance(frame, str) and bool(frame), name, key, frame, "expected a name")
            if not isinstance(entry, ExtraFrameConfig):
                require(isinstance(entry, Mapping), name, key, entry, "expected a mapping")
                entry = config_from_mapping(ExtraFrameConfig, entry, name, prefix=f"{key}.")
            extra[frame] = entry
        object.__setattr__(self, "extra_frames", MappingProxyType(extra))


# --------------------------------------------------------------------------- model


@dataclass(frozen=True, eq=False)
class RobotModel:
    """A loaded robot: Pinocchio model (floating base) plus the resolved arrays.

    Arrays are read-only. Index conventions: ``q`` has ``nq`` entries (the
    first 7 are the base pose), tangent vectors ``nv`` (first 6 the base
    twist); ``joint_*`` arrays have ``n_joints = nv - 6`` entries in model
    order, with joint ``i`` at ``q[7 + i]`` and ``v[6 + i]``.

    Attributes:
        config: the validated YAML content.
        source: path of the YAML file (for error messages).
        urdf_path: resolved URDF file.
        package_dir: directory to resolve ``package://`` mesh paths against.
        model: Pinocchio model with a ``JointModelFreeFlyer`` root, locked
            joints removed, position limits set to ``joint_lower_rad/upper``.
        frame_ids: Pinocchio frame index of each key of :data:`FRAME_KEYS`.
        joint_names: actuated joints in model order.
        joint_lower_rad, joint_upper_rad: position limits used by the IK.
        v_avg_tangent: ``V_avg`` per tangent DOF (m/s for base translation,
            rad/s otherwise).
        w_q: diagonal of ``W_q`` per tangent DOF.
        q_initial: initial configuration (nq).
        joint_reference_indices: joint indices (into ``joint_names``) of the
            joint-reference rows.
        joint_reference_rad: their reference angles.
        sole_polygons_m: ``{"left_foot": (N, 2), "right_foot": (M, 2)}`` in sole frames.
        locked_joint_values_rad: the value each locked joint is held at.
        mass_kg: total mass.

    """

    config: RobotConfig
    source: str
    urdf_path: Path
    package_dir: Path | None
    model: pin.Model
    frame_ids: Mapping[str, int]
    joint_names: tuple[str, ...]
    joint_lower_rad: Vec
    joint_upper_rad: Vec
    v_avg_tangent: Vec
    w_q: Vec
    q_initial: Vec
    joint_reference_indices: NDArray[np.int64]
    joint_reference_rad: Vec
    sole_polygons_m: Mapping[str, Vec]
    locked_joint_values_rad: Mapping[str, float]
    mass_kg: float

    @property
    def nq(self) -> int:
        """Configuration size (7 + joints)."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Tangent size (6 + joints)."""
        return int(self.model.nv)

    @property
    def n_joints(self) -> int:
        """Number of actuated joints in the IK."""
        return len(self.joint_names)

    def joint_index(self, name: str) -> int:
        """Index of joint ``name`` in ``joint_names`` (``q[7 + i]``, ``v[6 + i]``)."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise KeyError(f"{name!r} is not an IK joint of {self.config.name}") from None

    def joint_positions(self, q: Vec) -> Vec:
        """Joint angles (rad) of configuration ``q``."""
        return np.asarray(q[7:], dtype=float)

    def clip_to_limits(self, q: Vec) -> Vec:
        """Return ``q`` with joint angles clipped into the IK limits (base untouched)."""
        out = np.array(q, dtype=float)
        np.clip(out[7:], self.joint_lower_rad, self.joint_upper_rad, out=out[7:])
        return out

    def random_configuration(
        self, rng: np.random.Generator, around: Vec | None = None, spread_rad: float = 0.3
    ) -> Vec:
        """Random in-limit configuration within ``±spread_rad`` of ``around`` (default initial).

        The base pose is copied from ``around``; meant for tests and benchmarks.
        """
        base = self.q_initial if around is None else np.asarray(around, dtype=float)
        q = base.copy()
        q[7:] += rng.uniform(-spread_rad, spread_rad, self.n_joints)
        return self.clip_to_limits(q)


def _close(name: str, known: list[str]) -> str:
    matches = difflib.get_close_matches(name, known, n=3)
    return f" (close matches: {matches})" if matches else ""


def _resolve_urdf(urdf: str, yaml_path: Path, share_dir: Path | None) -> Path | None:
    """Return the first existing URDF candidate path, or ``None``."""
    candidates: list[Path] = []
    if urdf.startswith("package://"):
        if share_dir is not None:
            candidates.append(share_dir / urdf[len("package://") :])
    else:
        path = Path(urdf)
        if path.is_absolute():
            candidates.append(path)
        else:
            if share_dir is not None:
                candidates.append(share_dir / path)
            candidates += [REPO_ROOT / path, yaml_path.parent / path]
    return next((c for c in candidates if c.is_file()), None)


def sole_box_m(config: RobotConfig) -> tuple[float, float, float, float]:
    """The right sole polygon's bounding box in its sole frame: x min, x max, y min, y max (m).

    What a rectangle-sole consumer (the balance assist) takes from the
    description; the left sole is its mirror image.
    """
    sole = np.asarray(config.sole_polygons_m.right_foot, dtype=float)
    lo, hi = sole.min(axis=0), sole.max(axis=0)
    return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])


def resolve_robot_yaml(name_or_path: str | Path) -> Path:
    """Map a robot name (``"talos"``) or a path to the robot YAML file."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") or path.is_file():
        return path
    return ROBOT_CONFIG_DIR / f"{name_or_path}.yaml"


def load_robot_config(yaml_path: str | Path) -> RobotConfig:
    """Read and validate a robot YAML without loading the URDF.

    Raises:
        ConfigError: the file is missing, is not YAML, or has unknown,
            missing or malformed keys (key named in the error).

    """
    path = Path(yaml_path)
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(source, "<file>", None, f"cannot read: {exc.strerror}") from exc
    try:
        data = safe_load_unique(text)
    except yaml.YAMLError as exc:
        raise ConfigError(source, "<file>", None, f"not valid YAML: {exc}") from exc
    if not isinstance(data, Mapping):
        raise ConfigError(source, "<file>", data, "expected a mapping at the top level")
    return config_from_mapping(RobotConfig, data, source)


def load_robot(name_or_path: str | Path, share_dir: Path | None = None) -> RobotModel:
    """Load a robot YAML and its URDF into a :class:`RobotModel`.

    Args:
        name_or_path: robot name (file in ``config/robots/``) or YAML path.
        share_dir: example-robot-data share dir; found automatically if ``None``.

    Raises:
        ConfigError: bad YAML, URDF missing or not loadable, unknown frame or
            joint names, an extra frame that exists already or hangs on none,
            limits that widen the URDF's, a locked or unknown joint in the
            references, an initial posture outside the limits.

    """
    yaml_path = resolve_robot_yaml(name_or_path)
    config = load_robot_config(yaml_path)
    return build_robot(config, yaml_path, share_dir)


def build_robot(config: RobotConfig, yaml_path: Path, share_dir: Path | None = None) -> RobotModel:
    """Build the :class:`RobotModel` of an already validated ``config`` (see :func:`load_robot`)."""
    source = str(yaml_path)
    if share_dir is None:
        try:
            share_dir = example_robot_data_share_dir()
        except ConfigError:
            share_dir = None  # a URDF given by path still loads without it
    urdf_path = _resolve_urdf(config.urdf, Path(yaml_path), share_dir)
    if urdf_path is None:
        raise ConfigError(source, "urdf", config.urdf, "URDF file not found")
    try:
        full = pin.buildModelFromUrdf(str(urdf_path), pin.JointModelFreeFlyer())
    except (RuntimeError, ValueError) as exc:
        raise ConfigError(source, "urdf", config.urdf, f"URDF does not load: {exc}") from exc
    if full.njoints < 3 or full.joints[1].shortname() != "JointModelFreeFlyer":
        raise ConfigError(source, "urdf", config.urdf, "expected a robot with movable joints")

    joint_names_full = [str(n) for n in list(full.names)[2:]]
    frame_names = [str(f.name) for f in full.frames]
    for frame, extra in config.extra_frames.items():
        key = f"extra_frames.{frame}"
        if frame in frame_names:
            raise ConfigError(source, key, frame, "the URDF already has a frame of that name")
        if extra.parent not in frame_names:
            raise ConfigError(
                source,
                f"{key}.parent",
                extra.parent,
                "no such frame in URDF" + _close(extra.parent, frame_names),
            )
        parent_id = full.getFrameId(extra.parent)
        parent = full.frames[parent_id]
        placement = parent.placement * extra.placement()
        kind = pin.FrameType.OP_FRAME
        full.addFrame(pin.Frame(frame, parent.parentJoint, parent_id, placement, kind))
        frame_names.append(frame)

    def check_joint(key: str, name: str, allow_locked: bool = False) -> None:
        if name not in joint_names_full:
            raise ConfigError(
                source, key, name, "no such joint in URDF" + _close(name, joint_names_full)
            )
        if not allow_locked and name in config.locked_joints:
            raise ConfigError(source, key, name, "joint is locked (locked_joints)")

    for i, name in enumerate(config.locked_joints):
        check_joint(f"locked_joints[{i}]", name, allow_locked=True)
    for key in FRAME_KEYS:
        frame = getattr(config.frames, key)
        if frame not in frame_names:
            raise ConfigError(
                source, f"frames.{key}", frame, "no such frame in URDF" + _close(frame, frame_names)
            )
    for name in config.joint_weights.joints:
        check_joint(f"joint_weights.joints.{name}", name)
    for name in config.v_avg.joints_radps:
        check_joint(f"v_avg.joints_radps.{name}", name)
    for name in config.joint_limits_rad:
        check_joint(f"joint_limits_rad.{name}", name)
    for name in config.initial_posture.joints_rad:
        check_joint(f"initial_posture.joints_rad.{name}", name, allow_locked=True)
    reference = config.constraints.joint_reference
    for i, name in enumerate(reference.joints):
        check_joint(f"constraints.joint_reference.joints[{i}]", name)
    for name in reference.targets_rad:
        if name not in reference.joints:
            raise ConfigError(
                source,
                f"constraints.joint_reference.targets_rad.{name}",
                name,
                "not listed in constraints.joint_reference.joints",
            )

    # Full-model initial configuration (locked joints are frozen at these values).
    q_full = pin.neutral(full)
    for name in joint_names_full:
        joint = full.joints[full.getJointId(name)]
        if joint.nq != 1 or joint.nv != 1:
            if name in config.locked_joints:
                continue
            raise ConfigError(
                source,
                "urdf",
                config.urdf,
                f"joint {name} has {joint.nq} position coordinates, not 1 (only revolute and "
                f"prismatic joints are driven; continuous ones have 2); lock it (locked_joints)",
            )
        lower = full.lowerPositionLimit[joint.idx_q]
        upper = full.upperPositionLimit[joint.idx_q]
        value = config.initial_posture.joints_rad.get(name, 0.0)
        q_full[joint.idx_q] = float(np.clip(value, lower, upper)) if lower <= upper else value
    locked_ids = [full.getJointId(n) for n in config.locked_joints]
    model = pin.buildReducedModel(full, locked_ids, q_full) if locked_ids else full.copy()
    locked_values = MappingProxyType(
        {n: float(q_full[full.joints[full.getJointId(n)].idx_q]) for n in config.locked_joints}
    )

    joint_names = tuple(str(n) for n in list(model.names)[2:])
    lower = np.array(model.lowerPositionLimit[7:], dtype=float)
    upper = np.array(model.upperPositionLimit[7:], dtype=float)
    velocity_limit = np.array(model.velocityLimit[6:], dtype=float)
    margin = config.joint_limit_margin_rad
    for i, name in enumerate(joint_names):
        if not (np.isfinite(lower[i]) and np.isfinite(upper[i]) and lower[i] < upper[i]):
            raise ConfigError(
                source, "urdf", config.urdf, f"joint {name} has no finite position limits"
            )
        lo, hi = lower[i] + margin, upper[i] - margin
        if name in config.joint_limits_rad:
            lo_cfg, hi_cfg = config.joint_limits_rad[name]
            if lo_cfg < lower[i] - 1e-12 or hi_cfg > upper[i] + 1e-12:
                raise ConfigError(
                    source,
                    f"joint_limits_rad.{name}",
                    [lo_cfg, hi_cfg],
                    f"may only tighten the URDF limits [{lower[i]:.4f}, {upper[i]:.4f}]",
                )
            lo, hi = max(lo, lo_cfg), min(hi, hi_cfg)
        if lo >= hi:
            raise ConfigError(
                source, "joint_limit_margin_rad", margin, f"leaves no range for joint {name}"
            )
        lower[i], upper[i] = lo, hi
    model.lowerPositionLimit[7:] = lower
    model.upperPositionLimit[7:] = upper
    # The base has no position limits; finite bounds keep randomConfiguration usable.
    model.lowerPositionLimit[:7] = -10.0
    model.upperPositionLimit[:7] = 10.0

    # Initial posture: listed joints must lie within the (tightened) limits.
    q0 = pin.neutral(model)
    for i, name in enumerate(joint_names):
        if name in config.initial_posture.joints_rad:
            value = config.initial_posture.joints_rad[name]
            if not lower[i] <= value <= upper[i]:
                raise ConfigError(
                    source,
                    f"initial_posture.joints_rad.{name}",
                    value,
                    f"outside the joint limits [{lower[i]:.4f}, {upper[i]:.4f}]",
                )
            q0[7 + i] = value
        else:
            q0[7 + i] = float(np.clip(0.0, lower[i], upper[i]))
    frame_ids = MappingProxyType(
        {key: int(model.getFrameId(getattr(config.frames, key))) for key in FRAME_KEYS}
    )
    data = model.createData()
    pin.framesForwardKinematics(model, data, q0)
    sole_mid = 0.5 * sum(data.oMf[frame_ids[k]].translation for k in FEET)
    q0[:3] -= sole_mid

    w_q = np.empty(model.nv)
    w_q[:3] = config.joint_weights.base_translation
    w_q[3:6] = config.joint_weights.base_rotation
    for i, name in enumerate(joint_names):
        w_q[6 + i] = config.joint_weights.joints.get(name, config.joint_weights.default)

    v_avg = np.empty(model.nv)
    v_avg[:3] = config.v_avg.base_translation_mps
    v_avg[3:6] = config.v_avg.base_rotation_radps
    for i, name in enumerate(joint_names):
        if name in config.v_avg.joints_radps:
            v_avg[6 + i] = config.v_avg.joints_radps[name]
        elif np.isfinite(velocity_limit[i]) and velocity_limit[i] > 0.0:
            v_avg[6 + i] = config.v_avg.fraction_of_urdf_limit * velocity_limit[i]
        else:
            raise ConfigError(
                source,
                f"v_avg.joints_radps.{name}",
                None,
                "the URDF gives no velocity limit for this joint; set it here",
            )

    ref_idx = np.array([joint_names.index(j) for j in reference.joints], dtype=np.int64)
    ref_rad = np.array(
        [
            reference.targets_rad.get(j, q0[7 + i])
            for j, i in zip(reference.joints, ref_idx, strict=True)
        ],
        dtype=float,
    )
    for j, value, i in zip(reference.joints, ref_rad, ref_idx, strict=True):
        if not lower[i] <= value <= upper[i]:
            raise ConfigError(
                source,
                f"constraints.joint_reference.targets_rad.{j}",
                float(value),
                "outside the joint limits",
            )

    polygons = MappingProxyType(
        {k: _readonly(np.asarray(getattr(config.sole_polygons_m, k), dtype=float)) for k in FEET}
    )
    package_dir = share_dir
    return RobotModel(
        config=config,
        source=source,
        urdf_path=urdf_path,
        package_dir=package_dir,
        model=model,
        frame_ids=frame_ids,
        joint_names=joint_names,
        joint_lower_rad=_readonly(lower),
        joint_upper_rad=_readonly(upper),
        v_avg_tangent=_readonly(v_avg),
        w_q=_readonly(w_q),
        q_initial=_readonly(q0),
        joint_reference_indices=_readonly(ref_idx),
        joint_reference_rad=_readonly(ref_rad),
        sole_polygons_m=polygons,
        locked_joint_values_rad=locked_values,
        mass_kg=float(pin.computeTotalMass(model)),
    )


def _readonly(array: NDArray[Any]) -> NDArray[Any]:
    array.setflags(write=False)
    return array


def replace_config(robot: RobotModel, **changes: Any) -> RobotModel:
    """Rebuild ``robot`` with some top-level config fields replaced (tests, tuning)."""
    return build_robot(
        dataclasses.replace(robot.config, **changes), Path(robot.source), robot.package_dir
    )
