"""The robot YAML's URDF made loadable by PyBullet, and physically derived PD gains.

:func:`prepare_urdf` writes a patched copy of the URDF of a
:class:`~tablis_teleop.core.kinematics.robot_model.RobotModel` to a cache
directory (``build/sim_cache`` by default; PyBullet cannot resolve
``package://`` URIs):

* every ``<mesh filename>`` becomes an absolute path (``package://P/...``
  under the robot's package dir, relative names under the URDF's directory);
* every ``extra_frames`` entry of the robot YAML becomes a massless link on
  a fixed joint at its offset from its parent link, so a sole (or any
  sensor) frame the URDF lacks is a link PyBullet can report poses and
  contacts of; a robot without extra frames keeps its URDF's link set;
* links without ``<inertial>`` get an explicit zero mass, as Pinocchio
  assumes (PyBullet would otherwise give them 1 kg);
* with ``sole_collision="box"`` (default) the feet collide through one box
  per sole whose footprint is the bounding box of the robot YAML's sole
  polygon, bottom face on the sole frame; the meshes of the links rigidly
  attached to the sole are dropped. The simulated support polygon is then
  exactly the one the stabilizer and the balance assist reason with; the
  convex hull of a foot mesh touches a plane at a few arbitrary vertices
  (on Talos: a 0.13 × 0.05 m patch instead of the 0.21 × 0.13 m sole).

:func:`pd_gains` turns torque limits into position-servo gains: the
stiffness makes the URDF effort limit the torque at a ``position_error_at_effort_rad``
error, the damping gives ``damping_ratio`` for the joint's free-swing
inertia ``1 / (M⁻¹)_ii`` (fixed base, initial posture), and a joint whose
``ω = sqrt(Kp / I)`` would make the explicit 1 kHz servo loop too stiff
(``ω Δt > max_omega_dt``) is softened.

:func:`cap_coupled_damping` then checks the joints together: the per-joint
rule sees each joint with the base fixed, but in the sim the pelvis floats,
and a light pelvis between damped hips and waist is a mode of its own. Its
explicit-damping bound is ``λ_max(Λ K_d) Δt < 2`` with ``Λ`` the joint block
of the floating-base ``M⁻¹`` (:func:`floating_base_mobility`); on the G1
(3.8 kg pelvis, Talos' is 13.5 kg) the per-joint gains give 5.2 on the
waist-pitch/hip-pitch mode, which chattered at the 2 ms period and toppled
the robot in 4.3 s. The feet's contacts only remove mobility, so the bound
computed without them is on the safe side.
"""

from __future__ import annotations

import hashlib
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from tablis_teleop.core.config import param, require
from tablis_teleop.core.errors import ConfigError
from tablis_teleop.core.kinematics.robot_model import FEET, RobotModel
from tablis_teleop.paths import REPO_ROOT

DEFAULT_CACHE_DIR = REPO_ROOT / "build" / "sim_cache"
SOLE_COLLISIONS = ("box", "urdf")


@dataclass(frozen=True)
class PdGainsConfig:
    """Rule for the joint servo gains (see module docstring)."""

    position_error_at_effort_rad: float = param(
        0.04,
        "position error at which the servo reaches the URDF effort limit (rad)",
        lo=1e-3,
        hi=1.0,
    )
    damping_ratio: float = param(1.0, "damping ratio at the free-swing inertia", lo=0.05, hi=5.0)
    max_omega_dt: float = param(
        0.8, "cap of sqrt(Kp/I) * physics dt (explicit PD)", lo=0.05, hi=1.5
    )
    max_coupled_damping_dt: float = param(
        1.5,
        "cap of lambda_max(M^-1 Kd) * physics dt over all joints, floating base (stable < 2)",
        lo=0.1,
        hi=1.95,
    )

    def __post_init__(self) -> None:
        require(
            self.position_error_at_effort_rad > 0.0,
            "PdGainsConfig",
            "position_error_at_effort_rad",
            self.position_error_at_effort_rad,
            "must be > 0",
        )


def _mesh_path(filename: str, urdf_dir: Path, package_dir: Path | None, source: str) -> str:
    if filename.startswith("package://"):
        if package_dir is None:
            raise ConfigError(
                source,
                "urdf",
                filename,
                "package:// mesh path but no package directory (example-robot-data)",
            )
        return str(package_dir / filename[len("package://") :])
    if filename.startswith("file://"):
        return filename[len("file://") :]
    path = Path(filename)
    return str(path if path.is_absolute() else urdf_dir / path)


