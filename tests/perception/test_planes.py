"""Tests of perception/planes.py against known planes, in Xtion-like noise and in clutter."""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import box

from perception.errors import InputError
from perception.planes import detect_planes, fit_plane_lsq
from tests.perception.synthetic import Surface, camera_to_base, render


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(
        np.degrees(np.arccos(np.clip(abs(a @ b) / np.linalg.norm(a) / np.linalg.norm(b), -1, 1)))
    )


def _truth_in_camera(T: np.ndarray, z0: float) -> tuple[np.ndarray, float]:
    """The plane z = z0 of the base frame, in the camera frame: n_c . x_c = d_c."""
    n_b = np.array([0.0, 0.0, 1.0])
    return T[:3, :3].T @ n_b, z0 - n_b @ T[:3, 3]


@pytest.mark.parametrize("seed", range(12))
def test_plane_accuracy_in_xtion_noise(seed):
    rng = np.random.default_rng(seed)
    T = camera_to_base(height_m=rng.uniform(0.3, 0.9), pitch_deg=rng.uniform(25, 80))
    T[:3, :3] = T[:3, :3] @ _small_roll(rng.uniform(-0.4, 0.4))
    pts = render([Surface(box(-3, -3, 3, 3), 0.0)], T, rng)
    pts = pts[pts[:, 2] < 2.0]
    planes = detect_planes(pts, seed=seed)
    assert planes, "no plane found on a plane"
    n_true, d_true = _truth_in_camera(T, 0.0)
    p = planes[0]
    sign = np.sign(p.normal @ n_true)
    assert _angle_deg(p.normal, n_true) < 1.0
    assert abs(sign * p.offset_m - d_true) < 0.005
    assert p.n_inliers > 0.9 * len(pts)


def _small_roll(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def test_two_plates_found_in_turn():
    rng = np.random.default_rng(5)
    T = camera_to_base(height_m=0.5, pitch_deg=50)
    pts = render(
        [Surface(box(0.2, -1, 0.55, 1), 0.0), Surface(box(0.55, -1, 1.5, 1), -0.07)], T, rng
    )
    planes = detect_planes(pts, seed=1, up=T[:3, :3].T @ np.array([0, 0, 1.0]))
    assert len(planes) >= 2
    heights = sorted(-(p.offset_m - p.normal @ (T[:3, :3].T @ -T[:3, 3])) for p in planes[:2])
    # the planes are z = 0 and z = -0.07 in the base frame: their offsets differ by 7 cm
    assert abs(abs(heights[1] - heights[0]) - 0.07) < 0.005
    assert not set(planes[0].inliers) & set(planes[1].inliers)


@pytest.mark.parametrize("seed", range(6))
def test_no_plane_in_clutter(seed):
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-0.3, 0.3, (6000, 3))
    blobs = rng.normal(0, 0.03, (2000, 3)) + rng.uniform(-0.2, 0.2, (2000 // 200, 3)).repeat(
        200, axis=0
    )
    assert detect_planes(np.vstack([pts, blobs]), seed=seed) == []


def test_plane_found_among_clutter():
    rng = np.random.default_rng(11)
    plane = np.c_[rng.uniform(-0.3, 0.3, (3000, 2)), rng.normal(0.1, 0.001, 3000)]
    clutter = rng.uniform(-0.3, 0.3, (3000, 3))
    planes = detect_planes(np.vstack([plane, clutter]), seed=0, up=np.array([0, 0, 1.0]))
    assert planes
    assert _angle_deg(planes[0].normal, np.array([0, 0, 1.0])) < 1.0
    assert abs(planes[0].offset_m - 0.1) < 0.005


def test_same_seed_same_planes():
    rng = np.random.default_rng(2)
    pts = np.c_[rng.uniform(-1, 1, (2000, 2)), rng.normal(0, 0.002, 2000)]
    a, b = detect_planes(pts, seed=4), detect_planes(pts, seed=4)
    np.testing.assert_array_equal(a[0].inliers, b[0].inliers)
    np.testing.assert_array_equal(a[0].normal, b[0].normal)


def test_lsq_fit_exact():
    rng = np.random.default_rng(0)
    n = np.array([1.0, 2.0, 2.0]) / 3.0
    uv = rng.uniform(-1, 1, (50, 2))
    u = np.cross(n, [1.0, 0, 0])
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    pts = 0.4 * n + uv[:, :1] * u + uv[:, 1:] * v
    normal, offset, _ = fit_plane_lsq(pts)
    assert _angle_deg(normal, n) < 1e-6
    assert abs(abs(offset) - 0.4) < 1e-9


@pytest.mark.parametrize(
    "bad",
    [np.zeros((2, 3)), np.zeros((0, 3)), np.c_[np.arange(5.0), np.arange(5.0), np.arange(5.0)]],
)
def test_lsq_fit_rejects_degenerate(bad):
    with pytest.raises(InputError):
        fit_plane_lsq(bad)


def test_detect_planes_bad_input():
    assert detect_planes(np.zeros((0, 3))) == []
    assert detect_planes(np.zeros((2, 3))) == []
    line = np.c_[np.linspace(0, 1, 100), np.zeros(100), np.zeros(100)]
    assert detect_planes(line) == []
    with pytest.raises(InputError):
        detect_planes(np.zeros((10, 2)))
    with pytest.raises(InputError):
        detect_planes(np.array([[0, 0, np.nan]] * 5))
