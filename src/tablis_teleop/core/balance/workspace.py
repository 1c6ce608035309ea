"""Workspace limits of the operator targets and the operator's foot contact intent [impl].

Defaults (public implementation of the thesis): swing foot within 0.25 m of the
support foot, feet at least 0.16 m apart laterally, swing height ≤ 0.5 m plus a
0.01 m offset, COM height −0.15…+0.03 m of the initial one, and rotation limits
(deg) COM roll/pitch ±30; feet roll/pitch ±30, yaw R −20…5 / L −5…20 (relative
to the COM heading); hands ±30 and head pitch −10…20, yaw ±40 (relative to the
waist). Ours: hands and head within a reach of the COM (:func:`limit_reach`),
so no target the limbs cannot reach is passed to the IK. Operator foot
contact intent: lifted when its sole force drops below 20 N, landed when it
rises above 50 N.

Rotations are split into a *yaw* about the world z axis and a *tilt* (swing-twist
decomposition): ``q = q_z(ψ) ⊗ q_tilt`` with ``q_tilt`` a rotation about a
horizontal axis of the yawed frame, written as the rotation vector
``(tilt_x, tilt_y)`` (≈ roll, pitch for small angles). Unlike Euler angles,
the tilt bounds the angle between the sole and the floor exactly, and the yaw
of a tilted foot is the heading it lands with. Rotation helpers are plain-float
functions because they run a dozen times per 2 ms cycle (numpy's per-call
overhead is larger than the arithmetic).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Quat = tuple[float, float, float, float]  # (x, y, z, w)

IDENTITY_QUAT: Quat = (0.0, 0.0, 0.0, 1.0)


def wrap_angle(angle_rad: float) -> float:
    """Wrap to (−π, π]."""
    wrapped = math.remainder(angle_rad, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


def quat_multiply(a: Quat, b: Quat) -> Quat:
    """Hamilton product ``a ⊗ b`` (apply ``b`` first, then ``a``)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + bw * ax + ay * bz - az * by,
        aw * by + bw * ay + az * bx - ax * bz,
        aw * bz + bw * az + ax * by - ay * bx,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def quat_conjugate(q: Quat) -> Quat:
    """Inverse of a unit quaternion."""
    return (-q[0], -q[1], -q[2], q[3])


def quat_normalized(q: Quat) -> Quat:
    """Unit quaternion along ``q``.

    Raises:
        ValueError: for a zero or non-finite quaternion.

    """
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if not (math.isfinite(n) and n > 0.0):
        raise ValueError(f"cannot normalise quaternion {q}")
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def quat_from_yaw(yaw_rad: float) -> Quat:
    """Rotation by ``yaw_rad`` about the world z axis."""
    return (0.0, 0.0, math.sin(0.5 * yaw_rad), math.cos(0.5 * yaw_rad))


def yaw_tilt_from_quat(q: Quat) -> tuple[float, float, float]:
    """Split ``q = q_z(ψ) ⊗ q_tilt`` into ``(ψ, tilt_x, tilt_y)`` (rad).

    With ``q_tilt = (u_x sin θ/2, u_y sin θ/2, 0, cos θ/2)`` the product gives
    ``q = (c s_x − s s_y, c s_y + s s_x, C s, c C)`` where ``c, s = cos, sin ψ/2``
    and ``C = cos θ/2``; so ``ψ = 2 atan2(z, w)``, ``C = hypot(z, w)`` and
    ``(s_x, s_y)`` is ``(x, y)`` rotated back by ``ψ/2``. The tilt vector is
    ``θ u``. A 180° tilt (``z = w = 0``) has no defined yaw; 0 is used.
    """
    x, y, z, w = q
    big_c = math.hypot(z, w)
    if big_c < 1e-12:
        c, s = 1.0, 0.0
    else:
        c, s = w / big_c, z / big_c
    yaw = wrap_angle(2.0 * math.atan2(s, c))
    sx, sy = c * x + s * y, -s * x + c * y
    sin_half = math.hypot(sx, sy)
    if sin_half < 1e-15:
        return yaw, 0.0, 0.0
    theta = 2.0 * math.atan2(sin_half, big_c)
    return yaw, theta * sx / sin_half, theta * sy / sin_half


