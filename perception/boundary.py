"""Algorithm 1 of the thesis (non-convex boundary by slicing), and the ordered outline it lacks.

`slice_boundary` is Algorithm 1 as the thesis gives it: slice the planar cloud along x, y and z
with slices of width alpha_s and keep the two farthest points of each slice. Departures: the
farthest pair of a slice is searched among the slice's extreme points in 16 directions (where
the farthest pair of a set lies, on its hull) instead of all pairs, which is exact for the
rectangular slices of a plate and O(k) instead of O(k^2); slices are rounded to a partition
(each point in the one slice whose centre is nearest), all of them at once.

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

import math

import numpy as np
import shapely
from scipy import ndimage
from shapely.geometry import MultiPolygon, Polygon

from perception.cloud import as_points, raster_shape
from perception.errors import InputError


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """`np.cross` of two 3-vectors, the same products and differences in the same order (so
    the same bits) without its general machinery, which costs twenty times the arithmetic."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def norm3(a: np.ndarray) -> float:
    """`np.linalg.norm` of a contiguous float vector: its own `sqrt(a.dot(a))`, minus its checks."""
    return math.sqrt(a.dot(a))


def plane_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two in-plane unit axes (u, v) with u x v = normal; u is x projected on the plane when
    the plane is not perpendicular to x, so a horizontal plane keeps (x, y) as (u, v)."""
    n = np.asarray(normal, dtype=np.float64)
    n = n / norm3(n)
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = helper - (helper @ n) * n
    u /= norm3(u)
    return u, cross3(n, u)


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
    angles = np.linspace(0.0, np.pi, 8, endpoint=False)
    dirs2 = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    found: list[np.ndarray] = []
    for axis in range(3):
        c = pts[:, axis]
        d_min, d_max = float(c.min()), float(c.max())
        # slice i (i >= 1) is centred at d_min + i * alpha_s and spans +- alpha_s / 2
        slot = np.floor((c - d_min) / alpha_s + 0.5).astype(np.int64)
        keep = slot >= 1 if d_max - d_min >= alpha_s else np.ones(len(c), dtype=bool)
        if keep.sum() < 2:
            continue
        order = np.flatnonzero(keep)[np.argsort(slot[keep], kind="stable")]
        sl = slot[order]
        starts = np.flatnonzero(np.r_[True, sl[1:] != sl[:-1]])
        group = np.repeat(np.arange(starts.size), np.diff(np.r_[starts, sl.size]))
        others = [k for k in range(3) if k != axis]
        proj = pts[order][:, others] @ dirs2.T
        cand = []
        for sign in (1.0, -1.0):
            for j in range(len(angles)):
                v = sign * proj[:, j]
                best = np.maximum.reduceat(v, starts)
                hit = np.flatnonzero(v == best[group])
                g = group[hit]
                cand.append(order[hit[np.r_[True, g[1:] != g[:-1]]]])
        cand_idx = np.stack(cand, axis=1)  # (slices, 16) point indices
        cp = pts[cand_idx]
        dist = np.linalg.norm(cp[:, :, None, :] - cp[:, None, :, :], axis=3)
        flat = dist.reshape(len(cp), -1).argmax(axis=1)
        ia, ib = np.unravel_index(flat, dist.shape[1:])
        two = np.flatnonzero(np.diff(np.r_[starts, sl.size]) >= 2)
        rows = np.arange(len(cp))[two]
        found.append(cp[rows, ia[two]])
        found.append(cp[rows, ib[two]])
    if not found:
        return np.empty((0, 3))
    return np.unique(np.concatenate(found), axis=0)


def outline_polygon(
    points_xy: np.ndarray,
    cell_m: float = 0.005,
    close_cells: int = 0,
    min_hole_cells: int = 4,
    shrink_m: float | None = None,
    fill_neighbours: int = 5,
    fill_passes: int | None = None,
) -> Polygon | MultiPolygon:
    """Ordered outline (with holes) of 2-D samples `points_xy` (N, 2) [m] of a planar surface.

    `close_cells` rounds of morphological closing (for sparse clouds, at the price of rounded
    inner corners), then `fill_passes` rounds (default: one without closing, none with it)
    filling empty cells with `fill_neighbours` or more occupied neighbours; holes of fewer than
    `min_hole_cells` cells (sampling dropouts) are filled; the outline is shrunk by `shrink_m`
    [m] (default: half a cell after closing, else
    none). Empty Polygon for fewer than 3 points.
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
    pad = close_cells + 2
    lo = ij.min(axis=0) - pad
    shape = raster_shape(ij.max(axis=0) - lo + pad + 1, cell_m)
    grid = np.zeros(shape, dtype=bool)
    grid[ij[:, 0] - lo[0], ij[:, 1] - lo[1]] = True
    if close_cells > 0:  # morphological closing: bridges gaps, rounds inner corners
        grid = ndimage.binary_closing(grid, structure=np.ones((3, 3), bool), iterations=close_cells)
    kernel = np.ones((3, 3), dtype=np.int16)
    kernel[1, 1] = 0
    if fill_passes is None:
        fill_passes = 0 if close_cells > 0 else 1
    for _ in range(fill_passes):  # fill pits between samples
        grid |= ndimage.convolve(grid.astype(np.int16), kernel, mode="constant") >= fill_neighbours
    holes, n_holes = ndimage.label(~grid)
    if n_holes > 1:
        sizes = np.bincount(holes.ravel())
        outside = holes[0, 0]
        small = np.flatnonzero(sizes < min_hole_cells)
        small = small[(small != 0) & (small != outside)]
        grid |= np.isin(holes, small)
    poly = _raster_to_polygon(grid, lo, cell_m)
    if shrink_m is None:  # closing grows the raster past the samples by about half a cell
        shrink_m = cell_m / 2 if close_cells > 0 else 0.0
    if poly.is_empty or shrink_m == 0:
        return poly
    return poly.buffer(-shrink_m, join_style="mitre")


def _raster_to_polygon(grid: np.ndarray, lo: np.ndarray, cell_m: float) -> Polygon | MultiPolygon:
    """Union of the row runs of an occupancy grid (axis 0 = x, axis 1 = y) as a polygon."""
    padded = np.zeros((grid.shape[0], grid.shape[1] + 2), dtype=np.int8)
    padded[:, 1:-1] = grid
    diff = np.diff(padded, axis=1)
    rows, c0 = np.nonzero(diff == 1)
    _, c1 = np.nonzero(diff == -1)
    if rows.size == 0:
        return Polygon()
    # merge runs with the same span in consecutive rows into one rectangle
    order = np.lexsort((rows, c1, c0))
    rows, c0, c1 = rows[order], c0[order], c1[order]
    new = np.r_[True, (c0[1:] != c0[:-1]) | (c1[1:] != c1[:-1]) | (rows[1:] != rows[:-1] + 1)]
    first = np.flatnonzero(new)
    last = np.r_[first[1:] - 1, rows.size - 1]
    x0 = (rows[first] + lo[0]) * cell_m
    x1 = (rows[last] + 1 + lo[0]) * cell_m
    boxes = shapely.box(x0, (c0[first] + lo[1]) * cell_m, x1, (c1[first] + lo[1]) * cell_m)
    merged = shapely.union_all(boxes, grid_size=cell_m / 64)
    return shapely.simplify(merged, cell_m / 100)
