"""Algorithm 1 of the thesis (non-convex boundary by slicing), and the ordered outline it lacks.

`slice_boundary` is Algorithm 1 as the thesis gives it: slice the planar cloud along x, y and z
with slices of width alpha_s and keep the two farthest points of each slice. Departure: the
farthest pair of a slice is searched among the slice's extreme points in 16 directions (where
the farthest pair of a set lies, on its hull) instead of all pairs, which is exact for the
rectangular slices of a plate and O(k) instead of O(k^2).

The slices' extreme points cannot see a hole or a notch that does not reach a slice's ends, and
they are an unordered set, so the area check cannot use them to decide whether a foot overhangs.
`outline_polygon` is the addition that makes the area check safe: an occupancy raster of the
plane's inliers in the plane's own 2-D coordinates (cell = voxel size), its empty cells with
five or more occupied neighbours filled (gaps between samples; a notch's inner corner gains at
most one cell), and traced into a polygon with holes. A cell reaches up to one cell past the
last sample, and a depth camera loses the samples nearest an edge, so the outline
lies within about a cell of the true edge either way (`shrink_m` trades area for margin). Holes
and notches wider than about two cells survive; the outline is ordered (shapely rings).
"""

from __future__ import annotations

import numpy as np
import shapely
from scipy import ndimage
from shapely.geometry import MultiPolygon, Polygon

from perception.cloud import as_points
from perception.errors import InputError


def plane_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two in-plane unit axes (u, v) with u x v = normal; u is x projected on the plane when
    the plane is not perpendicular to x, so a horizontal plane keeps (x, y) as (u, v)."""
    n = np.asarray(normal, dtype=np.float64)
    n = n / np.linalg.norm(n)
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = helper - (helper @ n) * n
    u /= np.linalg.norm(u)
    return u, np.cross(n, u)


def to_plane_2d(points: np.ndarray, origin: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """In-plane coordinates (N, 2) [m] of `points` (N, 3) about `origin`."""
    u, v = plane_basis(normal)
    d = np.asarray(points, dtype=np.float64) - np.asarray(origin, dtype=np.float64)
    return np.stack([d @ u, d @ v], axis=1)


def from_plane_2d(xy: np.ndarray, origin: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Points (N, 3) on the plane from in-plane coordinates (N, 2)."""
    u, v = plane_basis(normal)
    xy = np.atleast_2d(np.asarray(xy, dtype=np.float64))
    return np.asarray(origin, dtype=np.float64) + xy[:, :1] * u + xy[:, 1:2] * v


def slice_boundary(points: np.ndarray, alpha_s: float = 0.01) -> np.ndarray:
    """Algorithm 1: boundary points B_s (M, 3) of a planar cloud, slices of width alpha_s [m]."""
    pts = as_points(points)
    if pts.shape[0] < 3 or not np.isfinite(pts).all():
        raise InputError("boundary estimation needs at least 3 finite points")
    if not alpha_s > 0:
        raise InputError(f"slice width alpha_s must be positive, got {alpha_s}")
    angles = np.linspace(0.0, np.pi, 16, endpoint=False)
    dirs2 = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    found: list[np.ndarray] = []
    for axis in range(3):
        order = np.argsort(pts[:, axis], kind="stable")
        sorted_pts = pts[order]
        c = sorted_pts[:, axis]
        d_min, d_max = float(c[0]), float(c[-1])
        others = [k for k in range(3) if k != axis]
        n_slices = max(1, int(np.ceil((d_max - d_min) / alpha_s)))
        centres = np.minimum(d_min + alpha_s * np.arange(1, n_slices + 1), d_max)
        starts = np.searchsorted(c, centres - alpha_s / 2, side="left")
        stops = np.searchsorted(c, centres + alpha_s / 2, side="right")
        for a0, a1 in zip(starts, stops, strict=True):
            if a1 - a0 < 2:
                continue
            members = sorted_pts[a0:a1]
            proj = members[:, others] @ dirs2.T
            cand = members[np.concatenate([proj.argmin(0), proj.argmax(0)])]
            dist = np.linalg.norm(cand[:, None, :] - cand[None, :, :], axis=2)
            a, b = np.unravel_index(np.argmax(dist), dist.shape)
            found.extend([cand[a], cand[b]])
    if not found:
        return np.empty((0, 3))
    return np.unique(np.asarray(found), axis=0)


def outline_polygon(
    points_xy: np.ndarray,
    cell_m: float = 0.005,
    close_cells: int = 1,
    min_hole_cells: int = 4,
    shrink_m: float = 0.0,
    fill_neighbours: int = 5,
) -> Polygon | MultiPolygon:
    """Ordered outline (with holes) of 2-D samples `points_xy` (N, 2) [m] of a planar surface.

    Holes of fewer than `min_hole_cells` cells (sampling dropouts) are filled; the outline is
    shrunk by `shrink_m` [m]. Returns an empty Polygon for fewer than 3 points.
    """
    xy = np.asarray(points_xy, dtype=np.float64)
    if xy.ndim != 2 or xy.shape[1] != 2:
        raise InputError(f"points_xy must have shape (N, 2), got {xy.shape}")
    if not cell_m > 0:
        raise InputError(f"cell size must be positive, got {cell_m}")
    xy = xy[np.isfinite(xy).all(axis=1)]
    if xy.shape[0] < 3:
        return Polygon()
    ij = np.floor(xy / cell_m).astype(np.int64)
    pad = close_cells + 1
    lo = ij.min(axis=0) - pad
    shape = tuple(ij.max(axis=0) - lo + pad + 1)
    grid = np.zeros(shape, dtype=bool)
    grid[ij[:, 0] - lo[0], ij[:, 1] - lo[1]] = True
    kernel = np.ones((3, 3), dtype=np.int16)
    kernel[1, 1] = 0
    for _ in range(close_cells):  # fill pits between samples
        grid |= ndimage.convolve(grid.astype(np.int16), kernel, mode="constant") >= fill_neighbours
    holes, n_holes = ndimage.label(~grid)
    if n_holes > 1:
        sizes = np.bincount(holes.ravel())
        outside = holes[0, 0]
        small = np.flatnonzero(sizes < min_hole_cells)
        small = small[(small != 0) & (small != outside)]
        grid |= np.isin(holes, small)
    poly = _raster_to_polygon(grid, lo, cell_m)
    if poly.is_empty or shrink_m == 0:
        return poly
    return poly.buffer(-shrink_m, join_style="mitre")


def _raster_to_polygon(grid: np.ndarray, lo: np.ndarray, cell_m: float) -> Polygon | MultiPolygon:
    """Union of the row runs of an occupancy grid (axis 0 = x, axis 1 = y) as a polygon."""
    padded = np.zeros((grid.shape[0], grid.shape[1] + 2), dtype=np.int8)
    padded[:, 1:-1] = grid
    diff = np.diff(padded, axis=1)
    rows_s, cols_s = np.nonzero(diff == 1)
    rows_e, cols_e = np.nonzero(diff == -1)
    if rows_s.size == 0:
        return Polygon()
    x0 = (rows_s + lo[0]) * cell_m
    boxes = shapely.box(x0, (cols_s + lo[1]) * cell_m, x0 + cell_m, (cols_e + lo[1]) * cell_m)
    merged = shapely.union_all(boxes, grid_size=cell_m / 64)
    return shapely.simplify(merged, cell_m / 100)
