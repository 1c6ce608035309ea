"""The torque and force terms of thesis Eq 5.1, one pure function each.

    τ_total = clip(τ_gcomp + τ_jlimit + τ_refpos
                   + Σ_limbs Jᵀ (f_slave + f_react + f_avoid + f_horizon + f_friction + f_wlimit))

Every term is a simple PD law clipped to its own maximum (thesis 5.5: "each
force or torque is cut at its upper bound before the sum, and the sum at the
torque the joint can deliver"). Joint terms are (n,) torques in N m; the
Cartesian terms are (3,) forces in N or (3,) torques in N m in master-frame
axes, applied by the device at the end-effector frame origin (so a positive
floor force pushes the operator's foot up). Vector terms are clipped by
norm, which keeps their direction.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

Vec = NDArray[np.float64]

_EPS = 1e-12


def clip_norm(vector: Vec, max_norm: float) -> Vec:
    """``vector`` scaled down to norm ``max_norm`` if longer (direction kept)."""
    norm = math.sqrt(float(vector @ vector))
    if norm <= max_norm:
        return vector
    return vector * (max_norm / norm)


def clip_torque(tau_nm: Vec, limit_nm: Vec) -> Vec:
    """Per-joint clip to ``±limit_nm``; a non-finite entry becomes 0 (never passed on)."""
    finite = np.isfinite(tau_nm)
    if not finite.all():
        tau_nm = np.where(finite, tau_nm, 0.0)
    return np.minimum(np.maximum(tau_nm, -limit_nm), limit_nm)


# --- joint-space terms ----------------------------------------------------------
def gravity_compensation_torque(gravity_nm: Vec, ratio: float, limit_nm: Vec) -> Vec:
    """τ_gcomp = ratio · g(q), clipped per joint.

    ``gravity_nm`` is the static gravity torque (RNEA with v = a = 0, thesis
    5.5 item 1); a ratio below 1 leaves the operator a little of the device's
    weight so an idle limb settles instead of floating.
    """
    return np.minimum(np.maximum(ratio * gravity_nm, -limit_nm), limit_nm)


def joint_limit_torque(
    q_rad: Vec,
    v_radps: Vec,
    lower_rad: Vec,
    upper_rad: Vec,
    margin_rad: float,
    stiffness_nmprad: Vec,
    damping_nmsprad: Vec,
    max_nm: Vec,
) -> Vec:
    """τ_jlimit: a PD spring that grows inside ``margin_rad`` of either limit.

    The spring pushes away from the limit with ``stiffness · penetration``;
    damping acts only against motion further into the margin, so leaving the
    limit is not slowed. Zero outside the margins.
    """
    into_lower = (lower_rad + margin_rad) - q_rad
    into_upper = q_rad - (upper_rad - margin_rad)
    tau = np.where(
        into_lower > 0.0,
        stiffness_nmprad * into_lower - damping_nmsprad * np.minimum(v_radps, 0.0),
        0.0,
    )
    tau = tau + np.where(
        into_upper > 0.0,
        -stiffness_nmprad * into_upper - damping_nmsprad * np.maximum(v_radps, 0.0),
        0.0,
    )
    return np.minimum(np.maximum(tau, -max_nm), max_nm)


def reference_pose_torque(
    q_rad: Vec, v_radps: Vec, q_ref_rad: Vec, kp_nmprad: Vec, kd_nmsprad: Vec, max_nm: Vec
) -> Vec:
    """τ_refpos = clip(Kp (q_ref − q) − Kd v): a weak pull back to the home posture."""
    tau = kp_nmprad * (q_ref_rad - q_rad) - kd_nmsprad * v_radps
    return np.minimum(np.maximum(tau, -max_nm), max_nm)


# --- Cartesian terms ------------------------------------------------------------
def floor_reaction_force(
    height_above_floor_m: float,
    vz_mps: float,
    stiffness_npm: float,
    damping_nspm: float,
    max_force_n: float,
) -> float:
    """f_react (z, N): unilateral PD floor, ``K·depth − D·vz`` while below the floor, ≥ 0.

    The floor only pushes (a pulling floor would hold a lifting foot down);
    the damping term may lower the push of a foot leaving the floor but never
    turns it into a pull.
    """
    if height_above_floor_m >= 0.0:
        return 0.0
    force = stiffness_npm * (-height_above_floor_m) - damping_nspm * vz_mps
    return float(min(max(force, 0.0), max_force_n))


def foot_avoidance_forces(
    left_m: Vec, right_m: Vec, min_distance_m: float, stiffness_npm: float, max_force_n: float
) -> tuple[Vec, Vec]:
    """f_avoid for (left, right) foot: horizontal repulsion when closer than ``min_distance_m``.

    Equal and opposite, along the horizontal line between the soles (left
    pushed towards +y if the soles coincide in the plane).
    """
    delta = left_m[:2] - right_m[:2]
    distance = float(np.hypot(delta[0], delta[1]))
    if distance >= min_distance_m:
        return np.zeros(3), np.zeros(3)
    direction = delta / distance if distance > _EPS else np.array([0.0, 1.0])
    magnitude = min(stiffness_npm * (min_distance_m - distance), max_force_n)
    force = np.array([direction[0], direction[1], 0.0]) * magnitude
    return force, -force


def foot_horizontal_torque(
    rotation: Vec,
    angular_velocity_radps: Vec,
    stiffness_nmprad: float,
    damping_nmsprad: float,
    max_torque_nm: float,
) -> Vec:
    """f_horizon (torque, N m): PD that turns the sole's z axis back to vertical.

    The error is the rotation taking the sole normal onto the master z axis
    (axis-angle, yaw-free); damping acts on the roll/pitch rate only, so the
    operator turns the foot about the vertical freely.
    """
    nx, ny, nz = float(rotation[0, 2]), float(rotation[1, 2]), float(rotation[2, 2])
    # normal × e_z = (ny, −nx, 0): the axis turning the normal up, |·| = sin(tilt)
    sin_angle = math.hypot(nx, ny)
    gain = math.atan2(sin_angle, nz) / sin_angle if sin_angle > _EPS else 0.0
    torque = np.array(
        [
            stiffness_nmprad * gain * ny - damping_nmsprad * angular_velocity_radps[0],
            -stiffness_nmprad * gain * nx - damping_nmsprad * angular_velocity_radps[1],
            0.0,
        ]
    )
    return clip_norm(torque, max_torque_nm)


def foot_lock_forces(
    left_m: Vec,
    right_m: Vec,
    left_mps: Vec,
    right_mps: Vec,
    offset_m: Vec,
    stiffness_npm: float,
    damping_nspm: float,
    max_force_n: float,
) -> tuple[Vec, Vec]:
    """f_friction for (left, right): hold the horizontal offset left − right at ``offset_m``.

    Thesis 5.5 item 8: not a friction model but a relative-position lock
    while both feet are on the floor. The two forces are equal and opposite
    (action and reaction), so the pair exerts no net force on the operator
    and the feet still slide together over the virtual floor.
    """
    error = (left_m[:2] - right_m[:2]) - offset_m
    rate = left_mps[:2] - right_mps[:2]
    force_xy = clip_norm(-stiffness_npm * error - damping_nspm * rate, max_force_n)
    force = np.array([force_xy[0], force_xy[1], 0.0])
    return force, -force


def workspace_wall_force(
    position_m: Vec,
    velocity_mps: Vec,
    lower_m: Vec,
    upper_m: Vec,
    stiffness_npm: float,
    damping_nspm: float,
    max_force_n: float,
) -> Vec:
    """f_wlimit: PD push back into the box ``[lower_m, upper_m]`` per axis, 0 inside.

    Damping acts only on the outward velocity of an axis that is outside.
    """
    # Signed distance outside the box per axis (> 0 above, < 0 below, 0 inside).
    outside = position_m - np.minimum(np.maximum(position_m, lower_m), upper_m)
    if not outside.any():
        return np.zeros(3)
    outward = outside * velocity_mps > 0.0
    force = -stiffness_npm * outside - damping_nspm * velocity_mps * outward
    return clip_norm(force, max_force_n)
