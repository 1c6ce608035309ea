"""Motor thermal model against thesis Fig 4.21 / 4.23, and torque derating."""

import numpy as np
import pytest

from tablis_teleop.core.haptics.thermal import (
    EC90_FLAT_260W,
    MotorThermalModel,
    ThermalConfig,
    derating,
)


def _run(amps, seconds, forced_air, dt=0.5):
    model = MotorThermalModel((EC90_FLAT_260W,), (forced_air,))
    temps = [model.step(np.array([amps]), dt)[0] for _ in range(round(seconds / dt))]
    return np.array(temps), dt


def test_fig_4_21_knee_motor_at_5_a():
    no_fan, dt = _run(5.0, 300.0, forced_air=False)
    t_80 = np.argmax(no_fan >= 80.0) * dt
    assert 150.0 <= t_80 <= 210.0  # "about 3 min" to the 80 degC cut-off without the fan
    fan, _ = _run(5.0, 600.0, forced_air=True)
    assert fan[-1] < 60.0  # still under 60 degC after 10 min with forced air
    assert fan[-1] > 35.0  # ... but clearly heated


def test_fig_4_23_six_amps_with_the_fan_plateaus_near_60_c():
    fan, _ = _run(6.0, 3000.0, forced_air=True)
    assert fan[-1] == pytest.approx(60.0, abs=5.0)
    assert fan[-1] - fan[-200] < 0.5  # a plateau


def test_rated_current_in_still_air_stays_under_the_winding_limit():
    temps, _ = _run(4.06, 8000.0, forced_air=False)
    assert 100.0 < temps[-1] < 120.0


def test_current_from_torque_uses_gear_ratio_and_torque_constant():
    model = MotorThermalModel((EC90_FLAT_260W,), (True,))
    current = model.current_from_torque(np.array([65.1]), np.array([67.5]))
    assert current[0] == pytest.approx(0.964 / 0.237, rel=2e-3)  # continuous torque -> 4.06 A


def test_derating_keeps_peak_then_continuous_then_zero():
    config = ThermalConfig(derate_start_c=70.0, cutoff_c=80.0, winding_limit_c=120.0)
    peak, cont = np.array([130.0]), np.array([65.0])
    limits = [
        derating(np.array([t]), peak, cont, config)[0] for t in (25, 70, 75, 80, 100, 120, 150)
    ]
    assert limits == pytest.approx([130.0, 130.0, 97.5, 65.0, 32.5, 0.0, 0.0])


# --- held out: not a point the parameters were fitted to -----------------------------------
# The expected values come from the network's equations (module docstring of thermal.py) with
# the motor's parameters, solved in closed form here, not from the model's own time stepping.
AMBIENT_C = ThermalConfig().ambient_c


def _network(amps: float, forced_air: bool) -> tuple[np.ndarray, np.ndarray, float]:
    """The network as x' = A x + b, x = (T_w, T_h) - T_a, at a constant current; G to the air.

    The copper loss I^2 R_25 (1 + alpha (T_w - 25)) is affine in T_w: its T_w part joins A.
    """
    p = EC90_FLAT_260W
    r_wa = p.winding_air_forced_kpw if forced_air else p.winding_air_kpw
    r_ha = p.housing_air_forced_kpw if forced_air else p.housing_air_kpw
    i2r = amps**2 * p.resistance_25c_ohm
    a = np.array(
        [
            [
                (i2r * p.alpha_per_k - 1.0 / p.winding_housing_kpw - 1.0 / r_wa)
                / p.winding_capacity_jpk,
                1.0 / (p.winding_housing_kpw * p.winding_capacity_jpk),
            ],
            [
                1.0 / (p.winding_housing_kpw * p.housing_capacity_jpk),
                -(1.0 / p.winding_housing_kpw + 1.0 / r_ha) / p.housing_capacity_jpk,
            ],
        ]
    )
    b = np.array([i2r * (1.0 + p.alpha_per_k * (AMBIENT_C - 25.0)) / p.winding_capacity_jpk, 0.0])
    conductance = 1.0 / r_wa + 1.0 / (p.winding_housing_kpw + r_ha)
    return a, b, conductance


