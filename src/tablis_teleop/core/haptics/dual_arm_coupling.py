r"""Master side of the task-oriented dual-arm mode (thesis 6.4): a virtual grip coupling.

While the slave carries an object with both hands, the master's two grips
are tied by a spring-damper to the relative pose ``L_T_R`` frozen at grasp
(the same pose the slave IK keeps, :mod:`tablis_teleop.core.kinematics.dual_arm`).
With ``p_LR, R_LR`` its translation and rotation, the right grip's desired pose is::

    p_R* = p_L + R_L p_LR,            R_R* = R_L R_LR

and the coupling pushes the right grip toward it and the left grip away by
the same amount (action and reaction: no net force on the operator, so the
pair still moves freely together)::

    e   = p_R* − p_R,                 ė   = v_L + ω_L × (R_L p_LR) − v_R
    e_r = R_R log3(R_Rᵀ R_R*),        ė_r = ω_L − ω_R
    f_R = clip(K e + D ė, f_max),     τ_R = clip(K_r e_r + D_r ė_r, τ_max)
    f_L = −f_R,                       τ_L = −τ_R

All vectors in master-frame axes; twists are (linear m/s, angular rad/s) as
in :class:`~tablis_teleop.core.haptics.model.LimbKinematics`. The torques
act at each grip's own origin, so the pair is equal and opposite in force
and in torque (their moment arm makes a small net couple ``(p_R − p_L) × f_R``,
which vanishes as the error does).

Default gains (not in the thesis; chosen like the foot lock of thesis 5.5
item 8, soft enough that the operator can still feel and break it):
``K = 1500 N/m``, ``D = 60 N s/m``, ``f_max = 60 N``, ``K_r = 30 N m/rad``,
``D_r = 1.5 N m s/rad``, ``τ_max = 5 N m``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from tablis_teleop.core.config import param, require
from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.haptics.terms import clip_norm

Vec = NDArray[np.float64]


@dataclass(frozen=True)
class DualArmCouplingConfig:
    """Spring-damper gains and caps of the grip coupling (see module docstring)."""

    stiffness_npm: float = param(1500.0, "N/m", lo=0.0, hi=1e5)
    damping_nspm: float = param(60.0, "N s/m", lo=0.0, hi=1e4)
    max_force_n: float = param(60.0, "largest coupling force (N)", lo=0.0, hi=500.0)
    rotational_stiffness_nmprad: float = param(30.0, "N m/rad", lo=0.0, hi=1e4)
    rotational_damping_nmsprad: float = param(1.5, "N m s/rad", lo=0.0, hi=1e3)
    max_torque_nm: float = param(5.0, "largest coupling torque (N m)", lo=0.0, hi=100.0)

    def __post_init__(self) -> None:
        for key, value in vars(self).items():
            require(math.isfinite(value) and value >= 0.0, type(self).__name__, key, value,
                    "must be finite and >= 0")  # fmt: skip


def _checked(name: str, value: object, shape: tuple[int, ...]) -> Vec:
    array = np.asarray(value, dtype=float)
    if array.shape != shape or not np.all(np.isfinite(array)):
        raise InputRejected(name, array.tolist(), f"non-finite or not {shape}")
    return array


def dual_arm_coupling_wrenches(
    left_position_m: Vec,
    left_rotation: Vec,
    left_twist: Vec,
    right_position_m: Vec,
    right_rotation: Vec,
    right_twist: Vec,
    right_in_left: Vec,
    config: DualArmCouplingConfig,
) -> tuple[Vec, Vec]:
    """The coupling wrenches ``(left, right)``, each (6,) = (force N, torque N m).

    Args:
        left_position_m: left grip origin (3,), master axes.
        left_rotation: left grip rotation (3, 3), grip → master.
        left_twist: (6,) linear and angular left grip velocity, master axes.
        right_position_m: right grip origin (3,).
        right_rotation: right grip rotation (3, 3).
        right_twist: (6,) right grip velocity.
        right_in_left: (4, 4) frozen right-grip pose in the left grip's frame (``L_T_R``).
        config: gains and caps.

    Raises:
        InputRejected: any non-finite or wrongly shaped input.

    """
    p_l = _checked("left_position_m", left_position_m, (3,))
    p_r = _checked("right_position_m", right_position_m, (3,))
    r_l = _checked("left_rotation", left_rotation, (3, 3))
    r_r = _checked("right_rotation", right_rotation, (3, 3))
    t_l = _checked("left_twist", left_twist, (6,))
    t_r = _checked("right_twist", right_twist, (6,))
    rel = _checked("right_in_left", right_in_left, (4, 4))
    c = config
    arm_m = r_l @ rel[:3, 3]
    error_m = p_l + arm_m - p_r
    rate_mps = t_l[:3] + np.cross(t_l[3:], arm_m) - t_r[:3]
    force = clip_norm(c.stiffness_npm * error_m + c.damping_nspm * rate_mps, c.max_force_n)
    error_rad = r_r @ pin.log3(r_r.T @ (r_l @ rel[:3, :3]))
    rate_radps = t_l[3:] - t_r[3:]
    torque = clip_norm(
        c.rotational_stiffness_nmprad * error_rad + c.rotational_damping_nmsprad * rate_radps,
        c.max_torque_nm,
    )
    right = np.concatenate([force, torque])
    return -right, right


__all__ = ["DualArmCouplingConfig", "dual_arm_coupling_wrenches"]
