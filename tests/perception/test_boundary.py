"""Tests of perception/boundary.py: Algorithm 1 and the ordered outline, against true outlines."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.geometry import box

from perception.boundary import (
    from_plane_2d,
    outline_polygon,
    plane_basis,
    slice_boundary,
    to_plane_2d,
)
from perception.cloud import PointCloud, voxel_downsample
from perception.errors import InputError
from tests.perception.plates import plates
from tests.perception.synthetic import sample_polygon


def _outline_of(poly, seed, noise):
    pts = sample_polygon(poly, 0.0, np.random.default_rng(seed), spacing_m=0.002, noise=noise)
    down = voxel_downsample(PointCloud(pts, "robot"), 0.005).points
    return outline_polygon(down[:, :2], 0.005), down


@pytest.mark.parametrize("noise,limit", [(False, 0.01), (True, 0.02)])
def test_outline_hausdorff(noise, limit):
    worst = 0.0
    for i, (kind, poly) in enumerate(plates(30, seed=21)):
        est, _ = _outline_of(poly, i, noise)
        d = est.boundary.hausdorff_distance(poly.boundary)
        worst = max(worst, d)
        assert d <= limit, f"{kind} plate {i}: Hausdorff {d:.4f} m"
    assert worst > 0.0


def test_outline_keeps_holes_and_notches():
    for i, (kind, poly) in enumerate(plates(24, seed=4)):
        est, _ = _outline_of(poly, i, noise=True)
        if kind in ("large_hole", "notch"):
            # the outline must not cover the missing steel
            missing = poly.convex_hull.difference(poly).buffer(-0.01)
            assert est.intersection(missing).area < 0.05 * max(missing.area, 1e-9), kind
        assert est.difference(poly.buffer(0.01)).area < 1e-6


def test_algorithm1_points_lie_on_the_outline_of_a_convex_plate():
    poly = shapely.affinity.rotate(box(0, 0, 0.5, 0.3), 25)
    _, down = _outline_of(poly, 0, noise=False)
    b_s = slice_boundary(down, alpha_s=0.01)
    assert len(b_s) > 20
    d = shapely.distance(poly.exterior, shapely.points(b_s[:, :2]))
    assert d.max() <= 0.01


def test_algorithm1_cannot_see_a_hole():
    """The thesis's slicing misses an interior hole: no B_s point is near the hole's rim."""
    poly = box(-0.3, -0.3, 0.3, 0.3).difference(shapely.Point(0, 0).buffer(0.08))
    _, down = _outline_of(poly, 1, noise=False)
    b_s = slice_boundary(down, alpha_s=0.01)
    hole = shapely.Polygon(poly.interiors[0])
    assert shapely.distance(hole.exterior, shapely.points(b_s[:, :2])).min() > 0.03
    est, _ = _outline_of(poly, 1, noise=False)
    assert len(est.interiors) == 1  # the outline does see it


def test_plane_basis_round_trip():
    rng = np.random.default_rng(0)
    for _ in range(20):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        u, v = plane_basis(n)
        np.testing.assert_allclose(np.cross(u, v), n, atol=1e-12)
        origin = rng.normal(size=3)
        xy = rng.normal(size=(10, 2))
        pts = from_plane_2d(xy, origin, n)
        np.testing.assert_allclose((pts - origin) @ n, 0, atol=1e-12)
        np.testing.assert_allclose(to_plane_2d(pts, origin, n), xy, atol=1e-12)


def test_bad_inputs():
    with pytest.raises(InputError):
        slice_boundary(np.zeros((2, 3)))
    with pytest.raises(InputError):
        slice_boundary(np.zeros((5, 3)), alpha_s=0)
    with pytest.raises(InputError):
        outline_polygon(np.zeros((5, 3)))
    assert outline_polygon(np.zeros((2, 2))).is_empty


def test_plane_basis_is_numpys_cross_and_norm_bit_for_bit():
    # cross3 and norm3 stand in for np.cross and np.linalg.norm in the per-pose hot path
    from perception.boundary import cross3, norm3, plane_basis

    rng = np.random.default_rng(5)
    normals = np.concatenate(
        [rng.normal(size=(300, 3)), np.eye(3), -np.eye(3), rng.normal(size=(50, 3)) * 1e-3]
    )
    for normal in normals:
        n = normal / np.linalg.norm(normal)
        helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        u = helper - (helper @ n) * n
        u /= np.linalg.norm(u)
        got_u, got_v = plane_basis(normal)
        assert np.array_equal(got_u, u) and np.array_equal(got_v, np.cross(n, u))
        assert np.array_equal(cross3(normal, u), np.cross(normal, u))
        assert norm3(normal) == np.linalg.norm(normal)
        assert np.isclose(got_u @ got_v, 0.0, atol=1e-12) and np.isclose(norm3(got_v), 1.0)
