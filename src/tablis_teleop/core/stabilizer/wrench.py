r"""Wrench arithmetic of the force/torque sensors: point forces → wrench, wrenches → ZMP.

A 6-axis sensor at origin ``o`` (rotation ``R`` sensor → world) reports the
wrench the environment exerts on the limb::

    F = Σ_k f_k,        τ_o = Σ_k (p_k − o) × f_k          (world axes)
    F_local = Rᵀ F,     τ_local = Rᵀ τ_o                     (sensor axes)

The measured ZMP on the floor plane ``z = z0`` is the point about which the
horizontal moment of all foot wrenches vanishes. With ``τ_O = Σ_i (o_i × F_i + τ_i)``
the total moment about the world origin and ``F = Σ_i F_i``::

    p_x = (z0 F_x − τ_O,y) / F_z,      p_y = (z0 F_y + τ_O,x) / F_z

It is defined while the feet carry load (``F_z`` above a threshold). ``z0``
is the load-weighted height of the loaded soles, i.e. the floor under them.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

Vec = NDArray[np.float64]


def _cross_rows(a: Vec, b: Vec) -> Vec:
    """Row-wise cross product of (K, 3) arrays (``np.cross``'s axis handling costs ~20 µs)."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def wrench_from_point_forces(
    points_m: ArrayLike, forces_n: ArrayLike, origin_m: ArrayLike
) -> tuple[Vec, Vec]:
    """Total force (N) and moment about ``origin_m`` (N m) of point forces, same axes as inputs.

    Args:
        points_m: (K, 3) application points.
        forces_n: (K, 3) forces.
        origin_m: (3,) moment reference point.

    """
    p = np.asarray(points_m, dtype=float).reshape(-1, 3)
    f = np.asarray(forces_n, dtype=float).reshape(-1, 3)
    if len(p) == 0:
        return np.zeros(3), np.zeros(3)
    arm = p - np.asarray(origin_m, dtype=float).reshape(1, 3)
    return f.sum(axis=0), _cross_rows(arm, f).sum(axis=0)


def zmp_from_wrenches(
    origins_m: ArrayLike,
    forces_n: ArrayLike,
    torques_nm: ArrayLike,
    min_normal_force_n: float = 20.0,
) -> tuple[Vec, bool]:
    """ZMP (m, world) of foot wrenches given in world axes at their sensor origins.

    Args:
        origins_m: (N, 3) sensor origins (sole frames) in world.
        forces_n: (N, 3) forces on each foot, world axes.
        torques_nm: (N, 3) moments about each origin, world axes.
        min_normal_force_n: below this total ``F_z`` the ZMP is undefined.

    Returns:
        ``(zmp, valid)``; ``zmp`` is ``[p_x, p_y, z0]``, or zeros when not ``valid``.

    """
    o = np.asarray(origins_m, dtype=float).reshape(-1, 3)
    f = np.asarray(forces_n, dtype=float).reshape(-1, 3)
    tau = np.asarray(torques_nm, dtype=float).reshape(-1, 3)
    loaded = f[:, 2] > 0.0
    fz_total = float(f[loaded, 2].sum())
    if fz_total < min_normal_force_n or not np.isfinite(fz_total):
        return np.zeros(3), False
    z0 = float(f[loaded, 2] @ o[loaded, 2]) / fz_total
    force = f.sum(axis=0)
    moment = (_cross_rows(o, f) + tau).sum(axis=0)
    px = (z0 * force[0] - moment[1]) / force[2]
    py = (z0 * force[1] + moment[0]) / force[2]
    return np.array([px, py, z0]), True


def cop_local(force_local_n: ArrayLike, torque_local_nm: ArrayLike) -> Vec:
    """Centre of pressure (m) of one sole wrench in its own frame (sole surface z = 0).

    ``x = −τ_y / F_z``, ``y = τ_x / F_z``; the caller checks ``F_z > 0``.
    """
    f = np.asarray(force_local_n, dtype=float)
    t = np.asarray(torque_local_nm, dtype=float)
    return np.array([-t[1] / f[2], t[0] / f[2]])
