r"""Foot wrench distribution and damping control (the ankle/foot compliance of the stabilizer).

**Distribution.** A desired ZMP ``p_d`` (world) is split between the support
feet: the load ratio of the left foot is the position of ``p_d`` projected
on the segment between the two sole origins ``r → l``,

    α = clip(((p_d − r) · (l − r)) / |l − r|², 0, 1),    F_l = α F,  F_r = (1 − α) F,

and the part of ``p_d`` that the split cannot carry (off the segment) is
carried by both feet's centres of pressure, each clamped into its sole.
The desired ankle moment about a sole origin for a centre of pressure
``c = (c_x, c_y)`` in sole axes is ``τ_d = (c_y F_z, −c_x F_z)``.

**Damping control** (Kajita et al. 2010, the scheme behind hrpsys'
Stabilizer): a foot's reference rotation yields to the moment error and
relaxes back with a time constant, per sole axis::

    Δθ̇ = (τ_measured − τ_desired) / D − Δθ / T

so a foot pressing too much on one edge tilts its reference to unload it;
on a rigid floor this only changes the ankle torque, on uneven ground the
sole follows the floor. The same law on the difference of the two feet's
normal forces moves the soles up and down in opposite directions
(``Δz_l − Δz_r``), which also rights a robot rolling over one foot's edge:
the unloaded foot is pushed back down. Offsets are clamped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

Vec = NDArray[np.float64]


def inset_polygon(vertices: ArrayLike, margin_m: float) -> Vec:
    """Convex polygon (counter-clockwise vertices) with every edge moved ``margin_m`` inward.

    A margin larger than the polygon allows collapses it onto its centroid.
    """
    v = np.asarray(vertices, dtype=float).reshape(-1, 2)
    if margin_m <= 0.0 or len(v) < 3:
        return v.copy()
    edges = np.roll(v, -1, axis=0) - v
    lengths = np.linalg.norm(edges, axis=1)
    keep = lengths > 1e-12
    v, edges, lengths = v[keep], edges[keep], lengths[keep]
    inward = np.column_stack([-edges[:, 1], edges[:, 0]]) / lengths[:, None]
    points = v + margin_m * inward  # a point on each moved edge line
    out = np.empty_like(v)
    n = len(v)
    for i in range(n):
        # Intersection of moved edge i-1 and moved edge i: that is the new vertex i.
        p0, d0 = points[i - 1], edges[i - 1]
        p1, d1 = points[i], edges[i]
        denominator = d0[0] * d1[1] - d0[1] * d1[0]
        if abs(denominator) < 1e-15:
            out[i] = p1
            continue
        s = ((p1[0] - p0[0]) * d1[1] - (p1[1] - p0[1]) * d1[0]) / denominator
        out[i] = p0 + s * d0
    centroid = v.mean(axis=0)
    # An edge that turned around means the margin exceeds the inradius: nothing is left.
    new_edges = out[np.arange(1, n + 1) % n] - out
    if np.any((new_edges * edges).sum(axis=1) <= 0.0):
        return centroid[None, :].copy()
    return out


def clamp_to_polygon(point_xy: Vec, vertices: Vec) -> Vec:
    """The point of a convex polygon (ccw; a point or segment allowed) nearest ``point_xy``."""
    p = np.asarray(point_xy, dtype=float)[:2]
    v = np.asarray(vertices, dtype=float).reshape(-1, 2)
    n = len(v)
    if n == 1:
        return v[0].copy()
    edges = v[np.arange(1, n + 1) % n] - v
    rel = p - v
    cross = edges[:, 0] * rel[:, 1] - edges[:, 1] * rel[:, 0]
    if n >= 3 and cross.min() >= 0.0:
        return p.copy()
    length2 = np.maximum((edges * edges).sum(axis=1), 1e-24)
    t = np.minimum(np.maximum((rel * edges).sum(axis=1) / length2, 0.0), 1.0)
    nearest = v + t[:, None] * edges
    gap = nearest - p
    return nearest[int(np.argmin((gap * gap).sum(axis=1)))].copy()


@dataclass(frozen=True, eq=False)
class FootWrenchTarget:
    """Desired load of one foot: normal force (N) and centre of pressure (world xy, m)."""

    normal_force_n: float
    cop_world_m: Vec


def distribute_zmp(
    zmp_desired_xy: Vec,
    total_force_n: float,
    left_origin_xy: Vec | None,
    right_origin_xy: Vec | None,
    left_polygon_world: Vec | None,
    right_polygon_world: Vec | None,
) -> tuple[FootWrenchTarget | None, FootWrenchTarget | None, float]:
    """Split a desired ZMP between the support feet (see module docstring).

    A foot with ``None`` origin is not in support. Returns
    ``(left, right, alpha_left)``; a non-supporting foot gets ``None``.
    """
    p = np.asarray(zmp_desired_xy, dtype=float)[:2]
    if left_origin_xy is None and right_origin_xy is None:
        return None, None, 0.5
    if right_origin_xy is None:
        assert left_polygon_world is not None
        cop = clamp_to_polygon(p, left_polygon_world)
        return FootWrenchTarget(total_force_n, cop), None, 1.0
    if left_origin_xy is None:
        assert right_polygon_world is not None
        cop = clamp_to_polygon(p, right_polygon_world)
        return None, FootWrenchTarget(total_force_n, cop), 0.0
    assert left_polygon_world is not None and right_polygon_world is not None
    left, right = np.asarray(left_origin_xy)[:2], np.asarray(right_origin_xy)[:2]
    axis = left - right
    length2 = float(axis @ axis)
    alpha = 0.5 if length2 < 1e-12 else min(1.0, max(0.0, float((p - right) @ axis) / length2))
    residual = p - (right + alpha * axis)
    cop_left = clamp_to_polygon(left + residual, left_polygon_world)
    cop_right = clamp_to_polygon(right + residual, right_polygon_world)
    return (
        FootWrenchTarget(alpha * total_force_n, cop_left),
        FootWrenchTarget((1.0 - alpha) * total_force_n, cop_right),
        alpha,
    )


def desired_ankle_moment(cop_local_xy: Vec, normal_force_n: float) -> Vec:
    """Moment (N m) about the sole origin, sole x and y axes, of ``F_z`` at a local CoP."""
    c = np.asarray(cop_local_xy, dtype=float)
    return np.array([c[1] * normal_force_n, -c[0] * normal_force_n])


def damping_step(
    offset: Vec | float,
    error: Vec | float,
    damping: float,
    time_constant_s: float,
    limit: float,
    dt: float,
) -> Vec:
    """One explicit step of ``Δ̇ = error / D − Δ / T``, clamped to ``±limit``.

    The relaxation term is integrated exactly (``Δ ← Δ e^{−dt/T}``) so that a
    time constant shorter than ``dt`` cannot overshoot.
    """
    decay = 1.0 if math.isinf(time_constant_s) else math.exp(-dt / time_constant_s)
    out = np.asarray(offset, dtype=float) * decay + np.asarray(error, dtype=float) * (dt / damping)
    # np.minimum/maximum: np.clip's argument handling costs more than the arithmetic here.
    return np.minimum(np.maximum(out, -limit), limit)
