"""Predicted Support Region (PSR): convex hull of both soles on the floor (thesis 3.2.3, Fig 3.2).

The PSR is the convex hull of BOTH feet's floor projections, also while one foot
is in the air: if the DCM is inside it, the robot can brake by putting the swing
foot down at once. Every foot contributes its *safe region*, the sole rectangle
shrunk by per-side insets (front, back, in, out) ≈ (0.02, 0.01, 0.02, 0.01) m
[impl]; the DCM, CCM and COM constraints use hulls whose feet are shrunk by a
further margin (0.001 m and 0.01 m [impl], 0.02 m ours), as the public
implementation does.

Shrinking each foot and then taking the hull is slightly more conservative than
shrinking the hull (it is contained in the hull shrunk by the same margin), so a
point inside the margin hull is at least ``margin_m`` inside the PSR.

A swing foot is projected with its position and yaw only: it will land flat, so
its footprint on landing is what the robot can brake on ("predicted").

Hull of ≤ 16 points: Andrew's monotone chain in plain Python (≈ 4 µs for the 8
corners of two feet here, against ≈ 28 µs for ``scipy.spatial.ConvexHull``,
whose qhull set-up dominates at this size; the balance filter builds four hulls
in every cycle in which a foot moves). Larger point sets go to scipy. Tests
check both agree.

:class:`ConvexPolygon` stores the counter-clockwise vertices and the half-planes
``n_i · x ≤ b_i`` (unit outward normals). Degenerate hulls (all points
collinear or equal) are kept as a segment or a point; every query then answers
with finite numbers (nothing is strictly inside such a hull).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import ConvexHull

Array = NDArray[np.float64]

_SMALL_HULL_POINTS = 16
# Edges shorter than this are merged: they carry no area and make unit normals ill-defined.
_EDGE_EPS_M = 1e-12
# Line clipping: closer than this outside an edge counts as on it (rounding of the last step).
_ON_EDGE_M = 1e-12
# Line clipping: |n·d| below this fraction of |d|_1 counts as moving along the edge.
_PARALLEL_REL = 1e-12


@dataclass(frozen=True)
class SoleRect:
    """Axis-aligned sole rectangle in a foot frame (x forward, y left), in m."""

    x_min_m: float
    x_max_m: float
    y_min_m: float
    y_max_m: float

    def __post_init__(self) -> None:
        values = (self.x_min_m, self.x_max_m, self.y_min_m, self.y_max_m)
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"SoleRect bounds must be finite, got {values}")
        if self.x_min_m > self.x_max_m or self.y_min_m > self.y_max_m:
            raise ValueError(f"SoleRect bounds are inverted: {values}")

    def mirrored(self) -> SoleRect:
        """The same sole reflected across the foot's x axis (right foot → left foot)."""
        return SoleRect(self.x_min_m, self.x_max_m, -self.y_max_m, -self.y_min_m)

    def shrunk(self, front_m: float, back_m: float, left_m: float, right_m: float) -> SoleRect:
        """Move each side inward by the given distance; an overlap collapses to the midline."""
        x_min, x_max = self.x_min_m + back_m, self.x_max_m - front_m
        y_min, y_max = self.y_min_m + right_m, self.y_max_m - left_m
        if x_min > x_max:
            x_min = x_max = 0.5 * (x_min + x_max)
        if y_min > y_max:
            y_min = y_max = 0.5 * (y_min + y_max)
        return SoleRect(x_min, x_max, y_min, y_max)

    def corners(self) -> Array:
        """(4, 2) corners, counter-clockwise, starting at the back right."""
        return np.array(
            [
                [self.x_min_m, self.y_min_m],
                [self.x_max_m, self.y_min_m],
                [self.x_max_m, self.y_max_m],
                [self.x_min_m, self.y_max_m],
            ]
        )


def foot_safe_rect(
    right_sole: SoleRect,
    is_left: bool,
    inset_front_m: float,
    inset_back_m: float,
    inset_inner_m: float,
    inset_outer_m: float,
    extra_inset_m: float = 0.0,
) -> SoleRect:
    """Safe region of one foot in its own frame.

    ``right_sole`` is the right foot's sole; the left sole is its mirror image.
    The inner side is +y for the right foot and −y for the left foot.
    ``extra_inset_m`` is added on every side (the DCM/CCM margins).
    """
    sole = right_sole.mirrored() if is_left else right_sole
    inner, outer = inset_inner_m + extra_inset_m, inset_outer_m + extra_inset_m
    left_m, right_m = (outer, inner) if is_left else (inner, outer)
    return sole.shrunk(inset_front_m + extra_inset_m, inset_back_m + extra_inset_m, left_m, right_m)


