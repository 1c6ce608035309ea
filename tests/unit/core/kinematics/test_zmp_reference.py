"""COM/ZMP reference of the smoothed posture: backward difference, 5 Hz low-pass, LIPM ZMP."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from scipy import signal

from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.kinematics.robot_model import load_robot
from tablis_teleop.core.kinematics.zmp_reference import (
    STANDARD_GRAVITY_MPS2,
    ButterworthLowPass,
    LowPassConfig,
    ZmpReferenceConfig,
    ZmpReferenceGenerator,
)

DT = 0.002


def test_low_pass_matches_scipy_sosfilt() -> None:
    rng = np.random.default_rng(0)
    x = rng.normal(size=(400, 3))
    lowpass = ButterworthLowPass(LowPassConfig(cutoff_hz=5.0, order=2))
    lowpass.reset()
    ours = np.array([lowpass.step(sample, DT) for sample in x])
    sos = signal.butter(2, 5.0, fs=1.0 / DT, output="sos")
    np.testing.assert_allclose(ours, signal.sosfilt(sos, x, axis=0), atol=1e-12)


def test_low_pass_gain_is_one_at_dc_and_minus_3_db_at_the_cutoff() -> None:
    lowpass = ButterworthLowPass(LowPassConfig(cutoff_hz=5.0))
    lowpass.reset(2.0)
    assert lowpass.step(2.0, DT)[0] == pytest.approx(2.0)  # starts at steady state
    lowpass.reset()
    t = np.arange(5000) * DT
    y = np.array([lowpass.step(math.sin(2 * math.pi * 5.0 * ti), DT)[0] for ti in t])
    assert np.max(np.abs(y[2500:])) == pytest.approx(1.0 / math.sqrt(2.0), rel=0.01)


def test_low_pass_passes_through_above_nyquist() -> None:
    lowpass = ButterworthLowPass(LowPassConfig(cutoff_hz=5.0))
    lowpass.reset()
    assert lowpass.step(3.0, 0.2)[0] == 3.0  # 5 Hz ≥ Nyquist of a 5 Hz sample rate


def test_constant_com_acceleration_is_recovered_and_shifts_the_zmp() -> None:
    generator = ZmpReferenceGenerator(None)
    accel = np.array([0.5, -0.2, 0.0])
    start = np.array([0.0, 0.0, 0.9])
    for k in range(2000):
        t = k * DT
        out = generator.step_com(start + 0.5 * accel * t * t, DT, floor_height_m=0.1)
    np.testing.assert_allclose(out.com_acceleration_mps2, accel, atol=1e-6)
    np.testing.assert_allclose(
        out.com_velocity_mps[:2], accel[:2] * (1999 * DT - 0.5 * DT), atol=1e-9
    )
    assert out.com_height_m == pytest.approx(0.8)
    expected = out.com_position_m[:2] - (0.8 / STANDARD_GRAVITY_MPS2) * accel[:2]
    np.testing.assert_allclose(out.zmp_position_m[:2], expected, atol=1e-6)
    assert out.zmp_position_m[2] == 0.1


def test_standing_still_puts_the_zmp_under_the_com() -> None:
    generator = ZmpReferenceGenerator(None)
    com = np.array([0.02, -0.01, 0.88])
    for _ in range(5):
        out = generator.step_com(com, DT)
    np.testing.assert_allclose(out.zmp_position_m, [0.02, -0.01, 0.0])
    np.testing.assert_allclose(out.com_acceleration_mps2, 0.0)


def test_slow_sway_follows_the_lipm_amplitude() -> None:
    # x = A sin(ωt): LIPM ZMP amplitude A (1 + h ω² / g) at 0.5 Hz (5 Hz filter: ~1% effect).
    generator = ZmpReferenceGenerator(None)
    amplitude, omega, height = 0.05, 2 * math.pi * 0.5, 0.85
    zmp = []
    for k in range(4000):
        x = amplitude * math.sin(omega * k * DT)
        zmp.append(generator.step_com(np.array([x, 0.0, height]), DT).zmp_position_m[0])
    expected = amplitude * (1 + height * omega**2 / STANDARD_GRAVITY_MPS2)
    assert np.max(np.abs(zmp[2000:])) == pytest.approx(expected, rel=0.02)


def test_variable_period_uses_both_intervals() -> None:
    # Cut-off above Nyquist: the filter passes the raw two-frame difference through.
    generator = ZmpReferenceGenerator(None, ZmpReferenceConfig(acceleration_cutoff_hz=1e6))
    accel = 1.0
    times = np.cumsum([0.0, 0.002, 0.003, 0.002, 0.004])
    for i, t in enumerate(times):
        dt = DT if i == 0 else times[i] - times[i - 1]
        out = generator.step_com(np.array([0.5 * accel * t * t, 0.0, 0.9]), dt)
        if i >= 2:
            # The three-point backward difference is exact for a parabola on any grid.
            assert out.com_acceleration_mps2[0] == pytest.approx(accel)


def test_step_uses_the_pinocchio_com_of_the_posture() -> None:
    robot = load_robot("talos")
    generator = ZmpReferenceGenerator(robot)
    out = generator.step(robot.q_initial, DT)
    expected = pin.centerOfMass(robot.model, robot.model.createData(), robot.q_initial)
    np.testing.assert_allclose(out.com_position_m, expected, atol=1e-12)
    np.testing.assert_allclose(out.zmp_position_m[:2], expected[:2])


def test_reset_forgets_history_and_bad_input_is_rejected() -> None:
    generator = ZmpReferenceGenerator(None)
    generator.step_com(np.array([0.0, 0.0, 0.9]), DT)
    generator.step_com(np.array([0.1, 0.0, 0.9]), DT)
    generator.reset()
    out = generator.step_com(np.array([0.5, 0.0, 0.9]), DT)
    np.testing.assert_allclose(out.com_velocity_mps, 0.0)
    with pytest.raises(InputRejected):
        generator.step_com(np.array([math.nan, 0.0, 0.9]), DT)
    with pytest.raises(ValueError):
        generator.step_com(np.zeros(3), -1.0)
    with pytest.raises(ValueError, match="robot"):
        generator.step(np.zeros(7), DT)