def _analytic_winding_c(amps: float, forced_air: bool, t_s: float) -> float:
    """Winding temperature after t_s from ambient: x(t) = x_ss + e^(A t) (x_0 - x_ss).

    e^(A t) by the eigenvectors of A (two real, negative eigenvalues: an RC network).
    """
    a, b, _ = _network(amps, forced_air)
    x_ss = -np.linalg.solve(a, b)
    rates, modes = np.linalg.eig(a)
    assert np.all(np.isreal(rates)) and np.all(rates < 0.0)
    x = x_ss + modes @ (np.exp(rates * t_s) * np.linalg.solve(modes, np.zeros(2) - x_ss))
    return AMBIENT_C + float(x[0])


def _steady_winding_c(amps: float, forced_air: bool) -> float:
    """Steady state: I^2 R_25 (1 + alpha (T_a - 25) + alpha dT) = G dT, G the paths to air."""
    _, _, g = _network(amps, forced_air)
    i2r = amps**2 * EC90_FLAT_260W.resistance_25c_ohm
    alpha = EC90_FLAT_260W.alpha_per_k
    return AMBIENT_C + i2r * (1.0 + alpha * (AMBIENT_C - 25.0)) / (g - i2r * alpha)


def test_held_out_3_a_in_still_air_follows_the_analytic_solution():
    temps, dt = _run(3.0, 3600.0, forced_air=False)
    for t_s in (60.0, 300.0, 900.0, 3600.0):
        expected = _analytic_winding_c(3.0, False, t_s)
        assert temps[round(t_s / dt) - 1] == pytest.approx(expected, abs=0.1), t_s
    # Still rising after an hour (the housing's time constant is ~20 min) toward the steady
    # state: 3^2 x 1.2 = 10.8 W over G - alpha x 10.8 W = 0.3 - 0.042 W/K: 41.9 K above 25 degC.
    assert _steady_winding_c(3.0, False) == pytest.approx(66.9, abs=0.1)
    assert temps[-1] < _steady_winding_c(3.0, False)


def test_held_out_duty_cycle_settles_where_its_rms_current_would():
    # Walking: 6 A while the foot carries the body, 0 A in swing, 1 s each, with the fan.
    model = MotorThermalModel((EC90_FLAT_260W,), (True,))
    dt, period = 0.5, 2.0
    temps = np.array(
        [
            model.step(np.array([6.0 if (k * dt) % period < 1.0 else 0.0]), dt)[0]
            for k in range(6000)
        ]
    )
    last_period = temps[-round(period / dt) :]
    # Fast against the winding's ~30 s time constant: the mean loss is what counts,
    # I_rms^2 = 6^2 / 2 (the alpha (T_w - 25) factor barely moves over one period).
    rms_steady_c = _steady_winding_c(6.0 / np.sqrt(2), True)
    assert float(last_period.mean()) == pytest.approx(rms_steady_c, abs=0.2)
    assert np.ptp(last_period) < 1.0  # small ripple
    assert last_period.max() < _steady_winding_c(6.0, True) - 15.0  # well below always-on


def test_reset_brings_every_motor_back_to_ambient_with_no_current():
    model = MotorThermalModel((EC90_FLAT_260W, EC90_FLAT_260W), (False, True))
    for _ in range(200):
        model.step(np.array([6.0, 3.0]), 0.5)
    assert model.winding_c.min() > ThermalConfig().ambient_c + 1.0
    model.reset()
    np.testing.assert_array_equal(model.winding_c, [ThermalConfig().ambient_c] * 2)
    np.testing.assert_array_equal(model.housing_c, [ThermalConfig().ambient_c] * 2)
    # The controller reports the last currents in its thermal state: none after a reset.
    np.testing.assert_array_equal(model.current_a, [0.0, 0.0])
