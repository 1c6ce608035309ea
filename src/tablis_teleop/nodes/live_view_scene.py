"""Foxglove messages of the live view, from the geometry of :mod:`tablis_teleop.core.view`.

No rclpy here: link poses become ``foxglove.FrameTransforms`` (one transform
``world -> <prefix>/<link>`` per link) and a stick-figure ``SceneEntity``;
balance markers and force arrows become ``SceneEntity`` s in ``world``;
delay statistics and the teleop mode become plain dicts for JSON channels.
Colours and sizes are the view's choice (``STYLE``), not configuration.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
from foxglove.messages import (
    ArrowPrimitive,
    Color,
    FrameTransform,
    FrameTransforms,
    LinePrimitive,
    LinePrimitiveLineType,
    ModelPrimitive,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    Timestamp,
    Vector3,
)

from tablis_teleop.core.types import TeleopState
from tablis_teleop.core.view.link_poses import LinkPoses
from tablis_teleop.core.view.markers import Arrow, BalanceMarkers, balance_markers, force_arrow
from tablis_teleop.core.view.meshes import MeshPart
from tablis_teleop.topics import TELEOP_MODE

WORLD_FRAME = "world"
STYLE = {
    "slave": (0.25, 0.55, 0.95, 1.0),
    "master": (0.95, 0.55, 0.2, 1.0),
    "com": (0.9, 0.1, 0.1, 1.0),
    "dcm": (0.1, 0.7, 0.2, 1.0),
    "extended_dcm": (0.1, 0.4, 0.1, 1.0),
    "ccm": (0.6, 0.1, 0.8, 1.0),
    "zmp_ref": (0.95, 0.85, 0.1, 1.0),
    "zmp_measured": (0.1, 0.1, 0.1, 1.0),
    "support": (0.2, 0.8, 0.8, 1.0),
    "force": (0.9, 0.3, 0.1, 0.9),
    "mesh": (0.75, 0.75, 0.78, 1.0),
}
JOINT_SPHERE_M = 0.03
MARKER_SPHERE_M = 0.04
LINE_M = 0.015


def timestamp(ns: int) -> Timestamp:
    """A foxglove Timestamp of ``ns`` nanoseconds."""
    return Timestamp(sec=int(ns // 1_000_000_000), nsec=int(ns % 1_000_000_000))


def _color(key: str) -> Color:
    r, g, b, a = STYLE[key]
    return Color(r=r, g=g, b=b, a=a)


def _pose(position: Iterable[float], quaternion_xyzw: Iterable[float] = (0, 0, 0, 1)) -> Pose:
    x, y, z = (float(v) for v in position)
    qx, qy, qz, qw = (float(v) for v in quaternion_xyzw)
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))


def _sphere(position: Iterable[float], size_m: float, color: str) -> SpherePrimitive:
    return SpherePrimitive(
        pose=_pose(position), size=Vector3(x=size_m, y=size_m, z=size_m), color=_color(color)
    )


def _points(points_m: np.ndarray) -> list[Point3]:
    return [Point3(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in points_m.reshape(-1, 3)]


def link_transforms(poses: LinkPoses, prefix: str, stamp_ns: int) -> list[FrameTransform]:
    """One ``world -> <prefix>/<link>`` transform per link."""
    t = timestamp(stamp_ns)
    out = []
    for name, p, q in zip(poses.names, poses.positions_m, poses.quaternions_xyzw, strict=True):
        out.append(
            FrameTransform(
                timestamp=t,
                parent_frame_id=WORLD_FRAME,
                child_frame_id=f"{prefix}/{name}",
                translation=Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                rotation=Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])),
            )
        )
    return out


def frame_transforms(transforms: list[FrameTransform]) -> FrameTransforms:
    """The FrameTransforms message of ``transforms``."""
    return FrameTransforms(transforms=transforms)


def skeleton_entity(poses: LinkPoses, entity_id: str, color: str, stamp_ns: int) -> SceneEntity:
    """Stick figure: a line per parent -> child link pair and a sphere at every link origin."""
    segments = poses.segments_m()
    lines = [
        LinePrimitive(
            type=LinePrimitiveLineType.LineList,
            pose=_pose((0, 0, 0)),
            thickness=LINE_M,
            points=_points(segments),
            color=_color(color),
        )
    ]
    spheres = [_sphere(p, JOINT_SPHERE_M, color) for p in poses.positions_m]
    return SceneEntity(
        timestamp=timestamp(stamp_ns),
        frame_id=WORLD_FRAME,
        id=entity_id,
        lines=lines,
        spheres=spheres,
    )


def mesh_entities(
    parts: Iterable[MeshPart], prefix: str, data: Mapping[str, bytes], stamp_ns: int
) -> list[SceneEntity]:
    """One entity per mesh, locked to its link frame ``<prefix>/<link>`` (sent once)."""
    out = []
    for k, part in enumerate(parts):
        sx, sy, sz = (float(v) for v in part.scale)
        model = ModelPrimitive(
            pose=_pose(part.position_m, part.quaternion_xyzw),
            scale=Vector3(x=sx, y=sy, z=sz),
            color=_color("mesh"),
            override_color=True,
            media_type=part.media_type,
            data=data[str(part.mesh_path)],
        )
        out.append(
            SceneEntity(
                timestamp=timestamp(stamp_ns),
                frame_id=f"{prefix}/{part.link}",
                id=f"{prefix}_mesh_{k}",
                frame_locked=True,
                models=[model],
            )
        )
    return out


def balance_entity(markers: BalanceMarkers, stamp_ns: int) -> SceneEntity:
    """COM (and its floor shadow), DCM, extended DCM, CCM, ZMPs and the support polygon."""
    spheres = [
        _sphere(markers.com_m, 1.5 * MARKER_SPHERE_M, "com"),
        _sphere(markers.com_ground_m, MARKER_SPHERE_M, "com"),
        _sphere(markers.dcm_m, MARKER_SPHERE_M, "dcm"),
        _sphere(markers.extended_dcm_m, MARKER_SPHERE_M, "extended_dcm"),
        _sphere(markers.ccm_m, MARKER_SPHERE_M, "ccm"),
        _sphere(markers.zmp_ref_m, MARKER_SPHERE_M, "zmp_ref"),
    ]
    if markers.zmp_measured_m is not None:
        spheres.append(_sphere(markers.zmp_measured_m, MARKER_SPHERE_M, "zmp_measured"))
    lines = []
    if markers.support_loop_m.shape[0]:
        lines.append(
            LinePrimitive(
                type=LinePrimitiveLineType.LineStrip,
                pose=_pose((0, 0, 0)),
                thickness=LINE_M,
                points=_points(markers.support_loop_m),
                color=_color("support"),
            )
        )
    return SceneEntity(
        timestamp=timestamp(stamp_ns),
        frame_id=WORLD_FRAME,
        id="balance",
        spheres=spheres,
        lines=lines,
    )


def forces_entity(arrows: Iterable[Arrow], stamp_ns: int) -> SceneEntity:
    """One arrow per limb force (zero forces left out)."""
    prims = []
    for a in arrows:
        if a.length_m <= 0.0:
            continue
        head = min(0.05, 0.3 * a.length_m)
        prims.append(
            ArrowPrimitive(
                pose=_pose(a.origin_m, a.quaternion_xyzw),
                shaft_length=a.length_m - head,
                shaft_diameter=0.015,
                head_length=head,
                head_diameter=0.04,
                color=_color("force"),
            )
        )
    return SceneEntity(
        timestamp=timestamp(stamp_ns), frame_id=WORLD_FRAME, id="forces", arrows=prims
    )


def _xyz(point: Any) -> tuple[float, float, float]:
    return (point.x, point.y, point.z)


def limb_force_arrows(
    sensors: Any, poses: LinkPoses, links: Mapping[str, str], scale_m_per_n: float
) -> list[Arrow]:
    """The world force of each limb of a SlaveSensors, at its sensor link (``links[limb]``)."""
    return [
        force_arrow(
            poses.position_of(link), _xyz(getattr(sensors, limb).world.force), scale_m_per_n
        )
        for limb, link in links.items()
        if link in poses.names
    ]


def assist_markers(state: Any) -> BalanceMarkers:
    """Markers of a BalanceState (balance_assist), on the lower foot's floor."""
    zmp = _xyz(state.zmp_measured) if state.zmp_measured_valid else None
    return balance_markers(
        _xyz(state.com),
        _xyz(state.dcm),
        _xyz(state.extended_dcm),
        _xyz(state.ccm),
        _xyz(state.zmp_ref),
        zmp,
        [(p.x, p.y) for p in state.support_region.points],
        min(state.left_foot.floor_height_m, state.right_foot.floor_height_m),
    )


