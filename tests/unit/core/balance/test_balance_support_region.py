import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from matplotlib.path import Path
from scipy.spatial import ConvexHull

from tablis_teleop.core.balance.support_region import (
    ConvexPolygon,
    SoleRect,
    convex_hull_xy,
    foot_safe_rect,
    place_corners,
    place_corners_xy,
    predicted_support_region,
)

JAXON = SoleRect(-0.10, 0.13, -0.08, 0.06)
point = st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))
points = st.lists(point, min_size=3, max_size=30)


def segment_distance(p, a, b):
    ab, ap = b - a, p - a
    t = np.clip(np.dot(ap, ab) / np.dot(ab, ab), 0.0, 1.0)
    return float(np.linalg.norm(ap - t * ab))


def random_polygon(pts) -> ConvexPolygon:
    arr = np.array(pts)
    try:
        hull = ConvexHull(arr)
    except Exception:  # flat input
        assume(False)
    assume(hull.volume > 1e-4)
    return ConvexPolygon(arr[hull.vertices])


@settings(max_examples=60, deadline=None)
@given(pts=points)
def test_hull_matches_scipy(pts):
    arr = np.array(pts)
    try:
        reference = ConvexHull(arr)
    except Exception:  # flat input: scipy refuses, covered by the degenerate test
        assume(False)
    assume(reference.volume > 1e-9)
    ours = ConvexPolygon(convex_hull_xy(arr))
    theirs = ConvexPolygon(arr[reference.vertices])
    # Same polygon: same area (> 0: counter-clockwise), each one's vertices on the other's
    # boundary (a vertex collinear to rounding may be kept by one and dropped by the other).
    assert ours.area_m2 == pytest.approx(reference.volume, rel=1e-9)
    for a, b in ((ours, theirs), (theirs, ours)):
        for vertex in a.vertices:
            assert abs(b.signed_distance(vertex)) < 1e-9
    for p in arr:
        assert ours.signed_distance(p) <= 1e-12


def test_degenerate_hulls_answer_without_nan():
    same = ConvexPolygon.from_points([(0.1, 0.2)] * 5)
    line = ConvexPolygon.from_points([(0.0, 0.0), (0.1, 0.1), (0.2, 0.2), (0.05, 0.05)])
    assert same.vertices.shape == (1, 2) and line.vertices.shape == (2, 2)
    for polygon in (same, line):
        assert polygon.is_degenerate and polygon.area_m2 == 0.0
        for q in [(0.3, -0.1), (0.1, 0.2), (0.1, 0.1)]:
            d = polygon.signed_distance(q)
            assert math.isfinite(d) and d >= 0.0
            assert not polygon.contains(q, margin_m=0.001)
            assert np.all(np.isfinite(polygon.nearest_point(q)))
        lo, hi = polygon.ray_interval((0.0, 0.0), (1.0, 0.0))
        assert lo > hi  # nothing is strictly inside
        assert np.all(np.isfinite(polygon.centroid))
    assert line.signed_distance((0.1, 0.1)) == pytest.approx(0.0, abs=1e-15)
    assert line.signed_distance((0.1, 0.0)) == pytest.approx(0.1 / math.sqrt(2.0))


@settings(max_examples=60, deadline=None)
@given(pts=points, q=point)
def test_signed_distance_and_nearest_point(pts, q):
    polygon = random_polygon(pts)
    verts = polygon.vertices
    boundary = min(
        segment_distance(np.array(q), verts[i], verts[(i + 1) % len(verts)])
        for i in range(len(verts))
    )
    d = polygon.signed_distance(q)
    assert abs(abs(d) - boundary) < 1e-12
    inside = Path(verts).contains_point(q)
    if boundary > 1e-9:
        assert (d < 0.0) == inside
        assert polygon.contains(q) == inside
    nearest = polygon.nearest_point(q)
    assert polygon.signed_distance(nearest) <= 1e-12
    assert np.linalg.norm(nearest - np.array(q)) == pytest.approx(max(d, 0.0), abs=1e-12)