def _rigid_group(root: ET.Element, link: str) -> set[str]:
    """Links joined to ``link`` by fixed joints only (including ``link``)."""
    fixed = [
        (j.find("parent").get("link"), j.find("child").get("link"))  # type: ignore[union-attr]
        for j in root.findall("joint")
        if j.get("type") == "fixed"
    ]
    group = {link}
    changed = True
    while changed:
        changed = False
        for parent, child in fixed:
            if (parent in group) != (child in group):
                group |= {parent, child}
                changed = True
    return group


def _add_extra_frame_links(root: ET.Element, robot: RobotModel) -> None:
    """Append one link + fixed joint per ``extra_frames`` entry (YAML order).

    The parent must be an URDF link or an extra frame listed before it: a
    Pinocchio joint frame has no URDF element to hang a link on.
    """
    links = {link.get("name") for link in root.findall("link")}
    joints = {joint.get("name") for joint in root.findall("joint")}
    for frame, extra in robot.config.extra_frames.items():
        key = f"extra_frames.{frame}"
        if extra.parent not in links:
            raise ConfigError(
                robot.source,
                f"{key}.parent",
                extra.parent,
                "the sim hangs extra frames on URDF links (or earlier extra frames) only",
            )
        joint_name = f"{frame}_extra_frame_joint"
        if joint_name in joints:
            raise ConfigError(robot.source, key, frame, f"URDF already has a joint {joint_name}")
        ET.SubElement(root, "link", name=frame)  # massless: inertial added below
        joint = ET.SubElement(root, "joint", name=joint_name, type="fixed")
        ET.SubElement(joint, "parent", link=extra.parent)
        ET.SubElement(joint, "child", link=frame)
        ET.SubElement(
            joint,
            "origin",
            xyz=" ".join(f"{v:.9g}" for v in extra.xyz_m),
            rpy=" ".join(f"{v:.9g}" for v in extra.rpy_rad),
        )
        links.add(frame)
        joints.add(joint_name)


def patched_urdf_text(
    robot: RobotModel, sole_collision: str = "box", sole_box_thickness_m: float = 0.02
) -> str:
    """The URDF text PyBullet loads (see module docstring).

    Raises:
        ConfigError: unknown ``sole_collision``, a sole frame that is neither
            an URDF link nor an extra frame, an extra frame whose parent is no
            link, or a ``package://`` path without a package directory.

    """
    source = robot.source
    if sole_collision not in SOLE_COLLISIONS:
        raise ConfigError("sim", "sole_collision", sole_collision, f"not one of {SOLE_COLLISIONS}")
    tree = ET.parse(robot.urdf_path)
    root = tree.getroot()
    urdf_dir = robot.urdf_path.parent
    for mesh in root.iter("mesh"):
        name = mesh.get("filename")
        if name:
            mesh.set("filename", _mesh_path(name, urdf_dir, robot.package_dir, source))
    _add_extra_frame_links(root, robot)
    links = {link.get("name"): link for link in root.findall("link")}
    for link in links.values():
        if link.find("inertial") is None:
            inertial = ET.SubElement(link, "inertial")
            ET.SubElement(inertial, "mass", value="0")
            ET.SubElement(inertial, "inertia", ixx="0", ixy="0", ixz="0", iyy="0", iyz="0", izz="0")
    if sole_collision == "box":
        for foot in FEET:
            frame = getattr(robot.config.frames, foot)
            if frame not in links:
                raise ConfigError(
                    source,
                    f"frames.{foot}",
                    frame,
                    "sole_collision=box needs the sole frame to be an URDF link or extra frame",
                )
            for name in _rigid_group(root, frame):
                for collision in links[name].findall("collision"):
                    links[name].remove(collision)
            polygon = np.asarray(robot.sole_polygons_m[foot])
            lo, hi = polygon.min(axis=0), polygon.max(axis=0)
            size = (*(hi - lo), sole_box_thickness_m)
            centre = (*(0.5 * (hi + lo)), 0.5 * sole_box_thickness_m)
            collision = ET.SubElement(links[frame], "collision", name=f"{foot}_sole_box")
            ET.SubElement(
                collision, "origin", xyz=" ".join(f"{v:.6f}" for v in centre), rpy="0 0 0"
            )
            geometry = ET.SubElement(collision, "geometry")
            ET.SubElement(geometry, "box", size=" ".join(f"{v:.6f}" for v in size))
    return ET.tostring(root, encoding="unicode")