def stabilizer_markers(state: Any, truth: Any | None) -> BalanceMarkers:
    """Markers of a StabilizerState (no CCM there: the DCM stands in); the sim's support polygon."""
    zmp = _xyz(state.zmp_measured) if state.zmp_measured_valid else None
    dcm = _xyz(state.dcm_measured)
    polygon = [(p.x, p.y) for p in truth.support_polygon.points] if truth is not None else []
    return balance_markers(
        _xyz(state.com_measured), dcm, dcm, dcm, _xyz(state.zmp_ref), zmp, polygon
    )


def scene_update(entities: list[SceneEntity]) -> SceneUpdate:
    """The SceneUpdate of ``entities`` (each replaces the one with its id)."""
    return SceneUpdate(entities=entities)


DELAY_FIELDS = (
    "window_s",
    "sent",
    "received",
    "lost",
    "loss_ratio",
    "mean_s",
    "p50_s",
    "p99_s",
    "max_s",
    "min_s",
)
DELAY_SCHEMA = {
    "title": "tablis.DelayStatistics",
    "type": "object",
    "description": "newest /delay/statistics window per segment and clock (s)",
    "properties": {"segments": {"type": "object"}},
}
MODE_SCHEMA = {
    "title": "tablis.TeleopMode",
    "type": "object",
    "description": TELEOP_MODE,
    "properties": {
        "state": {"type": "string"},
        "dual_arm": {"type": "boolean"},
        "unknown_terrain": {"type": "boolean"},
        "reason": {"type": "string"},
    },
}
STATUS_SCHEMA = {
    "title": "tablis.LiveViewStatus",
    "type": "object",
    "description": "what the live view last read",
    "properties": {"sim_time_s": {"type": "number"}},
}


def delay_json(windows: Mapping[tuple[str, str], Any]) -> dict[str, Any]:
    """``{"segments": {"<segment>/<clock>": {field: value}}}`` of the newest windows."""
    return {
        "segments": {
            f"{segment}/{clock}": {f: _plain(getattr(msg, f)) for f in DELAY_FIELDS}
            for (segment, clock), msg in sorted(windows.items())
        }
    }


def _plain(value: Any) -> Any:
    return value.item() if hasattr(value, "item") else value


def mode_json(msg: Any) -> dict[str, Any]:
    """The TeleopMode message as a dict (state by name)."""
    try:
        state = TeleopState(int(msg.state)).name
    except ValueError:
        state = str(int(msg.state))
    return {
        "state": state,
        "dual_arm": bool(msg.dual_arm),
        "unknown_terrain": bool(msg.unknown_terrain),
        "reason": str(msg.reason),
        "last_request_refused": bool(msg.last_request_refused),
        "accepted_changes": int(msg.accepted_changes),
        "refused_requests": int(msg.refused_requests),
    }
