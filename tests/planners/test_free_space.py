"""Algorithm 6: point and configuration checks against exact shapely containment of the truth."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon, box

from planners.errors import FreeSpaceError, MotionPlanError
from planners.footprint import Footprint
from planners.free_space import FreeSpace
from scenes.flat_bars import SHAPES, layout
from tests.planners.clouds import exact_pose_valid


def truth_polygons(shape: str, seed: int):
    _, truth = layout(shape, seed)
    outline = Polygon(np.asarray(truth.steel_surfaces[0].outline)[:, :2])
    regions = [Polygon(b.region) for b in truth.bars] + [
        Polygon(c.outline) for c in truth.cross_areas
    ]
    return outline, regions


def random_points(poly, n, rng, pad=0.1):
    x0, y0, x1, y1 = poly.bounds
    return rng.uniform([x0 - pad, y0 - pad], [x1 + pad, y1 + pad], size=(n, 2))


@pytest.mark.parametrize("shape", SHAPES)
def test_points_against_exact_containment(shape, record_property):
    outline, regions = truth_polygons(shape, 11)
    rng = np.random.default_rng(SHAPES.index(shape))
    pts = random_points(outline, 100_000, rng)
    exact = shapely.contains_xy(outline, pts[:, 0], pts[:, 1])
    far_outside = shapely.distance(outline, shapely.points(pts)) > 0.01
    robust = FreeSpace(outline).contains_points(pts)
    faithful = FreeSpace(outline, "faithful", regions=regions).contains_points(pts)
    assert not np.any(robust & far_outside)
    assert np.mean(robust == exact) >= 0.9999
    record_property("faithful_accuracy", float(np.mean(faithful == exact)))
    assert 0.9 <= np.mean(faithful == exact) < 1.0  # the thesis test errs near concave corners
    assert np.mean(faithful[~exact & far_outside]) < 0.1


@pytest.mark.parametrize("shape", SHAPES)
def test_poses_against_exact_footprint_containment(shape):
    outline, regions = truth_polygons(shape, 5)
    _, truth = layout(shape, 5)
    rng = np.random.default_rng(100 + SHAPES.index(shape))
    fp = Footprint()
    poses = []
    for bar in truth.bars:  # near each bar's centre line, heading roughly along it
        p0, p1 = np.asarray(bar.p0), np.asarray(bar.p1)
        yaw = np.arctan2(*(p1 - p0)[::-1])
        f = rng.uniform(-0.2, 1.2, 300)
        xy = p0 + f[:, None] * (p1 - p0) + rng.normal(0, bar.width / 4, (300, 2))
        poses.append(np.column_stack([xy, yaw + rng.normal(0, 0.3, 300)]))
    poses = np.concatenate(poses)
    truth_ok = np.array([exact_pose_valid(outline, fp, p) for p in poses])
    robust = FreeSpace(outline, footprint=fp).valid_poses(poses)
    assert truth_ok.any() and (~truth_ok).any()
    assert np.array_equal(robust, truth_ok)
    faithful = FreeSpace(outline, "faithful", footprint=fp, regions=regions).valid_poses(poses)
    assert np.mean(faithful == truth_ok) >= 0.8


def test_every_projected_point_is_checked_not_only_the_first_corner():
    bar = box(0, -0.1, 2, 0.1)  # wide enough for the feet, x from 0 to 2 m
    fs = FreeSpace(bar, "faithful")
    assert fs.valid_pose(1.0, 0.0, 0.0)
    assert not fs.valid_pose(1.7, 0.0, 0.0)  # the front foot hangs off the far end
    assert not fs.valid_pose(0.3, 0.0, 0.0)  # the rear foot hangs off the near end


def test_notch_between_sample_points_is_caught_by_robust_mode():
    # a narrow slot cut into the bar between the foot's corner samples
    bar = box(0, -0.2, 2, 0.2).difference(box(1.24, -0.2, 1.26, 0.05))
    assert FreeSpace(bar).valid_pose(1.0, 0.0, 0.0) is False
    assert FreeSpace(bar).valid_pose(0.6, 0.0, 0.0) is True


def test_margin_and_bad_input():
    bar = box(0, -0.1, 2, 0.1)
    assert FreeSpace(bar).valid_pose(1.0, 0.0, 0.0)
    assert not FreeSpace(bar, footprint=Footprint(margin_m=0.01)).valid_pose(1.0, 0.0, 0.0)
    with pytest.raises(FreeSpaceError):
        FreeSpace(np.zeros((2, 2)))
    with pytest.raises(FreeSpaceError):
        FreeSpace(Polygon([(0, 0), (1, 1), (1, 0), (0, 1)]))
    with pytest.raises(FreeSpaceError):
        FreeSpace(bar, mode="magic")
    with pytest.raises(MotionPlanError):
        FreeSpace(bar).valid_poses(np.array([[np.nan, 0.0, 0.0]]))
