"""Planar steel surfaces seen by the depth camera, for inch-worm jump planning.

`surfaces_from_cloud` finds the planes of a robot-frame cloud (RANSAC from `perception.planes`,
inliers regrown with the sensor's range-dependent noise), splits each plane into its separate
pieces of steel (two flanges across a gap are one plane, two surfaces), traces each piece's
outline (holes included) and marks a surface that runs out of view (cut by the image's top edge
or the sensor's minimum range). `split_base` and `choose_target` pick the surface the robot
stands on and the one to jump to.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
import shapely.affinity
from shapely.geometry import Polygon

from perception.boundary import (
    cross3,
    from_plane_2d,
    norm3,
    outline_polygon,
    plane_basis,
    to_plane_2d,
)
from perception.planes import RansacConfig, detect_planes

FOOT_LENGTH_M = 0.21
FOOT_WIDTH_M = 0.19


@dataclass(frozen=True)
class Surface:
    """A perceived planar steel surface: unit normal (toward the robot), a point on it, outline."""

    normal: np.ndarray
    origin: np.ndarray
    outline: Polygon  # in the plane's (u, v) coordinates of perception.boundary.plane_basis
    n_points: int = 0
    open_direction: np.ndarray | None = None  # in-plane (3,): the surface runs out of view there

    def uv(self, p: np.ndarray) -> np.ndarray:
        return to_plane_2d(np.atleast_2d(p), self.origin, self.normal)[0]

    def project(self, p: np.ndarray) -> np.ndarray:
        p = np.asarray(p, float)
        return p - ((p - self.origin) @ self.normal) * self.normal

    def footprint(self, pose: np.ndarray, margin_m: float = 0.0) -> Polygon:
        """A foot's sole at `pose` (4, 4), grown by `margin_m`, in this plane's coordinates."""
        c = pose[:3, 3]
        ex, ey = pose[:3, 0], pose[:3, 1]
        hl, hw = FOOT_LENGTH_M / 2 + margin_m, FOOT_WIDTH_M / 2 + margin_m
        corners = [
            c + sx * hl * ex + sy * hw * ey for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))
        ]
        return Polygon(to_plane_2d(np.array(corners), self.origin, self.normal))

    def foot_fits(self, pose: np.ndarray, margin_m: float = 0.01) -> bool:
        """True if a foot at `pose` (4, 4) lies inside the outline with `margin_m` to spare."""
        return bool(self.outline.contains(self.footprint(pose, margin_m)))

    def angle_to(self, other: Surface) -> float:
        return float(np.degrees(np.arccos(np.clip(abs(self.normal @ other.normal), 0.0, 1.0))))


def foot_pose(position: np.ndarray, x_axis: np.ndarray, normal: np.ndarray) -> np.ndarray:
    z = normal / np.linalg.norm(normal)
    x = x_axis - (x_axis @ z) * z
    x /= norm3(x)
    t = np.eye(4)
    t[:3, :3] = np.column_stack([x, cross3(z, x), z])
    t[:3, 3] = position
    return t


def surfaces_from_cloud(
    points: np.ndarray,
    camera_to_base: np.ndarray,
    seed: int = 0,
    voxel_m: float = 0.01,
    ransac: RansacConfig | None = None,
    intrinsics: tuple[float, float, float, float] | None = None,
    max_range_m: float | None = 2.0,
) -> list[Surface]:
    """Planar surfaces of a robot-frame cloud, largest first, normals toward the camera.

    Points farther than `max_range_m` from the camera are dropped first: nothing there is
    within a jump's reach, and their noise (centimetres at 3 m) breaks the plane fits.

    With the camera's `intrinsics`, a surface whose upper edge in the image (over more than
    10 cm) is the image border or the sensor's minimum range is marked open in that direction:
    it continues out of view.
    """
    from perception.cloud import PointCloud, voxel_downsample

    camera_position = camera_to_base[:3, 3]
    if max_range_m is not None:
        points = points[np.linalg.norm(points - camera_position, axis=1) <= max_range_m]
    cloud = voxel_downsample(PointCloud.from_array(points, "robot"), voxel_m)
    pts = cloud.points
    cfg = ransac or RansacConfig(distance_threshold_m=0.005, min_fraction=0.03, max_planes=4)
    out = []
    taken = np.zeros(len(pts), dtype=bool)
    rng_m = np.linalg.norm(pts - camera_position, axis=1)
    # the sensor's noise and disparity steps grow with range squared (ara_sim.xtion's model:
    # about 1.4 mm + 2.9 mm at 1 m): far points of a plane stray beyond the RANSAC band
    tolerance = np.maximum(cfg.distance_threshold_m, 0.0045 * rng_m**2 + 0.002)
    for plane in detect_planes(pts, cfg, seed=seed):
        n = plane.normal / np.linalg.norm(plane.normal)
        if n @ (camera_position - plane.centroid) < 0:
            n = -n
        near = (np.abs((pts - plane.centroid) @ n) < tolerance) & ~taken
        near[plane.inliers] = True
        taken |= near
        inl = pts[near]
        # 2 cm cells: far from the camera, grazing pixels land more than a voxel apart
        outline = outline_polygon(
            to_plane_2d(inl, plane.centroid, n), 2 * voxel_m, fill_neighbours=4
        )
        if outline.is_empty:
            continue
        # one plane may hold several separate pieces of steel (two flanges across a gap)
        xy = to_plane_2d(inl, plane.centroid, n)
        for piece in getattr(outline, "geoms", [outline]):
            if piece.area < 0.005:
                continue
            mine = shapely.contains_xy(piece.buffer(voxel_m), xy[:, 0], xy[:, 1])
            opening = None
            if intrinsics is not None and mine.sum() >= 3:
                opening = _open_direction(inl[mine], n, camera_to_base, intrinsics)
            out.append(Surface(n, plane.centroid.copy(), piece, int(mine.sum()), opening))
    return out


def _open_direction(
    inliers: np.ndarray,
    normal: np.ndarray,
    camera_to_base: np.ndarray,
    intrinsics: tuple[float, float, float, float],
    edge_px: float = 6.0,
    min_range_m: float = 0.45,
) -> np.ndarray | None:
    """In-plane direction toward the image's top if the surface is cut off there: by the
    image's top edge, or by the sensor's minimum range (too close to be seen)."""
    fx, fy, cx, cy = intrinsics
    rot, pos = camera_to_base[:3, :3], camera_to_base[:3, 3]
    cam = (inliers - pos) @ rot  # into the optical frame
    v = fy * cam[:, 1] / cam[:, 2] + cy
    upper = v < np.percentile(v, 10)
    top = inliers[(v < edge_px) | (upper & (cam[:, 2] < min_range_m + 0.02))]
    if len(top) < 2 or np.ptp(top, axis=0).max() < 0.10:
        return None
    up_img = rot @ np.array([0.0, -1.0, 0.0])  # image "up" in the base frame
    d = up_img - (up_img @ normal) * normal
    return d / np.linalg.norm(d) if np.linalg.norm(d) > 1e-6 else None


def split_base(surfaces: list[Surface], tol_m: float = 0.02) -> tuple[Surface, list[Surface]]:
    """The surface the robot stands on and the others.

    The base is the level surface through z = 0 that comes nearest the robot; a same-height
    surface farther ahead (across a gap) stays a candidate target. If the camera sees no such
    surface, the base is known only under the robot's own feet.
    """
    level = [
        k
        for k, s in enumerate(surfaces)
        if s.normal[2] > np.cos(np.radians(10)) and abs(s.origin[2]) < tol_m
    ]
    if level:

        def reach_back(k: int) -> float:
            return float(surfaces[k].outline.distance(shapely.Point(surfaces[k].uv(np.zeros(3)))))

        k = min(level, key=reach_back)
        return _gather_base(surfaces[k], surfaces[:k] + surfaces[k + 1 :], tol_m / 2)
    return Surface(np.array([0.0, 0.0, 1.0]), np.zeros(3), Polygon(), 0), list(surfaces)


def _gather_base(
    base: Surface, others: list[Surface], tol_m: float, touch_m: float = 0.03
) -> tuple[Surface, list[Surface]]:
    """The base with every other piece that lies in its plane and touches it merged in.

    A target plane a few degrees off the base and a few millimetres above it passes within the
    depth noise of the base's far end, and its RANSAC band takes that strip of the base (the
    first plane found keeps its points): a separate piece of the target's plane, level, at
    z = 0, adjoining the base. Left out, the robot would know its base ending short of the
    edge and could not drive up to it.
    """
    outline, rest = base.outline, []
    for s in others:
        ring = np.asarray(s.outline.exterior.coords)
        pts = from_plane_2d(ring, s.origin, s.normal)
        level = s.normal[2] > np.cos(np.radians(10)) and float(np.abs(pts[:, 2]).max()) <= tol_m
        piece = Polygon(to_plane_2d(pts, base.origin, base.normal)).buffer(0)
        if level and piece.distance(outline) <= touch_m:
            outline = outline.union(piece).buffer(touch_m).buffer(-touch_m)  # closed
        else:
            rest.append(s)
    if outline is base.outline:
        return base, others
    merged = Surface(base.normal, base.origin, outline, base.n_points, base.open_direction)
    return merged, rest


def extended(target: Surface, direction: np.ndarray, length_m: float) -> Surface:
    """The target assumed to continue `length_m` beyond view along an in-plane `direction`."""
    u, v = plane_basis(target.normal)
    shift = np.array([direction @ u, direction @ v])
    pieces = [
        shapely.affinity.translate(target.outline, *(shift * k * 0.05))
        for k in range(int(length_m / 0.05) + 1)
    ]
    return Surface(
        target.normal, target.origin, shapely.union_all(pieces).buffer(0), target.n_points, None
    )


def choose_target(
    others: list[Surface], path_half_width_m: float = 0.3, max_height_m: float = 0.2
) -> Surface | None:
    """The surface to jump to: the nearest one ahead on the robot's path, within reach height.

    Candidates must have steel ahead of the robot (x > 0) inside the strip |y| <= half width
    and come within `max_height_m` of the base plane there; the nearest along x on which a foot
    could fit wins (a sliver a foot cannot stand on, such as mixed pixels along an edge, loses
    to a real surface behind it; if no candidate can hold a foot, the nearest is returned and
    the planner refuses it as too small).
    """
    best, best_x = None, (True, np.inf)
    path = Polygon(
        [
            (0.0, -path_half_width_m),
            (5.0, -path_half_width_m),
            (5.0, path_half_width_m),
            (0.0, path_half_width_m),
        ]
    )
    for s in others:
        u, v = plane_basis(s.normal)
        # densified: a wall's outline may have no vertex inside the path strip at all
        ring = np.asarray(shapely.segmentize(s.outline, 0.02).exterior.coords)
        pts = s.origin + ring[:, :1] * u + ring[:, 1:2] * v
        on_path = Polygon(pts[:, :2]) if s.normal[2] > 0.3 else None
        if on_path is not None:
            hit = on_path.intersection(path)
            if hit.is_empty:
                continue
            near_x = float(np.asarray(hit.envelope.exterior.coords)[:, 0].min())
        else:  # a steep surface: its footprint on the floor is a line
            inside = pts[(np.abs(pts[:, 1]) <= path_half_width_m) & (pts[:, 0] > 0)]
            if len(inside) == 0:
                continue
            near_x = float(inside[:, 0].min())
        if float(pts[:, 2].min()) > max_height_m or float(pts[:, 2].max()) < -max_height_m:
            continue
        key = (not _could_hold_a_foot(s), near_x)
        if key < best_x:
            best, best_x = s, key
    return best


def _could_hold_a_foot(s: Surface) -> bool:
    """Whether the outline's minimum rotated rectangle is at least a foot in both directions."""
    rect = np.asarray(shapely.minimum_rotated_rectangle(s.outline).exterior.coords)[:4]
    sides = sorted(np.linalg.norm(np.roll(rect, -1, axis=0) - rect, axis=1))
    return sides[0] >= FOOT_WIDTH_M and sides[-1] >= FOOT_LENGTH_M