def quat_from_yaw_tilt(yaw_rad: float, tilt_x_rad: float, tilt_y_rad: float) -> Quat:
    """Inverse of :func:`yaw_tilt_from_quat`: ``q_z(ψ) ⊗ exp(tilt)``."""
    theta = math.hypot(tilt_x_rad, tilt_y_rad)
    if theta < 1e-15:
        sx = sy = 0.0
        big_c = 1.0
    else:
        k = math.sin(0.5 * theta) / theta
        sx, sy = k * tilt_x_rad, k * tilt_y_rad
        big_c = math.cos(0.5 * theta)
    c, s = math.cos(0.5 * yaw_rad), math.sin(0.5 * yaw_rad)
    return (c * sx - s * sy, c * sy + s * sx, big_c * s, c * big_c)


@dataclass(frozen=True)
class RotationLimits:
    """Bounds (rad) on yaw and tilt of a rotation relative to a reference frame.

    ``math.inf`` bounds leave an axis free.
    """

    yaw_min_rad: float = -math.inf
    yaw_max_rad: float = math.inf
    tilt_x_min_rad: float = -math.inf
    tilt_x_max_rad: float = math.inf
    tilt_y_min_rad: float = -math.inf
    tilt_y_max_rad: float = math.inf

    @staticmethod
    def from_degrees(
        yaw: tuple[float, float] | None = None,
        tilt_x: tuple[float, float] | None = None,
        tilt_y: tuple[float, float] | None = None,
    ) -> RotationLimits:
        """Build from (min, max) pairs in degrees; None leaves that axis free."""

        def rad(pair: tuple[float, float] | None) -> tuple[float, float]:
            return (
                (-math.inf, math.inf)
                if pair is None
                else (math.radians(pair[0]), math.radians(pair[1]))
            )

        (y0, y1), (x0, x1), (p0, p1) = rad(yaw), rad(tilt_x), rad(tilt_y)
        return RotationLimits(y0, y1, x0, x1, p0, p1)


def _clip(value: float, lo: float, hi: float) -> float:
    return lo if value < lo else hi if value > hi else value


def limit_rotation(
    q: Quat, limits: RotationLimits, reference: Quat = IDENTITY_QUAT
) -> tuple[Quat, bool]:
    """Clamp the yaw and tilt of ``q`` expressed in ``reference``; return ``(q, clamped)``.

    ``q_rel = reference⁻¹ ⊗ q`` is split into yaw and tilt, each component is
    clipped, and ``reference ⊗ q_rel'`` is returned.
    """
    q_rel = quat_multiply(quat_conjugate(reference), q)
    yaw, tx, ty = yaw_tilt_from_quat(q_rel)
    yaw_c = _clip(yaw, limits.yaw_min_rad, limits.yaw_max_rad)
    tx_c = _clip(tx, limits.tilt_x_min_rad, limits.tilt_x_max_rad)
    ty_c = _clip(ty, limits.tilt_y_min_rad, limits.tilt_y_max_rad)
    if yaw_c == yaw and tx_c == tx and ty_c == ty:
        return q, False
    return quat_multiply(reference, quat_from_yaw_tilt(yaw_c, tx_c, ty_c)), True


def limit_yaw_tilt(
    q: Quat, limits: RotationLimits, heading_rad: float = 0.0
) -> tuple[float, float, float, bool]:
    """:func:`limit_rotation` relative to a pure heading, returning the split form.

    Returns ``(yaw, tilt_x, tilt_y, clamped)`` with the absolute yaw; the yaw
    limits apply to ``yaw − heading_rad``, the tilt limits to the tilt (a
    heading does not change the tilt: ``q_z(−h) ⊗ q_z(ψ) ⊗ q_tilt``).
    """
    yaw, tx, ty = yaw_tilt_from_quat(q)
    rel = wrap_angle(yaw - heading_rad)
    rel_c = _clip(rel, limits.yaw_min_rad, limits.yaw_max_rad)
    tx_c = _clip(tx, limits.tilt_x_min_rad, limits.tilt_x_max_rad)
    ty_c = _clip(ty, limits.tilt_y_min_rad, limits.tilt_y_max_rad)
    if rel_c == rel and tx_c == tx and ty_c == ty:
        return yaw, tx, ty, False
    return wrap_angle(heading_rad + rel_c), tx_c, ty_c, True


