"""Tests of perception/cloud.py: I/O round trips, bad files, filters, Eq. 3.3."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from perception.cloud import (
    CloudFileError,
    PointCloud,
    load_cloud,
    pass_through,
    save_cloud,
    to_robot,
    voxel_downsample,
)
from perception.errors import InputError


@pytest.fixture
def cloud() -> PointCloud:
    rng = np.random.default_rng(3)
    return PointCloud(rng.uniform(-1, 1, (500, 3)), "camera")


@pytest.mark.parametrize("suffix", [".npy", ".ply", ".pcd"])
@pytest.mark.parametrize("binary", [True, False])
def test_round_trip(tmp_path, cloud, suffix, binary):
    path = save_cloud(cloud, tmp_path / f"c{suffix}", binary=binary)
    back = load_cloud(path, frame="camera")
    assert back.frame == "camera"
    np.testing.assert_allclose(back.points, cloud.points, atol=1e-9)


def test_pcd_as_pcl_writes_it(tmp_path):
    """An ASCII PCD with float32 x y z and NaN rows (no return), as PCL saves a depth frame."""
    text = (
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\n"
        "TYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\n"
        "DATA ascii\n0.1 0.2 0.6\nnan nan nan\n-0.1 0.0 0.7\n"
    )
    path = tmp_path / "frame.pcd"
    path.write_text(text)
    got = load_cloud(path)
    np.testing.assert_allclose(got.points, [[0.1, 0.2, 0.6], [-0.1, 0.0, 0.7]], atol=1e-6)


@pytest.mark.parametrize("suffix", [".npy", ".ply", ".pcd"])
def test_truncated_files_raise(tmp_path, cloud, suffix):
    path = save_cloud(cloud, tmp_path / f"c{suffix}")
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 2 + 1])
    with pytest.raises(CloudFileError):
        load_cloud(path)


@pytest.mark.parametrize("suffix", [".npy", ".ply", ".pcd"])
def test_garbage_files_raise(tmp_path, suffix):
    path = tmp_path / f"g{suffix}"
    path.write_bytes(np.random.default_rng(0).bytes(700))
    with pytest.raises(CloudFileError):
        load_cloud(path)


def test_missing_and_unknown_files(tmp_path):
    with pytest.raises(CloudFileError):
        load_cloud(tmp_path / "nope.ply")
    odd = tmp_path / "c.xyz"
    odd.write_text("1 2 3\n")
    with pytest.raises(CloudFileError):
        load_cloud(odd)


def test_npy_wrong_shape_raises(tmp_path):
    path = tmp_path / "flat.npy"
    np.save(path, np.zeros((10, 2)))
    with pytest.raises(CloudFileError):
        load_cloud(path)


@pytest.mark.parametrize("bad", [np.zeros((4, 2)), np.zeros(3), np.zeros((2, 3, 1)), "abc"])
def test_bad_arrays_raise(bad):
    with pytest.raises(InputError):
        PointCloud(bad)


def test_non_finite_points():
    pts = np.array([[0.0, 0, 1], [np.nan, 0, 1], [np.inf, 1, 1], [1, 1, 1]])
    with pytest.raises(InputError):
        PointCloud(pts)
    got = PointCloud.from_array(pts)
    np.testing.assert_array_equal(got.points, [[0, 0, 1], [1, 1, 1]])


def test_unknown_frame():
    with pytest.raises(InputError):
        PointCloud(np.zeros((1, 3)), "world")


def test_points_are_read_only(cloud):
    with pytest.raises(ValueError):
        cloud.points[0, 0] = 5.0


def test_the_callers_array_stays_writable_and_apart():
    pts = np.zeros((4, 3))
    cloud = PointCloud(pts, "robot")
    pts[0, 0] = 1.0  # would raise if the cloud had frozen the caller's array
    assert cloud.points[0, 0] == 0.0
    view = pts.view()
    view.setflags(write=False)  # a read-only view of an array the caller still writes
    cloud = PointCloud(view, "robot")
    pts[0, 0] = 2.0
    assert cloud.points[0, 0] == 1.0


def test_pass_through_keeps_the_band(cloud):
    got = pass_through(cloud, 2, -0.2, 0.3)
    z = cloud.points[:, 2]
    assert len(got) == int(((z >= -0.2) & (z <= 0.3)).sum())
    assert got.points[:, 2].min() >= -0.2 and got.points[:, 2].max() <= 0.3


def test_voxel_downsample_matches_brute_force():
    rng = np.random.default_rng(7)
    pts = rng.uniform(-0.1, 0.1, (3000, 3))
    got = voxel_downsample(PointCloud(pts), 0.02)
    groups: dict[tuple, list] = {}
    for p in pts:
        groups.setdefault(tuple(np.floor(p / 0.02).astype(int)), []).append(p)
    want = np.array(sorted(np.mean(g, axis=0).tolist() for g in groups.values()))
    have = np.array(sorted(got.points.tolist()))
    np.testing.assert_allclose(have, want, atol=1e-12)


def test_voxel_downsample_sparse_grid_matches_brute_force():
    # clustered points over metres at 5 mm voxels, negative coordinates included: far more cells
    # than points (the sorted path, not the dense grid), cells cut by the clusters' edges
    rng = np.random.default_rng(11)
    centres = rng.uniform(-6.0, 4.0, (40, 3))
    pts = np.concatenate([c + rng.normal(0.0, 0.006, (60, 3)) for c in centres])
    got = voxel_downsample(PointCloud(pts), 0.005)
    groups: dict[tuple, list] = {}
    for p in pts:
        groups.setdefault(tuple(np.floor(p / 0.005).astype(int)), []).append(p)
    # one point per voxel, in the voxels' row-major order
    want = np.array([np.mean(groups[k], axis=0) for k in sorted(groups)])
    np.testing.assert_allclose(got.points, want, atol=1e-12)


def test_voxel_downsample_rejects_bad_size(cloud):
    for bad in (0.0, -1.0, np.nan):
        with pytest.raises(InputError):
            voxel_downsample(cloud, bad)


def test_to_robot_is_eq_3_3(cloud):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", [0.3, -1.1, 2.0]).as_matrix()
    T[:3, 3] = [0.1, -0.2, 0.4]
    got = to_robot(cloud, T)
    homo = np.c_[cloud.points, np.ones(len(cloud))]
    np.testing.assert_allclose(got.points, (T @ homo.T).T[:, :3], atol=1e-12)
    assert got.frame == "robot"
    with pytest.raises(InputError):
        to_robot(got, T)


@pytest.mark.parametrize(
    "bad",
    [
        np.eye(3),
        np.diag([2.0, 1, 1, 1]),
        np.full((4, 4), np.nan),
        np.diag([1.0, -1, 1, 1]),  # a mirror: orthonormal, det -1
    ],
)
def test_to_robot_rejects_non_rigid(cloud, bad):
    with pytest.raises(InputError):
        to_robot(cloud, bad)
