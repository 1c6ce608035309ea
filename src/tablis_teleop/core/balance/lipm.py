"""Linear inverted pendulum (LIPM) quantities of the bipedal dynamics assist (thesis 3.2.1, 3.2.3).

The COM-ZMP model holds the COM height ``h`` constant (the operator may change it
quasi-statically) and, per horizontal axis (thesis Eq 3.1)::

    p̈_G = ω² (p_G − p_ZMP),        ω = sqrt(g / h)

Its diagonal form (Eq 3.3-3.5) splits the state into a convergent and a
divergent component::

    p_CCM = p_G − ṗ_G / ω      (Eq 3.6, converges to the ZMP)
    p_DCM = p_G + ṗ_G / ω      (Eq 3.7, diverges; the instantaneous capture point)

The swing foot needs ``T_d = h_f / V_f_max`` (Eq 3.8) to land, so the braking
bound uses the DCM extended by the distance the COM keeps travelling meanwhile
(Eq 3.9)::

    p̂_DCM = p_G + ṗ_G (1/ω + T_d)

All functions broadcast over numpy arrays (any trailing axis of positions and
velocities) and accept plain floats.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

STANDARD_GRAVITY_MPS2 = 9.80665


def lipm_omega(com_height_m: float, gravity_mps2: float = STANDARD_GRAVITY_MPS2) -> float:
    """Natural frequency ``ω = sqrt(g / h)`` (rad/s) of the LIPM.

    Raises:
        ValueError: if the height or gravity is not finite and positive.

    """
    if not (math.isfinite(com_height_m) and com_height_m > 0.0):
        raise ValueError(f"com_height_m must be finite and > 0, got {com_height_m!r}")
    if not (math.isfinite(gravity_mps2) and gravity_mps2 > 0.0):
        raise ValueError(f"gravity_mps2 must be finite and > 0, got {gravity_mps2!r}")
    return math.sqrt(gravity_mps2 / com_height_m)


def dcm(com_m: ArrayLike, com_velocity_mps: ArrayLike, omega_radps: float) -> NDArray[np.float64]:
    """Divergent component of motion ``p_G + ṗ_G / ω`` (Eq 3.7), in m."""
    return np.asarray(com_m, dtype=float) + np.asarray(com_velocity_mps, dtype=float) / omega_radps


def ccm(com_m: ArrayLike, com_velocity_mps: ArrayLike, omega_radps: float) -> NDArray[np.float64]:
    """Convergent component of motion ``p_G − ṗ_G / ω`` (Eq 3.6), in m."""
    return np.asarray(com_m, dtype=float) - np.asarray(com_velocity_mps, dtype=float) / omega_radps


def landing_delay_s(swing_height_m: float, max_landing_speed_mps: float) -> float:
    """Swing-foot landing delay ``T_d = h_f / V_f_max`` (Eq 3.8), in s.

    A negative height (a foot commanded at or below its floor) gives 0.

    Raises:
        ValueError: if ``max_landing_speed_mps`` is not finite and positive.

    """
    if not (math.isfinite(max_landing_speed_mps) and max_landing_speed_mps > 0.0):
        raise ValueError(f"max_landing_speed_mps must be > 0, got {max_landing_speed_mps!r}")
    return max(0.0, swing_height_m) / max_landing_speed_mps


def extended_dcm(
    com_m: ArrayLike, com_velocity_mps: ArrayLike, omega_radps: float, landing_delay: float
) -> NDArray[np.float64]:
    """Extended DCM ``p_G + ṗ_G (1/ω + T_d)`` (Eq 3.9), in m.

    This is the DCM shifted by the distance ``ṗ_G T_d`` the COM travels at its
    current velocity until the swing foot is down; with ``T_d = 0`` it equals
    :func:`dcm`.
    """
    reach_s = 1.0 / omega_radps + landing_delay
    return np.asarray(com_m, dtype=float) + np.asarray(com_velocity_mps, dtype=float) * reach_s


def zmp_from_com(
    com_m: ArrayLike, com_acceleration_mps2: ArrayLike, omega_radps: float
) -> NDArray[np.float64]:
    """ZMP of a COM motion under the LIPM: ``p_ZMP = p_G − p̈_G / ω²`` (Eq 3.1 solved for p_ZMP)."""
    return np.asarray(com_m, dtype=float) - np.asarray(com_acceleration_mps2, dtype=float) / (
        omega_radps * omega_radps
    )