def prepare_urdf(
    robot: RobotModel,
    cache_dir: Path | None = None,
    sole_collision: str = "box",
    sole_box_thickness_m: float = 0.02,
) -> Path:
    """Write :func:`patched_urdf_text` to ``cache_dir`` (content-addressed) and return its path."""
    text = patched_urdf_text(robot, sole_collision, sole_box_thickness_m)
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    directory = Path(cache_dir) if cache_dir is not None else DEFAULT_CACHE_DIR
    path = directory / f"{robot.config.name}-{digest}.urdf"
    if not path.is_file():
        directory.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".tmp{id(text)}")
        tmp.write_text(text)
        tmp.replace(path)  # atomic: concurrent sim processes may race here
    return path


def free_swing_inertia(robot: RobotModel) -> np.ndarray:
    """``1 / (M⁻¹)_ii`` per IK joint (kg m²): inertia with the other joints free, fixed base."""
    model = robot.model
    data = model.createData()
    mass = pin.crba(model, data, np.asarray(robot.q_initial))
    joints = np.array(mass[6:, 6:])
    joints = 0.5 * (joints + joints.T)
    return 1.0 / np.diag(np.linalg.inv(joints))


def pd_gains(
    effort_nm: np.ndarray, inertia_kgm2: np.ndarray, dt_s: float, config: PdGainsConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Servo stiffness (N m/rad) and damping (N m s/rad) per joint (see module docstring)."""
    effort = np.asarray(effort_nm, dtype=float)
    inertia = np.maximum(np.asarray(inertia_kgm2, dtype=float), 1e-6)
    kp = effort / config.position_error_at_effort_rad
    kp_max = (config.max_omega_dt / dt_s) ** 2 * inertia
    kp = np.minimum(kp, kp_max)
    kd = 2.0 * config.damping_ratio * np.sqrt(kp * inertia)
    # Explicit damping is stable while kd dt / I < 2; keep a factor 2 from it.
    kd = np.minimum(kd, inertia / dt_s)
    return kp, kd


def floating_base_mobility(robot: RobotModel) -> np.ndarray:
    """Joint block of the floating-base ``M⁻¹`` (1/(kg m²)) at the initial posture, IK joints."""
    minv = pin.computeMinverse(robot.model, robot.model.createData(), np.asarray(robot.q_initial))
    minv = np.triu(minv) + np.triu(minv, 1).T  # Pinocchio fills the upper triangle only
    return minv[6:, 6:]


def coupled_damping_dt(kd_nms: np.ndarray, mobility: np.ndarray, dt_s: float) -> float:
    """``λ_max(Λ K_d) Δt``: explicit joint damping is stable while this is below 2."""
    root = np.sqrt(np.asarray(kd_nms, dtype=float))
    return float(np.linalg.eigvalsh(root[:, None] * mobility * root[None, :])[-1] * dt_s)


def cap_coupled_damping(
    kd_nms: np.ndarray, mobility: np.ndarray, dt_s: float, config: PdGainsConfig
) -> np.ndarray:
    """Damping (N m s/rad) with ``λ_max(Λ K_d) Δt <= max_coupled_damping_dt`` (module docstring).

    ``kd_nms`` covers the joints of ``mobility`` (n x n). Gains that already
    satisfy the cap come back unchanged. Otherwise the fastest mode is
    softened where it lives: each joint's damping shrinks by the mode's excess
    to the power of its share of the mode, so joints outside it (the arms,
    when the pelvis chatters) keep theirs; a uniform scaling finishes the job
    should that not converge.
    """
    kd = np.array(kd_nms, dtype=float)
    cap = config.max_coupled_damping_dt
    for _ in range(500):
        root = np.sqrt(kd)
        values, vectors = np.linalg.eigh(root[:, None] * mobility * root[None, :])
        excess = values[-1] * dt_s / cap
        if excess <= 1.0:
            return kd
        share = vectors[:, -1] ** 2
        kd *= excess ** -(share / share.max())
    return kd / max(1.0, coupled_damping_dt(kd, mobility, dt_s) / cap)
