"""Tests of perception/switching.py: S = S_pa S_am S_hc (and the corridor) against scene truth."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.geometry import box

from perception.cloud import PointCloud
from perception.corridor import corridor_clear
from perception.switching import decide_from_camera, switching_decision
from tests.perception.synthetic import Surface, camera_to_base, render

T = camera_to_base(height_m=0.40, pitch_deg=45.0)


def _frame(surfaces, seed=0):
    return render(surfaces, T, np.random.default_rng(seed))


def test_flat_surface_ahead_gives_mobile_mode():
    d = decide_from_camera(_frame([Surface(box(-0.5, -0.3, 1.5, 0.3), 0.0)]), T)
    assert d.plane_available and d.area_available and d.height_ok and d.S, d.reason
    assert abs(d.plane_height_m) < 0.005 and d.plane_tilt_deg < 1.0
    assert d.corridor is not None and d.corridor.clear


@pytest.mark.parametrize("dz", [-0.07, 0.07])
def test_plate_7cm_off_base_height_gives_inchworm(dz):
    """Thesis Fig. 5.3: a target plate 7 cm below (or above) the base: S_hc false."""
    start = Surface(box(-0.5, -0.3, 0.3, 0.3), 0.0)
    target = Surface(box(0.32, -0.4, 1.5, 0.4), dz)
    d = decide_from_camera(_frame([start, target]), T)
    assert d.plane_available and not d.height_ok and not d.S
    assert abs(d.plane_height_m - dz) < 0.005


def test_flange_beyond_a_gap_is_not_drivable():
    start = Surface(box(-0.5, -0.15, 0.28, 0.15), 0.0)
    target = Surface(box(0.43, -0.15, 1.5, 0.15), 0.0)
    ground = Surface(box(-3, -3, 3, 3), -0.25)
    d = decide_from_camera(_frame([start, target, ground]), T)
    assert d.height_ok and d.area_available
    assert not d.corridor.clear and not d.S


def _grid_on(steel, spacing=0.004):
    g = np.mgrid[-0.5:1.6:spacing, -0.6:1.0:spacing].reshape(2, -1).T + 0.001
    return g[shapely.contains_xy(steel, *g.T)]


@pytest.mark.parametrize("jog_m", [0.0, 0.02, 0.05, 0.07, 0.08, 0.09, 0.10, 0.15])
def test_corridor_is_clear_exactly_when_it_lies_on_the_steel(jog_m):
    """A bar that jogs sideways at x = 0.45: every position along the corridor still has points
    (on its other side); the truth is how much of the corridor's rectangle is off the steel."""
    steel = box(-0.5, -0.15, 0.45, 0.15).union(box(0.45, -0.15 + jog_m, 1.5, 0.15 + jog_m))
    xy = _grid_on(steel)
    width, target = 0.19, np.array([1.0, 0.0])
    check = corridor_clear(np.c_[xy, np.zeros(len(xy))], target, width)
    off_width_m = box(0.0, -width / 2, 1.0, width / 2).difference(steel).area / 0.55
    if off_width_m < 1e-9:
        assert check.clear
    else:  # a strip of air along the corridor's edge as wide as a lane (1 cm) or more is seen
        assert off_width_m >= 0.01 and not check.clear and check.largest_gap_m > 0.05


def test_ground_seen_through_a_hole_does_not_fill_it():
    """A 10 cm hole across the whole corridor with the ground 20 cm below it, sparsely seen
    through the hole: those points are no steel, so the corridor is not clear."""
    steel = box(-0.5, -0.15, 0.40, 0.15).union(box(0.50, -0.15, 1.5, 0.15))
    xy = _grid_on(steel)
    hole = _grid_on(box(0.40, -0.15, 0.50, 0.15))
    hole = hole[np.random.default_rng(0).random(len(hole)) < 0.15]
    pts = np.r_[np.c_[xy, np.zeros(len(xy))], np.c_[hole, np.full(len(hole), -0.2)]]
    check = corridor_clear(pts, np.array([1.0, 0.0]), 0.19)
    assert check.off_plane_fraction < 0.02  # few enough not to fail the off-plane limit alone
    assert not check.clear and check.largest_gap_m >= 0.09


def test_a_lane_first_seen_far_beyond_the_rest_starts_over_air():
    """One side of the corridor has steel only from 0.6 m on: its near half-metre is air, not
    a stretch the camera could not see."""
    steel = box(0.1, -0.15, 1.5, 0.0).union(box(0.6, 0.0, 1.5, 0.15))
    xy = _grid_on(steel)
    check = corridor_clear(np.c_[xy, np.zeros(len(xy))], np.array([1.0, 0.0]), 0.19)
    assert not check.clear and check.largest_gap_m > 0.4


def test_strip_too_narrow_for_the_foot():
    d = decide_from_camera(_frame([Surface(box(-0.5, -0.08, 1.5, 0.08), 0.0)]), T)
    assert d.plane_available and not d.area_available and not d.S


def test_clutter_has_no_plane():
    rng = np.random.default_rng(0)
    d = switching_decision(rng.uniform([0.3, -0.3, -0.2], [0.9, 0.3, 0.2], (5000, 3)))
    assert not d.plane_available and not d.S and d.reason


BAD = [
    np.zeros((0, 3)),
    np.full((100, 3), np.nan),
    np.array([[0.0, 0.0, np.inf]] * 50),
    np.zeros((2, 3)),
    np.c_[np.linspace(0, 1, 200), np.zeros(200), np.zeros(200)],
    np.zeros((100, 2)),
    np.zeros((10, 3, 2)),
    np.zeros(7),
    "not a cloud",
    None,
    [[1, 2], [3]],
]


@pytest.mark.parametrize("bad", BAD, ids=range(len(BAD)))
def test_bad_clouds_never_raise(bad):
    d = switching_decision(bad)
    assert not d.S and d.reason
    d = decide_from_camera(bad, T)
    assert not d.S and d.reason


def test_camera_frame_cloud_is_refused():
    pts = _frame([Surface(box(-0.5, -0.3, 1.5, 0.3), 0.0)])
    d = switching_decision(PointCloud(pts, "camera"))
    assert not d.S and "camera" in d.reason


def test_bad_transform_never_raises():
    pts = _frame([Surface(box(-0.5, -0.3, 1.5, 0.3), 0.0)])
    assert not decide_from_camera(pts, np.eye(3)).S
    assert not decide_from_camera(pts, np.diag([2.0, 1, 1, 1])).S


def test_same_input_same_decision():
    pts = _frame([Surface(box(-0.5, -0.3, 1.5, 0.3), 0.0)], seed=3)
    a, b = decide_from_camera(pts, T), decide_from_camera(pts, T)
    np.testing.assert_array_equal(a.foot_pose.position, b.foot_pose.position)
    assert a.to_dict() == b.to_dict()