def limit_step_reach(
    swing_xy: tuple[float, float],
    support_xy: tuple[float, float],
    support_yaw_rad: float,
    swing_is_left: bool,
    reach_max_m: float,
    separation_min_m: float,
) -> tuple[tuple[float, float], bool, bool]:
    """Keep a swing foot within reach of the support foot and on its own side.

    In the support foot's frame ``d = R(−ψ)(p_swing − p_support)``: first
    ``|d| ≤ reach_max_m``, then the lateral offset must be at least
    ``separation_min_m`` toward the swing foot's side (+y for a left swing
    foot); a foot that would cross is pushed back, and ``d_x`` shrinks so that
    the reach still holds (requires ``separation_min_m < reach_max_m``).

    Returns:
        ``((x, y), reach_clamped, crossing_clamped)`` in world XY.

    """
    c, s = math.cos(support_yaw_rad), math.sin(support_yaw_rad)
    ex, ey = swing_xy[0] - support_xy[0], swing_xy[1] - support_xy[1]
    dx, dy = c * ex + s * ey, -s * ex + c * ey
    reach_clamped = crossing_clamped = False
    dist = math.hypot(dx, dy)
    if dist > reach_max_m:
        k = reach_max_m / dist
        dx, dy = dx * k, dy * k
        reach_clamped = True
    side = 1.0 if swing_is_left else -1.0
    if side * dy < separation_min_m:
        dy = side * separation_min_m
        crossing_clamped = True
        x_room = math.sqrt(max(0.0, reach_max_m * reach_max_m - dy * dy))
        dx = _clip(dx, -x_room, x_room)
    return (
        (support_xy[0] + c * dx - s * dy, support_xy[1] + s * dx + c * dy),
        reach_clamped,
        crossing_clamped,
    )


def clamp_com_height(
    com_z_m: float, initial_com_z_m: float, min_offset_m: float, max_offset_m: float
) -> tuple[float, bool]:
    """COM height clipped to ``[initial + min_offset, initial + max_offset]``; ``(z, clamped)``."""
    z = _clip(com_z_m, initial_com_z_m + min_offset_m, initial_com_z_m + max_offset_m)
    return z, z != com_z_m


def limit_reach(
    point_m: tuple[float, float, float],
    center_m: tuple[float, float, float],
    reach_max_m: float,
) -> tuple[tuple[float, float, float], bool]:
    """``point_m`` pulled onto the sphere of ``reach_max_m`` around ``center_m`` if beyond it.

    A hand or head target farther from the COM than the robot's limbs reach is
    moved along the same direction to the reach; returns ``(point, clamped)``.
    """
    dx, dy, dz = (point_m[0] - center_m[0], point_m[1] - center_m[1], point_m[2] - center_m[2])
    distance = math.sqrt(dx * dx + dy * dy + dz * dz)
    if distance <= reach_max_m:
        return point_m, False
    k = reach_max_m / distance
    return (center_m[0] + k * dx, center_m[1] + k * dy, center_m[2] + k * dz), True


class ContactIntentFilter:
    """Operator foot contact intent from the sole force, with hysteresis.

    Landed → lifted when ``F < lift_below_n``; lifted → landed when
    ``F > land_above_n`` (20 N / 50 N [impl]); in between the intent is kept,
    so force noise around one threshold does not toggle it.
    """

    def __init__(self, lift_below_n: float = 20.0, land_above_n: float = 50.0) -> None:
        """Create the filter (starts landed)."""
        if not lift_below_n < land_above_n:
            raise ValueError(
                f"need lift_below_n < land_above_n, got {lift_below_n}, {land_above_n}"
            )
        self._lift_below_n = lift_below_n
        self._land_above_n = land_above_n
        self._lifted = False

    @property
    def lifted(self) -> bool:
        """Current intent: True when the operator's foot is lifted."""
        return self._lifted

    def reset(self, lifted: bool = False) -> None:
        """Set the intent (default landed)."""
        self._lifted = lifted

    def step(self, force_n: float, dt_s: float = 0.0) -> bool:
        """Update with the operator's vertical sole force (N); returns the intent.

        ``dt_s`` is unused (the hysteresis is on force only); it keeps the
        ``step(x, dt)`` form of the other filters.
        """
        if self._lifted and force_n > self._land_above_n:
            self._lifted = False
        elif not self._lifted and force_n < self._lift_below_n:
            self._lifted = True
        return self._lifted
