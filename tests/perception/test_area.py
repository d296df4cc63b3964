"""The area check (Algorithm 2 made safe) on >= 200 random plates against exact containment.

Truth: a brute-force search for any placement of the foot rectangle inside the true polygon
(sufficient and necessary erosion tests first, then a 5 mm x 3 deg grid), independent of
perception/. The stack sees only a noisy sampled cloud of the plate.
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely
import shapely.affinity
from shapely.geometry import Polygon

from perception.area import FOOT_W_L_M, find_foot_placement, foot_rectangles, thesis_check
from perception.errors import InputError
from perception.switching import switching_decision
from tests.perception.plates import plates
from tests.perception.synthetic import sample_polygon

W, L = FOOT_W_L_M


def foot_polygon(centre, yaw: float, w: float = W, l: float = L) -> Polygon:
    """The foot's rectangle made with shapely alone: l long along yaw, w wide."""
    rect = shapely.affinity.rotate(shapely.box(-l / 2, -w / 2, l / 2, w / 2), yaw, use_radians=True)
    return shapely.affinity.translate(rect, *np.asarray(centre, float))


def test_foot_rectangles_are_the_rotated_boxes():
    rng = np.random.default_rng(4)
    centres, yaws = rng.uniform(-1, 1, (50, 2)), rng.uniform(-np.pi, np.pi, 50)
    ours = shapely.polygons(foot_rectangles(centres, yaws, W, L))
    for poly, c, yaw in zip(ours, centres, yaws, strict=True):
        truth = foot_polygon(c, yaw)
        assert poly.symmetric_difference(truth).area < 1e-12
        assert abs(poly.area - W * L) < 1e-12


def foot_fits(poly: Polygon, w: float = W, l: float = L) -> bool:
    """Whether a w x l rectangle fits inside `poly` anywhere, in any orientation."""
    if not poly.buffer(-np.hypot(w, l) / 2).is_empty:
        return True
    core = poly.buffer(-min(w, l) / 2)
    if core.is_empty:
        return False
    x0, y0, x1, y1 = core.bounds
    gx, gy = np.meshgrid(np.arange(x0, x1 + 1e-9, 0.005), np.arange(y0, y1 + 1e-9, 0.005))
    c = np.c_[gx.ravel(), gy.ravel()]
    c = c[shapely.contains_xy(core, c[:, 0], c[:, 1])]
    prepared = Polygon(poly)
    shapely.prepare(prepared)
    for yaw in np.radians(np.arange(0, 180, 3)):
        unit = shapely.get_coordinates(foot_polygon((0.0, 0.0), yaw, w, l))[:4]
        rects = shapely.polygons(c[:, None, :] + unit[None])
        if shapely.contains(prepared, rects).any():
            return True
    return False


def overhang_m(poly: Polygon, centre: np.ndarray, yaw: float) -> float:
    """How far [m] the foot at (centre, yaw) reaches outside `poly`."""
    outside = foot_polygon(centre, yaw).difference(poly)
    if outside.is_empty:
        return 0.0
    return float(max(poly.distance(shapely.Point(p)) for p in shapely.get_coordinates(outside)))


@pytest.mark.slow
def test_area_check_on_random_plates():
    cases = plates(240, seed=2026)
    agree, overhangs, truth_yes = 0, [], 0
    for i, (kind, poly) in enumerate(cases):
        pts = sample_polygon(poly, 0.0, np.random.default_rng(i), spacing_m=0.002)
        decision = switching_decision(pts)
        fits = foot_fits(poly)
        truth_yes += fits
        agree += decision.area_available == fits
        if decision.area_available:
            pose = decision.foot_pose
            yaw = float(np.arctan2(pose.orientation[1, 0], pose.orientation[0, 0]))
            overhangs.append((kind, i, overhang_m(poly, pose.position[:2], yaw)))
    rate = agree / len(cases)
    assert 0.25 * len(cases) < truth_yes < 0.85 * len(cases)  # both answers are exercised
    assert rate >= 0.98, f"agreement {rate:.3f}"
    worst = max(overhangs, key=lambda t: t[2])
    assert worst[2] <= 0.01, f"accepted foot overhangs by {worst[2]:.4f} m ({worst[0]} {worst[1]})"


def test_foot_pose_on_a_big_plate_is_inside():
    poly = shapely.affinity.rotate(shapely.box(0.3, -0.3, 0.9, 0.3), 30)
    pts = sample_polygon(poly, 0.0, np.random.default_rng(0), spacing_m=0.002)
    d = switching_decision(pts)
    assert d.area_available and d.foot_pose is not None
    R = d.foot_pose.orientation
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)
    np.testing.assert_allclose(R[:, 2], [0, 0, 1], atol=0.02)
    yaw = float(np.arctan2(R[1, 0], R[0, 0]))
    assert overhang_m(poly, d.foot_pose.position[:2], yaw) == 0.0
    assert abs(d.foot_pose.position[2]) < 0.005


def test_strip_narrower_than_the_foot_is_refused():
    poly = shapely.box(0, 0, 1.0, W - 0.02)
    d = switching_decision(sample_polygon(poly, 0.0, np.random.default_rng(1)))
    assert d.plane_available and not d.area_available and d.foot_pose is None and not d.S


def test_thesis_check_accepts_points_over_a_hole():
    """Algorithm 2's own distance test passes a rectangle whose middle lies over a hole."""
    ring = np.array([[np.cos(a), np.sin(a)] for a in np.linspace(0, 2 * np.pi, 200)]) * 0.4
    corners = foot_rectangles(np.zeros((1, 2)), np.zeros(1), W, L)[0]
    assert thesis_check(corners, ring, np.zeros(2), m=3, t=0.02)
    holed = shapely.Point(0, 0).buffer(0.4).difference(shapely.Point(0, 0).buffer(0.03))
    res = find_foot_placement(holed, ring, np.zeros(2))
    assert res.available
    assert holed.contains(foot_polygon(res.placement.centre_xy, res.placement.yaw_rad))


def test_bad_foot_size():
    with pytest.raises(InputError):
        find_foot_placement(shapely.box(0, 0, 1, 1), np.zeros((5, 2)), np.zeros(2), foot=(0, 1))