def place_corners_xy(local_corners: ArrayLike, position_xy: ArrayLike, yaw_rad: float) -> Array:
    """Corners ``(N, 2)`` of a foot frame placed at ``position_xy`` with heading ``yaw_rad``."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    rot_t = np.array([[c, s], [-s, c]])  # transpose of R(yaw): row vectors times R^T
    return np.asarray(local_corners, dtype=float) @ rot_t + np.asarray(position_xy, dtype=float)[:2]


Point = tuple[float, float]


def place_corners(
    local_corners: list[Point], x_m: float, y_m: float, yaw_rad: float
) -> list[Point]:
    """Plain-float :func:`place_corners_xy` for the per-cycle path (a handful of points)."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return [(x_m + c * px - s * py, y_m + s * px + c * py) for px, py in local_corners]


def _monotone_chain(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Counter-clockwise hull (collinear points dropped) of a small point list.

    Andrew's monotone chain with the cross products written out (this runs
    several times per cycle; a helper call per turn test doubles its cost).
    """
    pts = sorted(points)
    if len(pts) > 1:  # drop exact duplicates (sorted, so they are neighbours)
        pts = [p for k, p in enumerate(pts) if k == 0 or p != pts[k - 1]]
    if len(pts) <= 2:
        return pts
    lower: list[tuple[float, float]] = []
    for p in pts:
        while len(lower) >= 2:
            (ox, oy), (ax, ay) = lower[-2], lower[-1]
            if (ax - ox) * (p[1] - oy) - (ay - oy) * (p[0] - ox) > 0.0:
                break
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, float]] = []
    for p in reversed(pts):
        while len(upper) >= 2:
            (ox, oy), (ax, ay) = upper[-2], upper[-1]
            if (ax - ox) * (p[1] - oy) - (ay - oy) * (p[0] - ox) > 0.0:
                break
            upper.pop()
        upper.append(p)
    hull = lower[:-1] + upper[:-1]
    if len(hull) < 3:
        # All points collinear: the chain keeps the two extremes (possibly twice).
        return [pts[0], pts[-1]]
    return hull


def convex_hull_xy(points: ArrayLike) -> Array:
    """Counter-clockwise vertices ``(N, 2)`` of the convex hull of 2-D points.

    Collinear boundary points are dropped. Degenerate input returns the two
    extreme points (collinear set) or a single point (all equal).

    Raises:
        ValueError: if the input is empty, not (M, 2) or not finite.

    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] == 0:
        raise ValueError(f"expected (M, 2) points, got shape {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise ValueError("hull points must be finite")
    if pts.shape[0] > _SMALL_HULL_POINTS:
        try:
            return pts[ConvexHull(pts).vertices]  # scipy returns 2-D hulls counter-clockwise
        except Exception:  # qhull rejects flat input; the chain handles it exactly
            pass
    return np.array(_monotone_chain([(x, y) for x, y in pts.tolist()]))


class ConvexPolygon:
    """A convex polygon with its half-plane form ``n_i · x ≤ b_i``.

    Stored as plain floats: with at most a dozen vertices a Python loop is
    several times faster than numpy's per-call overhead. The numpy views
    (:attr:`vertices`, :attr:`normals`, :attr:`offsets`) are built on demand.

    A polygon of 1 or 2 vertices (degenerate hull) has no half-planes.
    """

    __slots__ = ("_arrays", "_centroid", "_nb", "_v", "_vertices")

    def __init__(self, vertices: ArrayLike | list[Point]) -> None:
        """Wrap counter-clockwise convex ``vertices`` (use :meth:`from_points` for raw points)."""
        if isinstance(vertices, list) and vertices and isinstance(vertices[0], tuple):
            verts = [(float(x), float(y)) for x, y in vertices]
        else:
            arr = np.asarray(vertices, dtype=float).reshape(-1, 2)
            verts = [(x, y) for x, y in arr.tolist()]
        if not verts:
            raise ValueError("a polygon needs at least one vertex")
        # Merge (nearly) coincident neighbours: a zero-length edge has no normal.
        merged = [verts[0]]
        for v in verts[1:]:
            if math.hypot(v[0] - merged[-1][0], v[1] - merged[-1][1]) > _EDGE_EPS_M:
                merged.append(v)
        while (
            len(merged) > 1
            and math.hypot(merged[0][0] - merged[-1][0], merged[0][1] - merged[-1][1])
            <= _EDGE_EPS_M
        ):
            merged.pop()
        self._v = merged
        self._centroid: Array | None = None
        self._arrays: tuple[Array, Array] | None = None
        self._vertices: Array | None = None
        planes: list[tuple[float, float, float]] = []
        n = len(merged)
        if n >= 3:
            for i in range(n):
                ax, ay = merged[i]
                bx, by = merged[(i + 1) % n]
                ex, ey = bx - ax, by - ay
                length = math.hypot(ex, ey)
                nx, ny = ey / length, -ex / length
                planes.append((nx, ny, nx * ax + ny * ay))
        self._nb = planes

    @classmethod
    def from_points(cls, points: ArrayLike | list[Point]) -> ConvexPolygon:
        """Convex hull of arbitrary 2-D points."""
        if isinstance(points, list) and points and isinstance(points[0], tuple):
            if len(points) <= _SMALL_HULL_POINTS:
                if not all(math.isfinite(x) and math.isfinite(y) for x, y in points):
                    raise ValueError("hull points must be finite")
                return cls(_monotone_chain(points))
            points = np.array(points)
        return cls(convex_hull_xy(points))

    # ---------------------------------------------------------------- views
    def _planes_numpy(self) -> tuple[Array, Array]:
        if self._arrays is None:
            nb = np.array(self._nb, dtype=float).reshape(-1, 3)
            self._arrays = (nb[:, :2].copy(), nb[:, 2].copy())
        return self._arrays

    @property
    def vertices(self) -> Array:
        """(N, 2) counter-clockwise vertices (a read-only view, built once)."""
        if self._vertices is None:
            self._vertices = np.array(self._v, dtype=float).reshape(-1, 2)
            self._vertices.flags.writeable = False
        return self._vertices

    @property
    def normals(self) -> Array:
        """(N, 2) unit outward edge normals (``v_i → v_{i+1}``); empty when degenerate."""
        return self._planes_numpy()[0].copy()

    @property
    def offsets(self) -> Array:
        """(N,) ``b_i = n_i · v_i``; empty when degenerate."""
        return self._planes_numpy()[1].copy()

    def worst_plane(self, point: ArrayLike) -> float:
        """``max_i (n_i·x − b_i)``: ≤ 0 inside; a cheap inside test (inf when degenerate)."""
        if not self._nb:
            return math.inf
        return self._worst_plane(float(point[0]), float(point[1]))  # type: ignore[index]

    @property
    def vertex_list(self) -> list[Point]:
        """Vertices as a list of ``(x, y)`` (no copy of the floats)."""
        return list(self._v)

    @property
    def half_planes(self) -> list[tuple[float, float, float]]:
        """``(n_x, n_y, b)`` per edge."""
        return list(self._nb)

    @property
    def is_degenerate(self) -> bool:
        """True when the hull has no area (a segment or a point)."""
        return not self._nb

    @property
    def area_m2(self) -> float:
        """Area by the shoelace formula (0 when degenerate)."""
        if self.is_degenerate:
            return 0.0
        v, n = self._v, len(self._v)
        return 0.5 * sum(
            v[i][0] * v[(i + 1) % n][1] - v[(i + 1) % n][0] * v[i][1] for i in range(n)
        )

    @property
    def centroid(self) -> Array:
        """Area centroid (vertex mean when degenerate)."""
        if self._centroid is None:
            v, n = self._v, len(self._v)
            if self.is_degenerate:
                self._centroid = np.array([sum(p[0] for p in v) / n, sum(p[1] for p in v) / n])
            else:
                cx = cy = a6 = 0.0
                for i in range(n):
                    (x0, y0), (x1, y1) = v[i], v[(i + 1) % n]
                    cross = x0 * y1 - x1 * y0
                    a6 += cross
                    cx += (x0 + x1) * cross
                    cy += (y0 + y1) * cross
                a6 *= 3.0
                self._centroid = np.array([cx / a6, cy / a6])
        return self._centroid.copy()

    # -------------------------------------------------------------- queries
    def _worst_plane(self, x: float, y: float) -> float:
        worst = -math.inf
        for nx, ny, b in self._nb:
            d = nx * x + ny * y - b
            if d > worst:
                worst = d
        return worst

    def _nearest_on_boundary(self, x: float, y: float) -> tuple[float, float, float]:
        """(distance², px, py) of the boundary point nearest to (x, y)."""
        v, n = self._v, len(self._v)
        if n == 1:
            return (x - v[0][0]) ** 2 + (y - v[0][1]) ** 2, v[0][0], v[0][1]
        best = (math.inf, v[0][0], v[0][1])
        edges = n if n >= 3 else 1
        for i in range(edges):
            ax, ay = v[i]
            bx, by = v[(i + 1) % n]
            ex, ey = bx - ax, by - ay
            denom = ex * ex + ey * ey
            t = 0.0 if denom <= 0.0 else ((x - ax) * ex + (y - ay) * ey) / denom
            t = 0.0 if t < 0.0 else 1.0 if t > 1.0 else t
            px, py = ax + t * ex, ay + t * ey
            d2 = (x - px) ** 2 + (y - py) ** 2
            if d2 < best[0]:
                best = (d2, px, py)
        return best

    def signed_distance(self, point: ArrayLike) -> float:
        """Distance to the boundary, negative inside, positive outside (m).

        Inside a convex polygon the nearest boundary point lies on the nearest
        edge line, so the distance is ``min_i (b_i − n_i·x)``; outside it is the
        distance to the nearest edge segment.
        """
        x, y = float(point[0]), float(point[1])  # type: ignore[index]
        if self._nb:
            worst = self._worst_plane(x, y)
            if worst <= 0.0:
                return worst
        return math.sqrt(self._nearest_on_boundary(x, y)[0])

    def contains(self, point: ArrayLike, margin_m: float = 0.0) -> bool:
        """True if ``point`` is at least ``margin_m`` inside (on the boundary counts for 0)."""
        x, y = float(point[0]), float(point[1])  # type: ignore[index]
        if not self._nb:
            return margin_m <= 0.0 and self._nearest_on_boundary(x, y)[0] <= 0.0
        return self._worst_plane(x, y) <= -margin_m

    def nearest_point(self, point: ArrayLike) -> Array:
        """The point of the polygon (boundary or interior) closest to ``point``."""
        x, y = float(point[0]), float(point[1])  # type: ignore[index]
        if self._nb and self._worst_plane(x, y) <= 0.0:
            return np.array([x, y])
        _, px, py = self._nearest_on_boundary(x, y)
        return np.array([px, py])

    def ray_interval(self, origin: ArrayLike, direction: ArrayLike) -> tuple[float, float]:
        """Interval ``[t_lo, t_hi]`` of ``t`` with ``origin + t·direction`` inside.

        Cyrus-Beck clipping: each half-plane ``n·(o + t d) ≤ b`` bounds ``t``
        above by ``(b − n·o)/(n·d)`` where ``n·d > 0`` and below where
        ``n·d < 0``. The bounds may be infinite; ``t_lo > t_hi`` means the line
        misses the polygon. A degenerate polygon gives an empty interval
        unless the direction is zero and the origin lies on it.
        """
        ox, oy = float(origin[0]), float(origin[1])  # type: ignore[index]
        dx, dy = float(direction[0]), float(direction[1])  # type: ignore[index]
        if not self._nb:
            if dx == 0.0 and dy == 0.0 and self._nearest_on_boundary(ox, oy)[0] <= 0.0:
                return -math.inf, math.inf
            return math.inf, -math.inf
        return clip_line(self._nb, ox, oy, dx, dy)


def clip_line(
    planes: list[tuple[float, float, float]], ox: float, oy: float, dx: float, dy: float
) -> tuple[float, float]:
    """``[t_lo, t_hi]`` of ``o + t d`` inside all half-planes ``(n_x, n_y, b)`` (empty: lo > hi).

    Within rounding, a point on an edge and a direction along it give a
    ratio of two noise terms; so a point closer than ``_ON_EDGE_M`` outside
    counts as on the edge, and a direction within ``_PARALLEL_REL`` of the
    edge as parallel to it.
    """
    t_lo, t_hi = -math.inf, math.inf
    parallel_eps = _PARALLEL_REL * (abs(dx) + abs(dy))
    for nx, ny, b in planes:
        rate = nx * dx + ny * dy
        slack = b - nx * ox - ny * oy
        if -_ON_EDGE_M < slack < 0.0:
            slack = 0.0
        if rate > parallel_eps:
            t = slack / rate
            if t < t_hi:
                t_hi = t
        elif rate < -parallel_eps:
            t = slack / rate
            if t > t_lo:
                t_lo = t
        elif slack < 0.0:  # parallel to an edge it is already outside of
            return math.inf, -math.inf
    return t_lo, t_hi


def predicted_support_region(corner_sets: list | tuple) -> ConvexPolygon:
    """PSR: convex hull of the floor-projected corners of every foot (world XY).

    ``corner_sets`` holds one ``(N, 2)`` array or list of ``(x, y)`` per foot.
    """
    if all(isinstance(c, list) for c in corner_sets):
        return ConvexPolygon.from_points([p for c in corner_sets for p in c])
    return ConvexPolygon.from_points(
        np.concatenate([np.asarray(c, dtype=float) for c in corner_sets], axis=0)
    )
