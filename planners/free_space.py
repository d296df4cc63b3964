"""Free configuration space on steel: Algorithm 6 of the thesis (point inside boundary check).

A configuration (x, y, yaw) is free when the robot's whole footprint (both feet, all wheels)
lies on steel. Two modes:

- `faithful`: the thesis's centre-closest-points test. A point P is inside a boundary b with
  centre C if |PC| < |MC| for one of the `closest_m` boundary points M nearest to P, tried on the
  `neighbours_n` boundaries whose centres are nearest to P. Departure: the lab's code tested only
  the first projected footprint corner; here every projected point (foot corners, points along
  the foot edges, wheels) must pass.
- `robust` (default): exact even-odd ray crossing on the ordered outline rings (exterior and
  holes); a configuration is free when each foot's centre is on steel and no outline segment
  cuts into the foot (a Liang-Barsky clip in the foot's frame), so the whole foot rectangle is
  on steel, not just sample points (wheels reaching past the feet are tested as points).
  Departure: the thesis has no ordered outline; perception's Algorithm 1 (boundary) gives one.

Without per-cluster `regions`, the faithful mode uses the whole outline as one boundary.
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import StrEnum

import numpy as np
from scipy.spatial import cKDTree
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

from planners.errors import FreeSpaceError, MotionPlanError
from planners.footprint import Footprint, to_world


class Mode(StrEnum):
    ROBUST = "robust"
    FAITHFUL = "faithful"


def as_polygon(outline: object) -> Polygon | MultiPolygon:
    """A shapely (Multi)Polygon from a polygon or an (M, 2)/(M, 3) vertex array; validated."""
    if isinstance(outline, BaseGeometry):
        poly = outline
    else:
        pts = np.asarray(outline, float)
        if pts.ndim != 2 or pts.shape[0] < 3 or pts.shape[1] not in (2, 3):
            raise FreeSpaceError(f"outline must be an (M >= 3, 2) vertex array, got {pts.shape}")
        poly = Polygon(pts[:, :2])
    if not isinstance(poly, Polygon | MultiPolygon) or poly.is_empty or poly.area <= 0:
        raise FreeSpaceError("outline is empty or not a polygon")
    if not poly.is_valid:
        raise FreeSpaceError("outline polygon is invalid (self-intersecting ring)")
    return poly


def _rings(poly: Polygon | MultiPolygon) -> np.ndarray:
    """All boundary segments as an (S, 2, 2) array of (start, end) points."""
    parts = poly.geoms if isinstance(poly, MultiPolygon) else [poly]
    segs = []
    for part in parts:
        for ring in [part.exterior, *part.interiors]:
            xy = np.asarray(ring.coords)[:, :2]
            segs.append(np.stack([xy[:-1], xy[1:]], axis=1))
    return np.concatenate(segs)


class FreeSpace:
    """Point and configuration queries against a steel outline (see module docstring).

    outline: shapely (Multi)Polygon or (M, 2) vertex array, world frame, metres.
    regions: faithful mode only, per-cluster boundaries (polygons or (k, 2) boundary points).
    """

    def __init__(
        self,
        outline: object,
        mode: str | Mode = Mode.ROBUST,
        footprint: Footprint | None = None,
        regions: Sequence[object] | None = None,
        neighbours_n: int = 2,
        closest_m: int = 3,
        boundary_spacing_m: float = 0.01,
        edge_points: int = 3,
    ):
        try:
            self.mode = Mode(mode)
        except ValueError:
            raise FreeSpaceError(f"unknown mode {mode!r} (robust or faithful)") from None
        self.polygon = as_polygon(outline)
        self.footprint = footprint or Footprint()
        self.bounds = tuple(float(b) for b in self.polygon.bounds)
        segs = _rings(self.polygon)
        self._a, self._b = segs[:, 0], segs[:, 1]
        self._local = self.footprint.points(edge_points)
        self._feet = self.footprint.foot_centres
        self._anchors = np.concatenate([self._feet, _outside_feet(self.footprint)])
        if self.mode is Mode.FAITHFUL:
            shapes = list(regions) if regions is not None else [self.polygon]
            boundaries = [_boundary_points(r, boundary_spacing_m) for r in shapes]
            self._centres = np.array([b.mean(axis=0) for b in boundaries])
            self._trees = [cKDTree(b) for b in boundaries]
            self._n = max(1, min(neighbours_n, len(boundaries)))
            self._m = max(1, closest_m)

    def contains_points(self, xy: np.ndarray) -> np.ndarray:
        """Shape (N,) bool: which points (N, 2) are on steel."""
        xy = np.asarray(xy, float).reshape(-1, 2)
        if self.mode is Mode.FAITHFUL:
            return self._centre_closest(xy)
        return self._crossing(xy)

    def contains_point(self, x: float, y: float) -> bool:
        return bool(self.contains_points(np.array([[x, y]]))[0])

    def valid_poses(self, poses: np.ndarray) -> np.ndarray:
        """Shape (N,) bool: which poses (N, 3) = (x, y, yaw) keep the whole footprint on steel."""
        poses = np.atleast_2d(np.asarray(poses, float))
        if poses.shape[-1] != 3 or not np.isfinite(poses).all():
            raise MotionPlanError(f"poses must be finite (N, 3) (x, y, yaw), got {poses.shape}")
        if self.mode is Mode.FAITHFUL:
            pts = to_world(self._local, poses)
            return self._centre_closest(pts.reshape(-1, 2)).reshape(pts.shape[:2]).all(axis=1)
        # A foot is on steel iff its centre is and no outline segment cuts into it; wheels
        # reaching past the feet are checked as points.
        pts = to_world(self._anchors, poses)
        ok = self._crossing(pts.reshape(-1, 2)).reshape(pts.shape[:2]).all(axis=1)
        if ok.any():
            ok[ok] = ~self._cuts_feet(poses[ok])
        return ok

    def valid_pose(self, x: float, y: float, yaw: float) -> bool:
        return bool(self.valid_poses(np.array([[x, y, yaw]]))[0])

    def _crossing(self, xy: np.ndarray) -> np.ndarray:
        ax, ay = self._a[:, 0], self._a[:, 1]
        bx, by = self._b[:, 0], self._b[:, 1]
        px, py = xy[:, None, 0], xy[:, None, 1]
        straddle = (ay > py) != (by > py)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_cross = ax + (py - ay) * (bx - ax) / (by - ay)
        return (np.count_nonzero(straddle & (px < x_cross), axis=1) % 2) == 1

    def _cuts_feet(self, poses: np.ndarray) -> np.ndarray:
        """Shape (N,) bool: does any outline segment pass through the inside of either foot."""
        hx, hy = self.footprint.half_extents
        h = np.array([hx - 1e-9, hy - 1e-9])[None, None, :, None]
        c, s = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
        ends = []
        for p in (self._a, self._b):  # segment ends in the robot frame, then in each foot's
            dx, dy = p[None, :, 0] - poses[:, :1], p[None, :, 1] - poses[:, 1:2]
            xy = np.stack([c * dx + s * dy, c * dy - s * dx], axis=1)  # (N, 2, S)
            ends.append(xy[:, None] - self._feet[None, :, :, None])  # (N, feet, 2, S)
        p0, d = ends[0], ends[1] - ends[0]
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (-h - p0) / d, (h - p0) / d
        moving = d != 0
        lo = np.where(moving, np.minimum(t1, t2), -np.inf).max(axis=2).clip(min=0.0)
        hi = np.where(moving, np.maximum(t1, t2), np.where(np.abs(p0) < h, np.inf, -np.inf))
        hi = hi.min(axis=2).clip(max=1.0)
        return (lo < hi).any(axis=(1, 2))

    def _centre_closest(self, xy: np.ndarray) -> np.ndarray:
        d_centres = np.linalg.norm(xy[:, None, :] - self._centres[None], axis=2)
        nearest = np.argsort(d_centres, axis=1)[:, : self._n]
        inside = np.zeros(xy.shape[0], bool)
        for k, tree in enumerate(self._trees):
            rows = np.flatnonzero((nearest == k).any(axis=1))
            if rows.size == 0:
                continue
            _, idx = tree.query(xy[rows], k=self._m)
            idx = np.asarray(idx).reshape(rows.size, -1)
            d_boundary = np.linalg.norm(tree.data[idx] - self._centres[k], axis=2)
            inside[rows] |= (d_centres[rows, k][:, None] < d_boundary).any(axis=1)
        return inside


def _outside_feet(fp: Footprint) -> np.ndarray:
    """Wheel contact points (with their radius) not inside a foot rectangle: (k, 2)."""
    hx, hy = fp.half_extents
    rel = np.abs(fp.wheels[:, None, :] - fp.foot_centres[None])
    inside = (rel[..., 0] + fp.wheel_radius_m <= hx) & (rel[..., 1] + fp.wheel_radius_m <= hy)
    return fp.wheels[~inside.any(axis=1)]


def _boundary_points(region: object, spacing: float) -> np.ndarray:
    """Boundary points of one cluster: given (k, 2) points, or sampled along a polygon's rings."""
    if isinstance(region, BaseGeometry):
        boundary = region.boundary
        n = max(8, int(np.ceil(boundary.length / spacing)))
        pts = [
            boundary.interpolate(d).coords[0][:2]
            for d in np.linspace(0, boundary.length, n, endpoint=False)
        ]
        return np.asarray(pts, float)
    pts = np.asarray(region, float)
    if pts.ndim != 2 or pts.shape[0] < 3 or pts.shape[1] < 2:
        raise FreeSpaceError(f"region boundary must be (k >= 3, 2) points, got {pts.shape}")
    if pts.shape[0] > 3 and np.allclose(pts[0, :2], pts[-1, :2]):
        pts = pts[:-1]
    return pts[:, :2]
