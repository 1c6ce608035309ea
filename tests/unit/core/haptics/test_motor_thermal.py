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
