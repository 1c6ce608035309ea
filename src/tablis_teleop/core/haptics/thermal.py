"""Motor winding temperature and torque derating (thesis 4.6, Fig 4.21 and 4.23).

Two-node thermal network per motor (winding w, housing/stator h, ambient a)::

    C_w dT_w/dt = P − (T_w − T_h)/R_wh − (T_w − T_a)/R_wa
    C_h dT_h/dt = (T_w − T_h)/R_wh − (T_h − T_a)/R_ha
    P = I² R_25 (1 + α (T_w − 25 °C))          (copper losses only)

``R_wa`` is the direct path from the winding to the air through the vent
holes TABLIS' motors were given (thesis 4.6.1: housing and outer rotor
drilled, winding exposed); forced air (a fan on hip roll, hip pitch and
knee) lowers both ``R_wa`` and ``R_ha``. The current is estimated from the
commanded joint torque, ``I = |τ| / (N · k_t)``.

Where each parameter of :data:`EC90_FLAT_260W` comes from:

* ``torque_constant_nmpa`` 0.237: thesis Tab 4.6 continuous torque 0.964 N m
  over the 4.06 A maximum continuous current of thesis 4.6.2;
* ``alpha_per_k`` 0.00393: copper;
* ``resistance_25c_ohm`` 1.2: fitted with the resistances below (the thesis
  gives no datasheet values); it agrees with the maxon rating that 4.06 A is
  the largest continuous current: in still air the winding then settles at
  ≈ 114 °C, just under the 120 °C enamel limit;
* ``winding_capacity_jpk`` 45: ≈ 0.12 kg of copper × 385 J/(kg K) (assumed);
* ``housing_capacity_jpk`` 390: the rest of the 0.98 kg motor (Tab 4.5),
  steel/aluminium at ≈ 450 J/(kg K);
* the four thermal resistances (2.0, 10, 3.0 K/W still air; 1.0, 0.5 K/W
  with the fan on the two paths to air): a grid fit to the thesis'
  measurements — 5 A without the fan reaches the 80 °C test cut-off after
  ≈ 3 min (Fig 4.21; model 167 s), 5 A with the fan stays below 60 °C after
  10 min (Fig 4.21; model 48 °C), 6 A with the fan plateaus near 60 °C
  (Fig 4.23, 47.5 kg on one foot; model 60 °C) — with the winding-housing
  resistance in the catalogue range of this motor size (≈ 1-2 K/W). The
  fan's large effect (winding to air 10 → 1 K/W) is the exposed winding
  of thesis 4.6.1.

:data:`EC90_FLAT_90W` (hip yaw / roll, ankles, waist) has no thesis
measurement; it is scaled from the 260 W motor by mass (0.60 kg, Tab 4.5)
with the same torque constant (same 48 V winding class; assumed).

Derating (:func:`derating`): full peak torque up to ``derate_start_c``,
linearly down to the continuous torque at ``cutoff_c`` (80 °C, the thesis'
test cut-off), then to zero at ``winding_limit_c`` (120 °C, enamel limit).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tablis_teleop.core.config import param, require

Vec = NDArray[np.float64]


@dataclass(frozen=True)
class MotorThermalParams:
    """Thermal and electrical parameters of one motor type (see module docstring)."""

    torque_constant_nmpa: float = param(0.237, "motor torque per ampere (N m/A)", lo=1e-4)
    resistance_25c_ohm: float = param(1.2, "winding resistance at 25 °C (ohm)", lo=1e-4)
    alpha_per_k: float = param(0.00393, "resistance temperature coefficient (1/K)", lo=0.0)
    winding_capacity_jpk: float = param(45.0, "winding heat capacity (J/K)", lo=1e-3)
    housing_capacity_jpk: float = param(390.0, "housing/stator heat capacity (J/K)", lo=1e-3)
    winding_housing_kpw: float = param(2.0, "winding to housing (K/W)", lo=1e-3)
    winding_air_kpw: float = param(
        10.0, "winding to air through the vents, still air (K/W)", lo=1e-3
    )
    housing_air_kpw: float = param(3.0, "housing to air, still air (K/W)", lo=1e-3)
    winding_air_forced_kpw: float = param(1.0, "winding to air with the fan (K/W)", lo=1e-3)
    housing_air_forced_kpw: float = param(0.5, "housing to air with the fan (K/W)", lo=1e-3)


EC90_FLAT_260W = MotorThermalParams()
EC90_FLAT_90W = MotorThermalParams(
    torque_constant_nmpa=0.237,
    resistance_25c_ohm=1.2 * (0.98 / 0.60),
    winding_capacity_jpk=45.0 * 0.60 / 0.98,
    housing_capacity_jpk=390.0 * 0.60 / 0.98,
    winding_housing_kpw=2.0 * 0.98 / 0.60,
    winding_air_kpw=10.0 * 0.98 / 0.60,
    housing_air_kpw=3.0 * 0.98 / 0.60,
    winding_air_forced_kpw=1.0 * 0.98 / 0.60,
    housing_air_forced_kpw=0.5 * 0.98 / 0.60,
)
#: Motor types with a thermal model, by the motor keys of the TABLIS description.
MOTOR_THERMAL = {"ec90_flat_260w": EC90_FLAT_260W, "ec90_flat_90w": EC90_FLAT_90W}


@dataclass(frozen=True)
class ThermalConfig:
    """Ambient, derating temperatures."""

    enabled: bool = param(True, "track winding temperatures and derate the torque limits")
    ambient_c: float = param(25.0, "ambient air temperature (°C)", lo=-40.0, hi=60.0)
    derate_start_c: float = param(
        70.0, "full peak torque below this winding temperature (°C)", lo=0.0, hi=200.0
    )
    cutoff_c: float = param(
        80.0,
        "continuous torque only at this temperature (°C; thesis test cut-off)",
        lo=0.0,
        hi=200.0,
    )
    winding_limit_c: float = param(
        120.0, "zero torque at this temperature (°C; enamel limit)", lo=0.0, hi=250.0
    )

    def __post_init__(self) -> None:
        require(
            self.derate_start_c < self.cutoff_c < self.winding_limit_c,
            "ThermalConfig",
            "cutoff_c",
            self.cutoff_c,
            "need derate_start_c < cutoff_c < winding_limit_c",
        )


def derating(winding_c: Vec, peak_nm: Vec, continuous_nm: Vec, config: ThermalConfig) -> Vec:
    """Torque limit (N m) per joint at winding temperatures ``winding_c``."""
    t = np.asarray(winding_c, dtype=np.float64)
    to_cutoff = np.clip(
        (t - config.derate_start_c) / (config.cutoff_c - config.derate_start_c), 0.0, 1.0
    )
    to_limit = np.clip((t - config.cutoff_c) / (config.winding_limit_c - config.cutoff_c), 0.0, 1.0)
    limit = peak_nm + (np.minimum(continuous_nm, peak_nm) - peak_nm) * to_cutoff
    return limit * (1.0 - to_limit)


class MotorThermalModel:
    """Winding and housing temperatures of a set of motors (vectorised).

    Args:
        params: one :class:`MotorThermalParams` per motor.
        forced_air: per motor, whether its fan runs.
        config: ambient and derating temperatures.

    """

    def __init__(
        self,
        params: tuple[MotorThermalParams, ...],
        forced_air: tuple[bool, ...],
        config: ThermalConfig = ThermalConfig(),
    ) -> None:
        if len(params) != len(forced_air):
            raise ValueError(f"{len(params)} motors but {len(forced_air)} forced_air flags")
        self.config = config
        self.forced_air = np.asarray(forced_air, dtype=bool)

        def col(name: str) -> Vec:
            return np.array([getattr(p, name) for p in params], dtype=np.float64)

        self.kt = col("torque_constant_nmpa")
        self.r25 = col("resistance_25c_ohm")
        self.alpha = col("alpha_per_k")
        self.c_w = col("winding_capacity_jpk")
        self.c_h = col("housing_capacity_jpk")
        self.r_wh = col("winding_housing_kpw")
        self.r_wa = np.where(self.forced_air, col("winding_air_forced_kpw"), col("winding_air_kpw"))
        self.r_ha = np.where(self.forced_air, col("housing_air_forced_kpw"), col("housing_air_kpw"))
        self.reset()

    def reset(self) -> None:
        """All motors at ambient temperature."""
        n = len(self.kt)
        self.winding_c = np.full(n, self.config.ambient_c)
        self.housing_c = np.full(n, self.config.ambient_c)
        self.current_a = np.zeros(n)

    def set_forced_air(
        self,
        forced_air: tuple[bool, ...],
        params: tuple[MotorThermalParams, ...],
    ) -> None:
        """Switch fans on or off (resistances to air change, temperatures are kept)."""
        self.forced_air = np.asarray(forced_air, dtype=bool)
        forced_w = np.array([p.winding_air_forced_kpw for p in params])
        still_w = np.array([p.winding_air_kpw for p in params])
        forced_h = np.array([p.housing_air_forced_kpw for p in params])
        still_h = np.array([p.housing_air_kpw for p in params])
        self.r_wa = np.where(self.forced_air, forced_w, still_w)
        self.r_ha = np.where(self.forced_air, forced_h, still_h)

    def step(self, current_a: Vec, dt_s: float) -> Vec:
        """Advance by ``dt_s`` with motor currents ``current_a``; return winding °C.

        Exact for the linear part over one step would need a matrix
        exponential; explicit Euler is accurate here because the shortest
        time constant (winding, tens of seconds) is far above the 1 ms step.
        """
        self.current_a = np.abs(np.asarray(current_a, dtype=np.float64))
        ambient = self.config.ambient_c
        t_w, t_h = self.winding_c, self.housing_c
        power_w = self.current_a**2 * self.r25 * (1.0 + self.alpha * (t_w - 25.0))
        q_wh = (t_w - t_h) / self.r_wh
        dt_w = (power_w - q_wh - (t_w - ambient) / self.r_wa) / self.c_w
        dt_h = (q_wh - (t_h - ambient) / self.r_ha) / self.c_h
        self.winding_c = t_w + dt_s * dt_w
        self.housing_c = t_h + dt_s * dt_h
        return self.winding_c

    def current_from_torque(self, tau_joint_nm: Vec, gear_ratio: Vec) -> Vec:
        """Motor current (A) for joint torques through gear ratios ``N``: |τ| / (N k_t)."""
        return np.abs(tau_joint_nm) / (np.asarray(gear_ratio) * self.kt)
