import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from tablis_teleop.core.balance.lipm import (
    ccm,
    dcm,
    extended_dcm,
    landing_delay_s,
    lipm_omega,
    zmp_from_com,
)

coord = st.floats(-1.0, 1.0)
speed = st.floats(-2.0, 2.0)
height = st.floats(0.3, 1.5)


def test_omega_is_sqrt_g_over_h():
    assert lipm_omega(0.9, 9.81) == pytest.approx(math.sqrt(9.81 / 0.9))


@pytest.mark.parametrize("h", [0.0, -0.5, math.nan, math.inf])
def test_omega_rejects_bad_height(h):
    with pytest.raises(ValueError, match="com_height_m"):
        lipm_omega(h)


@settings(max_examples=50, deadline=None)
@given(p=st.tuples(coord, coord), v=st.tuples(speed, speed), h=height, td=st.floats(0.0, 2.0))
def test_dcm_ccm_identities(p, v, h, td):
    omega = lipm_omega(h)
    d, c = dcm(p, v, omega), ccm(p, v, omega)
    np.testing.assert_allclose((d + c) / 2.0, p, atol=1e-12)  # COM is their midpoint (Eq 3.4)
    np.testing.assert_allclose((d - c) * omega / 2.0, v, atol=1e-12)
    np.testing.assert_allclose(extended_dcm(p, v, omega, 0.0), d, atol=1e-15)
    np.testing.assert_allclose(extended_dcm(p, v, omega, td) - d, np.asarray(v) * td, atol=1e-12)


def test_ccm_converges_and_dcm_diverges_under_a_constant_zmp():
    """Eq 3.5: with x_Z constant, CCM − x_Z ∝ e^{−ωt} and DCM − x_Z ∝ e^{ωt}."""
    h, zmp, x0, v0 = 0.85, 0.03, 0.01, 0.2
    omega = lipm_omega(h)
    sol = solve_ivp(
        lambda t, s: [s[1], omega**2 * (s[0] - zmp)],
        (0.0, 1.0),
        [x0, v0],
        dense_output=True,
        rtol=1e-11,
        atol=1e-12,
    )
    for t in (0.25, 0.5, 1.0):
        x, v = sol.sol(t)
        assert ccm(x, v, omega) - zmp == pytest.approx(
            (ccm(x0, v0, omega) - zmp) * math.exp(-omega * t), abs=1e-8
        )
        assert dcm(x, v, omega) - zmp == pytest.approx(
            (dcm(x0, v0, omega) - zmp) * math.exp(omega * t), rel=1e-7
        )


def test_landing_delay():
    assert landing_delay_s(0.2, 0.4) == pytest.approx(0.5)
    assert landing_delay_s(-0.01, 0.4) == 0.0
    with pytest.raises(ValueError):
        landing_delay_s(0.1, 0.0)


def test_zmp_from_com_inverts_the_lipm():
    omega = lipm_omega(0.9)
    p, zmp = np.array([0.05, -0.02]), np.array([0.01, 0.03])
    acceleration = omega**2 * (p - zmp)  # Eq 3.1
    np.testing.assert_allclose(zmp_from_com(p, acceleration, omega), zmp, atol=1e-15)
    np.testing.assert_allclose(zmp_from_com(p, np.zeros(2), omega), p)
