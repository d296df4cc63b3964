"""A whole structure map to Algorithm 3's segmentation and the steel outline.

The map (robot base frame, z up, z = 0 on the surface the robot stands on) is voxelised, its
planes found by RANSAC, and the steel plane taken as the horizontal plane nearest the robot's
own height (the ground under thin bars lies within the height tolerance too, so the first such
plane is not always the steel). Its inliers, on a 2.5 cm grid, are segmented into bars and cross
areas and outlined (Algorithm 1's polygon). Used by `ara-sim perceive` and the inspection runs.
"""

from __future__ import annotations

import numpy as np

from perception.boundary import outline_polygon
from perception.cloud import PointCloud, voxel_downsample
from perception.errors import InputError
from perception.planes import detect_planes
from perception.segmentation import check_points_xy, segment
from perception.switching import SwitchConfig

STRUCTURE_VOXEL_M = 0.025


def segment_structure(
    robot: PointCloud, mode: str = "improved", seed: int = 0, config: SwitchConfig | None = None
):
    """(segmentation, outline polygon, reason, steel points (N, 2) at 1 cm): the first two None
    with a reason if it fails (the points then empty)."""
    config = config or SwitchConfig(seed=seed)
    down = voxel_downsample(robot, 0.01)
    planes = detect_planes(down.points, config.ransac, seed=seed, up=np.array([0, 0, 1.0]))
    if not planes:
        return None, None, "no plane to segment", np.zeros((0, 2))
    at_base = [
        p
        for p in planes
        if abs(p.centroid[2] - config.base_height_m) <= config.height_tolerance_m
        and abs(p.normal[2]) > 0.98
    ]
    plane = (
        min(at_base, key=lambda p: abs(p.centroid[2] - config.base_height_m))
        if at_base
        else planes[0]
    )
    steel_xy = down.points[plane.inliers, :2]
    xy = steel_xy
    grid = voxel_downsample(PointCloud(np.c_[xy, np.zeros(len(xy))], "robot"), STRUCTURE_VOXEL_M)
    xy = grid.points[:, :2]
    try:
        check_points_xy(xy, minimum=8)
        seg = segment(xy, mode=mode, seed=seed)
    except InputError as exc:
        return None, None, str(exc), steel_xy
    return seg, outline_polygon(xy, STRUCTURE_VOXEL_M, close_cells=2), "", steel_xy


def fine_outline(steel_xy: np.ndarray, cell_m: float = 0.01, simplify_m: float = 0.004):
    """The steel's outline on a 1 cm grid (for the footprint checks of the wheel paths: the
    2.5 cm grid of the segmentation loses more than a centimetre at each edge)."""
    poly = outline_polygon(steel_xy, cell_m, close_cells=1)
    return poly.simplify(simplify_m) if not poly.is_empty else poly
