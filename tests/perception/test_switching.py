"""Tests of perception/switching.py: S = S_pa S_am S_hc (and the corridor) against scene truth."""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import box

from perception.cloud import PointCloud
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
