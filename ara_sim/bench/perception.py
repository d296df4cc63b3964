"""`ara-sim bench perception`: the perception stack's speed, with Open3D's RANSAC as the peer.

- frame: one 640 x 480 depth frame of the twin's Xtion (a flat-bar scene at its spawn pose) to
  the switching decision S (pass-through, Eq. 3.3, voxels, planes, boundary, area, corridor),
  against the Xtion's 33 ms frame period;
- RANSAC: our plane detection (one plane) and Open3D's `segment_plane` on the same clouds (the
  frame's downsampled pass-through cloud, and the same at full resolution), same threshold and
  confidence, alternated so machine load hits both alike; the ratio is Open3D's time over ours;
- segmentation: Algorithm 3 (improved mode, and one faithful sweep) on a downsampled structure
  cloud of a K layout (the twin's overview scan), against a 100 ms budget.

Everything runs on one thread (BLAS and OpenMP pools limited to one). Without the twin's
renderer the frame and structure clouds come from the synthetic generator of the tests;
without Open3D (`pip install .[bench]`) the peer figures are null.
"""

from __future__ import annotations

import os
import statistics
import time

import numpy as np

FRAME_PERIOD_MS = 33.3
SEGMENTATION_BUDGET_MS = 100.0


def _median_ms(fn, reps: int) -> float:
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return 1000.0 * statistics.median(times)


def _frame():
    """(points_camera (N, 3), camera_to_base (4, 4), source)."""
    try:
        from ara_sim.camera import front_camera_cloud
        from scenes.flat_world import build_flat

        frame = front_camera_cloud(build_flat("k", 1), seed=0)
        return frame.points_camera_m, frame.camera_to_base, "twin"
    except Exception:  # no renderer here: the tests' synthetic Xtion
        from shapely.geometry import box

        from tests.perception.synthetic import Surface, camera_to_base, render

        T = camera_to_base()
        pts = render(
            [Surface(box(-0.5, -0.25, 2.0, 0.25), 0.0), Surface(box(-3, -3, 3, 3), -0.015)],
            T,
            np.random.default_rng(0),
            640,
            480,
        )
        return pts, T, "synthetic"


def _structure_xy():
    """A downsampled (2.5 cm) projected steel cloud of a K layout, and its source."""
    from perception.cloud import PointCloud, voxel_downsample
    from perception.planes import detect_planes

    try:
        from ara_sim.camera import structure_cloud
        from scenes.flat_world import build_flat

        pts, source = structure_cloud(build_flat("k", 1), seed=0), "twin"
    except Exception:
        from shapely.geometry import Polygon

        from scenes.flat_bars import layout
        from tests.perception.synthetic import sample_polygon

        _, truth = layout("k", 1)
        poly = Polygon([p[:2] for p in truth.steel_surfaces[0].outline])
        pts, source = sample_polygon(poly, 0.0, np.random.default_rng(0), 0.01), "synthetic"
    planes = detect_planes(pts, up=np.array([0, 0, 1.0]))
    steel = min(planes, key=lambda p: abs(p.centroid[2])) if planes else None
    xy = pts[steel.inliers, :2] if steel is not None else pts[:, :2]
    grid = voxel_downsample(PointCloud(np.c_[xy, np.zeros(len(xy))], "robot"), 0.025)
    return grid.points[:, :2], source


def _open3d():
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    try:
        import open3d as o3d
    except Exception:  # not installed, or its shared libraries are missing
        return None
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    return o3d


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    c = abs(float(a @ b)) / (np.linalg.norm(a) * np.linalg.norm(b))
    return float(np.degrees(np.arccos(min(1.0, c))))


def run(quick: bool = False) -> dict:
    from threadpoolctl import threadpool_limits

    from perception.cloud import PointCloud, pass_through, to_robot, voxel_downsample
    from perception.planes import RansacConfig, detect_planes
    from perception.segmentation import segment
    from perception.switching import SwitchConfig, decide_from_camera

    reps = 7 if quick else 30
    o3d = _open3d()
    out: dict = {}
    with threadpool_limits(limits=1):
        pts, T, frame_source = _frame()
        decision = decide_from_camera(pts, T)
        out["frame_source"] = frame_source
        out["frame_points"] = int(len(pts))
        out["frame_S"] = decision.S
        out["frame_ms_median"] = _median_ms(lambda: decide_from_camera(pts, T), reps)
        out["frame_period_ms"] = FRAME_PERIOD_MS
        out["frame_ratio_to_period"] = out["frame_ms_median"] / FRAME_PERIOD_MS

        cfg = SwitchConfig()
        near = to_robot(pass_through(PointCloud.from_array(pts), 2, *cfg.depth_range_m), T)
        clouds = {"downsampled": voxel_downsample(near, cfg.voxel_m).points, "full": near.points}
        one = RansacConfig(max_planes=1)
        thr, conf = one.distance_threshold_m, one.confidence
        for name, cloud in clouds.items():
            suffix = "" if name == "downsampled" else "_full"
            ours, peer = [], []
            if o3d is not None:
                pc = o3d.geometry.PointCloud()
                pc.points = o3d.utility.Vector3dVector(np.array(cloud))
            for k in range(reps):
                t = time.perf_counter()
                planes = detect_planes(cloud, one, seed=k)
                ours.append(time.perf_counter() - t)
                if o3d is not None:
                    t = time.perf_counter()
                    model, _ = pc.segment_plane(thr, 3, one.max_iterations, probability=conf)
                    peer.append(time.perf_counter() - t)
            out[f"ransac_points{suffix}"] = int(len(cloud))
            out[f"ransac_ms_median{suffix}"] = 1000.0 * statistics.median(ours)
            if o3d is not None:
                peer_ms = 1000.0 * statistics.median(peer)
                out[f"open3d_ransac_ms_median{suffix}"] = peer_ms
                out[f"open3d_over_ours{suffix}"] = peer_ms / out[f"ransac_ms_median{suffix}"]
                if planes:
                    out[f"normal_diff_vs_open3d_deg{suffix}"] = _angle_deg(
                        planes[0].normal, np.asarray(model[:3])
                    )
            else:
                out[f"open3d_ransac_ms_median{suffix}"] = None
                out[f"open3d_over_ours{suffix}"] = None
        out["open3d_version"] = None if o3d is None else o3d.__version__

        xy, structure_source = _structure_xy()
        out["structure_source"] = structure_source
        out["structure_points"] = int(len(xy))
        seg = segment(xy, seed=0)
        out["segmentation_clusters"] = {"bars": len(seg.bars), "cross": len(seg.cross_areas)}
        out["segmentation_ms_median"] = _median_ms(lambda: segment(xy, seed=0), reps)
        out["segmentation_budget_ms"] = SEGMENTATION_BUDGET_MS
        out["segmentation_faithful_ms"] = _median_ms(
            lambda: segment(xy, mode="faithful", seed=0), 1 if quick else 3
        )
    return out
