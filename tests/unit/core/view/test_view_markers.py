"""Live-view marker geometry: support polygon loop, force arrows, balance points."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from tablis_teleop.core.errors import InputRejected
from tablis_teleop.core.view.markers import balance_markers, force_arrow, polygon_loop_m

HULL = np.array([[-0.1, -0.2], [0.1, -0.2], [0.12, 0.0], [0.1, 0.2], [-0.1, 0.2]])


def _x_axis_of(quaternion_xyzw) -> np.ndarray:
    x, y, z, w = quaternion_xyzw
    return pin.Quaternion(w, x, y, z).toRotationMatrix()[:, 0]


def test_support_polygon_loop_is_the_hull_closed_at_floor_height():
    loop = polygon_loop_m(HULL, floor_z_m=0.07)
    np.testing.assert_array_equal(loop[:-1, :2], HULL)
    np.testing.assert_array_equal(loop[-1], loop[0])
    assert np.all(loop[:, 2] == 0.07)
    assert polygon_loop_m([]).shape == (0, 3)


@pytest.mark.parametrize(
    "force", [(0.0, 0.0, 885.6), (10.0, -3.0, 40.0), (-5.0, 0.0, 0.0), (1.0, 0.0, 0.0)]
)
def test_force_arrow_points_along_the_force_and_scales_its_length(force):
    arrow = force_arrow((0.1, 0.2, 0.0), force, scale_m_per_n=0.001)
    f = np.asarray(force)
    assert arrow.length_m == pytest.approx(np.linalg.norm(f) * 0.001)
    assert np.linalg.norm(arrow.quaternion_xyzw) == pytest.approx(1.0)
    np.testing.assert_allclose(_x_axis_of(arrow.quaternion_xyzw), f / np.linalg.norm(f), atol=1e-12)
    np.testing.assert_array_equal(arrow.origin_m, [0.1, 0.2, 0.0])


def test_zero_force_is_a_zero_length_arrow_and_nan_is_rejected():
    assert force_arrow((0, 0, 0), (0, 0, 0), 0.001).length_m == 0.0
    with pytest.raises(InputRejected):
        force_arrow((0, 0, 0), (0, np.nan, 1.0), 0.001)
    with pytest.raises(ValueError, match="scale"):
        force_arrow((0, 0, 0), (0, 0, 1.0), 0.0)


def test_balance_markers_put_the_lipm_points_on_the_floor():
    markers = balance_markers(
        com_m=(0.01, 0.02, 0.9),
        dcm_m=(0.03, 0.0, 0.9),
        extended_dcm_m=(0.05, 0.0, 0.4),
        ccm_m=(-0.01, 0.0, 0.9),
        zmp_ref_m=(0.0, 0.01, 0.0),
        zmp_measured_m=None,
        support_xy_m=HULL,
        floor_z_m=0.02,
    )
    assert markers.zmp_measured_m is None
    np.testing.assert_array_equal(markers.com_m, [0.01, 0.02, 0.9])
    np.testing.assert_array_equal(markers.com_ground_m, [0.01, 0.02, 0.02])
    for point in (markers.dcm_m, markers.extended_dcm_m, markers.ccm_m):
        assert point[2] == 0.02
    np.testing.assert_array_equal(markers.dcm_m[:2], [0.03, 0.0])
    np.testing.assert_array_equal(markers.support_loop_m[:-1, :2], HULL)
    with pytest.raises(InputRejected) as info:
        balance_markers((0, 0, np.inf), (0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0), None, HULL)
    assert info.value.field == "com"