@settings(max_examples=40, deadline=None)
@given(pts=points, o=point, d=point)
def test_ray_interval_matches_sampling(pts, o, d):
    polygon = random_polygon(pts)
    assume(math.hypot(*d) > 1e-3)
    lo, hi = polygon.ray_interval(o, d)
    for t in np.linspace(-3.0, 3.0, 121):
        p = (o[0] + t * d[0], o[1] + t * d[1])
        depth = polygon.signed_distance(p)
        if lo + 1e-9 < t < hi - 1e-9:
            assert depth <= 1e-9
        elif t < lo - 1e-9 or t > hi + 1e-9:
            assert depth >= -1e-9


def test_foot_safe_rect_insets_and_mirror():
    right = foot_safe_rect(JAXON, False, 0.02, 0.01, 0.02, 0.01)
    left = foot_safe_rect(JAXON, True, 0.02, 0.01, 0.02, 0.01)
    # Right foot: inner side is +y, outer side is -y.
    assert (right.x_min_m, right.x_max_m) == pytest.approx((-0.09, 0.11))
    assert (right.y_min_m, right.y_max_m) == pytest.approx((-0.07, 0.04))
    assert (left.y_min_m, left.y_max_m) == pytest.approx((-0.04, 0.07))
    assert left.mirrored() == right
    deep = foot_safe_rect(JAXON, False, 0.02, 0.01, 0.02, 0.01, extra_inset_m=0.01)
    assert (deep.x_min_m, deep.x_max_m, deep.y_min_m, deep.y_max_m) == pytest.approx(
        (-0.08, 0.10, -0.06, 0.03)
    )
    collapsed = SoleRect(0.0, 0.01, 0.0, 0.01).shrunk(0.02, 0.02, 0.02, 0.02)
    assert collapsed.x_min_m == collapsed.x_max_m


@settings(max_examples=30, deadline=None)
@given(
    right=st.tuples(st.floats(-0.3, 0.3), st.floats(-0.4, 0.4), st.floats(-1.0, 1.0)),
    left=st.tuples(st.floats(-0.3, 0.3), st.floats(-0.4, 0.4), st.floats(-1.0, 1.0)),
    margin=st.floats(0.0, 0.02),
)
def test_margin_hull_is_inside_the_psr_by_the_margin(right, left, margin):
    def corners(extra):
        rects = [foot_safe_rect(JAXON, side, 0.02, 0.01, 0.02, 0.01, extra) for side in (0, 1)]
        return [
            place_corners_xy(r.corners(), pose[:2], pose[2])
            for r, pose in zip(rects, (right, left), strict=True)
        ]

    psr = predicted_support_region(corners(0.0))
    inner = predicted_support_region(corners(margin))
    for vertex in inner.vertices:
        assert psr.signed_distance(vertex) <= -margin + 1e-12


def test_place_corners_matches_numpy_and_overlapping_feet():
    local = JAXON.corners()
    fast = place_corners([tuple(c) for c in local.tolist()], 0.1, -0.2, 0.7)
    np.testing.assert_allclose(
        np.array(fast), place_corners_xy(local, (0.1, -0.2), 0.7), atol=1e-15
    )
    same = predicted_support_region([local, local.copy()])
    assert same.area_m2 == pytest.approx(0.23 * 0.14)
    np.testing.assert_allclose(same.centroid, [0.015, -0.01], atol=1e-12)


def test_invalid_input():
    with pytest.raises(ValueError):
        convex_hull_xy(np.zeros((0, 2)))
    with pytest.raises(ValueError):
        convex_hull_xy([[0.0, math.nan], [1.0, 0.0], [0.0, 1.0]])
    with pytest.raises(ValueError):
        SoleRect(0.1, 0.0, 0.0, 0.1)
