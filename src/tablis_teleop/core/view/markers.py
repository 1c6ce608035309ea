"""Marker geometry of the live view: balance points, support polygon, force arrows.

Pure geometry from the balance assist's and the stabilizer's state (arrays
in, a dataclass out); how it is drawn (colours, sizes, message types) is the
node's business.

* The support polygon is drawn as a closed loop at floor height: the
  hull's vertices in their order, the first repeated at the end.
* A force arrow starts at the sensor origin and points along the force;
  its length is ``|f| * scale_m_per_n``, its orientation the shortest
  rotation taking the arrow's +x axis onto ``f / |f|``
  (``q = normalize([x × f̂, 1 + x · f̂])``, with a half turn about z
  when ``f̂ = -x``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tablis_teleop.core.errors import InputRejected

Vec = NDArray[np.float64]
_X_AXIS = np.array([1.0, 0.0, 0.0])


def _point(field: str, value: object, size: int = 3) -> Vec:
    out = np.asarray(value, dtype=float).reshape(-1)
    if out.shape != (size,) or not np.all(np.isfinite(out)):
        raise InputRejected(field, out.tolist(), f"expected {size} finite numbers")
    return out


def polygon_loop_m(vertices_xy: object, floor_z_m: float = 0.0) -> Vec:
    """(N + 1, 3) closed loop through the polygon's vertices at ``floor_z_m`` (m).

    An empty polygon gives an empty (0, 3) array.
    """
    xy = np.asarray(vertices_xy, dtype=float).reshape(-1, 2)
    if xy.shape[0] == 0:
        return np.zeros((0, 3))
    if not np.all(np.isfinite(xy)) or not np.isfinite(floor_z_m):
        raise InputRejected("support_polygon", xy.tolist(), "non-finite vertex")
    loop = np.column_stack([xy, np.full(xy.shape[0], float(floor_z_m))])
    return np.vstack([loop, loop[:1]])


@dataclass(frozen=True)
class Arrow:
    """An arrow from ``origin_m`` along +x of ``quaternion_xyzw``, ``length_m`` long."""

    origin_m: Vec
    quaternion_xyzw: Vec
    length_m: float


def force_arrow(origin_m: object, force_n: object, scale_m_per_n: float) -> Arrow:
    """The arrow of force ``force_n`` (N) applied at ``origin_m`` (m); see module docstring."""
    origin = _point("origin_m", origin_m)
    force = _point("force_n", force_n)
    if not (np.isfinite(scale_m_per_n) and scale_m_per_n > 0.0):
        raise ValueError(f"scale_m_per_n must be > 0, got {scale_m_per_n}")
    magnitude = float(np.linalg.norm(force))
    if magnitude < 1e-12:
        return Arrow(origin, np.array([0.0, 0.0, 0.0, 1.0]), 0.0)
    direction = force / magnitude
    dot = float(_X_AXIS @ direction)
    if dot < -1.0 + 1e-12:
        quaternion = np.array([0.0, 0.0, 1.0, 0.0])
    else:
        quaternion = np.concatenate([np.cross(_X_AXIS, direction), [1.0 + dot]])
        quaternion /= np.linalg.norm(quaternion)
    return Arrow(origin, quaternion, magnitude * scale_m_per_n)


@dataclass(frozen=True)
class BalanceMarkers:
    """Points of the balance state in the world (m); a ZMP that is not valid is None."""

    com_m: Vec
    com_ground_m: Vec
    dcm_m: Vec
    extended_dcm_m: Vec
    ccm_m: Vec
    zmp_ref_m: Vec
    zmp_measured_m: Vec | None
    support_loop_m: Vec


def balance_markers(
    com_m: object,
    dcm_m: object,
    extended_dcm_m: object,
    ccm_m: object,
    zmp_ref_m: object,
    zmp_measured_m: object | None,
    support_xy_m: object,
    floor_z_m: float = 0.0,
) -> BalanceMarkers:
    """Validated marker points; the DCM/CCM and COM shadow are put on the floor.

    The DCM and CCM are ground points of the LIPM (thesis ch. 3): their z is
    the floor's, whatever the message carries; ``com_ground_m`` is the COM's
    vertical projection, so the view shows it against the support polygon.
    """
    com = _point("com", com_m)
    on_floor = []
    for field, value in (("dcm", dcm_m), ("extended_dcm", extended_dcm_m), ("ccm", ccm_m)):
        point = _point(field, value).copy()
        point[2] = floor_z_m
        on_floor.append(point)
    zmp = None if zmp_measured_m is None else _point("zmp_measured", zmp_measured_m)
    return BalanceMarkers(
        com_m=com,
        com_ground_m=np.array([com[0], com[1], floor_z_m]),
        dcm_m=on_floor[0],
        extended_dcm_m=on_floor[1],
        ccm_m=on_floor[2],
        zmp_ref_m=_point("zmp_ref", zmp_ref_m),
        zmp_measured_m=zmp,
        support_loop_m=polygon_loop_m(support_xy_m, floor_z_m),
    )
