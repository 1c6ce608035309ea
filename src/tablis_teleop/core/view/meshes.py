"""Visual meshes of a robot, placed in its link frames (for the live view's 3D models).

Pinocchio reads the URDF's ``<visual>`` elements
(:func:`pinocchio.buildGeomFromUrdf`, the same parser the model came from):
each geometry object has a mesh file, a scale and a placement relative to its
parent *joint*. The view draws meshes locked to the link (body) frames it
publishes, so each placement is re-expressed in its body frame,
``link_T_mesh = (joint_T_link)^-1 * joint_T_mesh``. Meshes of formats a
Foxglove ``ModelPrimitive`` cannot embed (``MEDIA_TYPES``) are left out.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

Vec = NDArray[np.float64]
MEDIA_TYPES = {".stl": "model/stl", ".dae": "model/vnd.collada+xml", ".glb": "model/gltf-binary"}


@dataclass(frozen=True)
class MeshPart:
    """One visual mesh: its file, its link frame and its pose and scale in that frame."""

    link: str
    mesh_path: Path
    media_type: str
    scale: Vec
    position_m: Vec
    quaternion_xyzw: Vec


def mesh_parts(model: pin.Model, visuals: pin.GeometryModel) -> tuple[MeshPart, ...]:
    """The meshes of ``visuals`` in the body frames of ``model`` (see module docstring)."""
    parts = []
    for geometry in visuals.geometryObjects:
        path = Path(str(geometry.meshPath))
        media_type = MEDIA_TYPES.get(path.suffix.lower())
        frame = model.frames[int(geometry.parentFrame)]
        if media_type is None or frame.type != pin.FrameType.BODY:
            continue
        if int(frame.parentJoint) != int(geometry.parentJoint):
            continue  # a geometry not on its frame's joint cannot be locked to that frame
        xyzquat = pin.SE3ToXYZQUAT(frame.placement.inverse() * geometry.placement)
        parts.append(
            MeshPart(
                str(frame.name),
                path,
                media_type,
                np.asarray(geometry.meshScale, dtype=float).copy(),
                xyzquat[:3].copy(),
                xyzquat[3:].copy(),
            )
        )
    return tuple(parts)


def load_visuals(model: pin.Model, urdf_path: Path, package_dir: Path | None) -> pin.GeometryModel:
    """The URDF's visual geometry for ``model`` (mesh paths resolved against ``package_dir``)."""
    dirs = [str(package_dir)] if package_dir is not None else []
    return pin.buildGeomFromUrdf(model, str(urdf_path), pin.GeometryType.VISUAL, package_dirs=dirs)
