"""Candidate bar strips for the improved mode of Algorithm 3 (`perception.bar_strips`).

A `Strip` is a fitted bar: a centre line, a width and an extent along it. Candidates come from
the ridge of the occupancy raster's distance transform (RANSAC lines, half-width = ridge value),
from pairs of long, parallel, facing outline edges, and from single long edges with the steel's
width measured inward; each candidate's extent is the run of slices, grown from its core, that
hold steel across its width. The small geometry helpers here (points in a strip, fill, extent)
are shared with the selection in `bar_strips`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from scipy import ndimage
from shapely.geometry import Polygon

from perception.boundary import outline_polygon
from perception.cloud import raster_shape


@dataclass(frozen=True)
class Strip:
    """A fitted bar: centre-line point (2,), unit direction (2,), width and extent along it [m]."""

    point: np.ndarray
    direction: np.ndarray
    width_m: float
    s0_m: float
    s1_m: float

    @property
    def normal(self) -> np.ndarray:
        return np.array([-self.direction[1], self.direction[0]])

    def polygon(self, pad_m: float = 0.0) -> Polygon:
        d, n = self.direction, self.normal
        h = self.width_m / 2 + pad_m
        a, b = self.point + d * (self.s0_m - pad_m), self.point + d * (self.s1_m + pad_m)
        return Polygon([a - n * h, b - n * h, b + n * h, a + n * h])


def estimate_width(xy: np.ndarray, cell_m: float) -> float:
    """Typical bar width [m] of a structure cloud: twice the ridge of its distance transform."""
    ij = np.floor((xy - xy.min(axis=0)) / cell_m).astype(np.int64) + 2
    grid = np.zeros(raster_shape(ij.max(axis=0) + 3, cell_m), dtype=bool)
    grid[ij[:, 0], ij[:, 1]] = True
    grid = ndimage.binary_closing(grid, structure=np.ones((3, 3), bool))
    edt = ndimage.distance_transform_edt(grid) * cell_m
    ridge = grid & (edt >= ndimage.maximum_filter(edt, size=3)) & (edt > cell_m)
    values = edt[ridge] if ridge.any() else edt[grid]
    return float(max(2.0 * np.percentile(values, 75) - cell_m, 3 * cell_m))


def edge_strips(xy: np.ndarray, w: float, cell: float) -> list[Strip]:
    """Strips between pairs of long, parallel, facing edges of the structure's outline."""
    outline = outline_polygon(xy, cell).simplify(1.5 * cell)
    rings = []
    for poly in getattr(outline, "geoms", [outline]):
        if not poly.is_empty:
            rings += [np.asarray(poly.exterior.coords)] + [
                np.asarray(r.coords) for r in poly.interiors
            ]
    segs = [
        (a, b)
        for r in rings
        for a, b in zip(r[:-1], r[1:], strict=True)
        if np.linalg.norm(b - a) >= max(0.5 * w, 4 * cell)
    ]
    out = []
    for i, (a1, b1) in enumerate(segs):
        d1 = (b1 - a1) / np.linalg.norm(b1 - a1)
        n1 = np.array([-d1[1], d1[0]])
        for a2, b2 in segs[i + 1 :]:
            d2 = (b2 - a2) / np.linalg.norm(b2 - a2)
            if abs(d1[0] * d2[1] - d1[1] * d2[0]) > np.sin(np.radians(6)):
                continue
            dist = float(((a2 + b2) / 2 - a1) @ n1)
            if not 3 * cell <= abs(dist) <= 2 * w:
                continue
            s1 = np.sort([0.0, float((b1 - a1) @ d1)])
            s2 = np.sort([float((a2 - a1) @ d1), float((b2 - a1) @ d1)])
            if min(s1[1], s2[1]) - max(s1[0], s2[0]) < 0.5 * w:
                continue
            d = d1 if d1 @ d2 > 0 else d1  # both edges lie along d1 within 6 degrees
            centre = a1 + n1 * dist / 2
            lo, hi = min(s1[0], s2[0]), max(s1[1], s2[1])
            width = abs(dist)
            s0, s1_ = along_extent(xy, centre, d, width, cell)
            s0, s1_ = max(s0, lo - 2 * width), min(s1_, hi + 2 * width)
            if s1_ - s0 >= width / 2:
                out.append(Strip(centre, d, width, float(s0), float(s1_)))
    return out


def side_strips(xy: np.ndarray, w: float, cell: float) -> list[Strip]:
    """Strips along single long, straight edges of the outline, as wide as the steel measured
    inward across the edge (the lower quartile along it: where another bar joins, the steel
    runs on). A bar meeting others at shallow angles may show only one long side."""
    outline = outline_polygon(xy, cell).simplify(1.5 * cell)
    origin = xy.min(axis=0) - 2 * cell
    ij = np.floor((xy - origin) / cell).astype(np.int64)
    grid = np.zeros(raster_shape(ij.max(axis=0) + 3, cell), dtype=bool)
    grid[ij[:, 0], ij[:, 1]] = True
    grid = ndimage.binary_closing(grid, structure=np.ones((3, 3), bool))
    steps = np.arange(1, int(2.5 * w / (0.5 * cell)) + 1) * 0.5 * cell
    out = []
    for poly in getattr(outline, "geoms", [outline]):
        if poly.is_empty:
            continue
        ring = np.asarray(shapely.geometry.polygon.orient(poly, 1.0).exterior.coords)
        for a, b in zip(ring[:-1], ring[1:], strict=True):
            length = float(np.linalg.norm(b - a))
            if length < max(w, 4 * cell):
                continue
            d = (b - a) / length
            n_in = np.array([-d[1], d[0]])  # counter-clockwise ring: the inside is on the left
            u = np.linspace(0.15, 0.85, max(3, int(0.7 * length / cell)))
            base = a + np.outer(u * length, d) + n_in * 0.5 * cell
            pts = base[:, None, :] + steps[None, :, None] * n_in
            k = np.floor((pts - origin) / cell).astype(np.int64)
            ok = (k >= 0).all(axis=2) & (k[..., 0] < grid.shape[0]) & (k[..., 1] < grid.shape[1])
            occ = np.zeros(ok.shape, dtype=bool)
            occ[ok] = grid[k[ok][:, 0], k[ok][:, 1]]
            run = np.where(occ.all(axis=1), steps.size, np.argmin(occ, axis=1))
            width = float(np.percentile(run, 25)) * 0.5 * cell
            if not 3 * cell <= width <= 2 * w:
                continue
            centre = a + n_in * width / 2
            s0, s1 = along_extent(xy, centre, d, width, cell)
            f0, f1 = full_run(xy, centre, d, width, cell, 0.15 * length, 0.85 * length)
            s0, s1 = max(s0, f0), min(s1, f1)
            if s1 - s0 >= width / 2:
                out.append(Strip(centre, d, width, float(s0), float(s1)))
    return out


def ridge(xy: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Centres (M, 2) and distance-to-edge values (M,) [m] of the distance transform's ridge:
    occupied cells not lower than any of their 8 neighbours, the centre lines of the bars."""
    origin = xy.min(axis=0) - 2 * cell
    ij = np.floor((xy - origin) / cell).astype(np.int64)
    grid = np.zeros(raster_shape(ij.max(axis=0) + 3, cell), dtype=bool)
    grid[ij[:, 0], ij[:, 1]] = True
    grid = ndimage.binary_closing(grid, structure=np.ones((3, 3), bool))
    edt = ndimage.distance_transform_edt(grid) * cell
    ridge = grid & (edt >= ndimage.maximum_filter(edt, size=3) - 0.5 * cell) & (edt > 1.5 * cell)
    cells = np.argwhere(ridge)
    return origin + (cells + 0.5) * cell, edt[ridge]


def ridge_line(pts, half_w, free, cell, rng, k) -> np.ndarray:
    """Indices of the free ridge points on the line that holds most of them (RANSAC); ridge
    points whose half-width is off the line's median (bent by a junction) are dropped."""
    idx = np.flatnonzero(free)
    p = pts[idx]
    a = p[rng.integers(0, len(p), k)]
    b = p[rng.integers(0, len(p), k)]
    d = b - a
    length = np.linalg.norm(d, axis=1)
    ok = length >= 3 * cell
    if not ok.any():
        return np.empty(0, dtype=int)
    d, a = d[ok] / length[ok, None], a[ok]
    n = np.stack([-d[:, 1], d[:, 0]], axis=1)
    dist = np.abs(p @ n.T - np.einsum("ij,ij->i", a, n))
    best = int(np.argmax((dist <= 1.5 * cell).sum(axis=0)))
    inl = dist[:, best] <= 1.5 * cell
    for _ in range(2):
        if inl.sum() < 2:
            break
        inl &= np.abs(half_w[idx] - np.median(half_w[idx][inl])) <= cell
        if inl.sum() < 2:
            break
        q = p[inl]
        c = q.mean(axis=0)
        axis = np.linalg.svd(q - c, full_matrices=False)[2][0]
        nn = np.array([-axis[1], axis[0]])
        inl = np.abs((p - c) @ nn) <= 1.5 * cell
    return idx[inl]


def fit_strip(xy: np.ndarray, centres: np.ndarray, half_w: np.ndarray, cell: float) -> Strip | None:
    """The strip through ridge points `centres` (M, 2) with half-widths `half_w` (M,)."""
    if len(centres) < 2:
        return None
    c = centres.mean(axis=0)
    d = np.linalg.svd(centres - c, full_matrices=False)[2][0]
    width = float(2 * np.median(half_w) - cell)
    ridge_s = (centres - c) @ d
    for _ in range(3):  # refine the axis on the points beside the ridge (clear of junctions)
        rel = xy - c
        along = rel @ d
        near = (
            (np.abs(rel @ np.array([-d[1], d[0]])) <= 0.75 * width)
            & (along >= ridge_s.min())
            & (along <= ridge_s.max())
        )
        if near.sum() < 10:
            break
        c_new = xy[near].mean(axis=0)
        d_new = np.linalg.svd(xy[near] - c_new, full_matrices=False)[2][0]
        d = d_new if d_new @ d >= 0 else -d_new
        c = c_new
        ridge_s = (centres - c) @ d
    s0, s1 = along_extent(xy, c, d, width, cell)
    f0, f1 = full_run(xy, c, d, width, cell, float(ridge_s.min()), float(ridge_s.max()))
    s0, s1 = max(s0, f0), min(s1, f1)
    if s1 - s0 < width / 2:
        return None
    return Strip(c, d, width, s0, s1)


def full_run(xy, p, d, width, cell, core0, core1) -> tuple[float, float]:
    """The run along a strip, grown out of its core [core0, core1], of slices that hold steel
    across the middle of its width: a bar is full across to its ends and through the junctions
    it passes, while another bar it meets at an angle fills its slices only right at the
    junction."""
    n = np.array([-d[1], d[0]])
    rel = xy - p
    s, t = rel @ d, rel @ n
    lanes = max(1, int(0.8 * width / cell))
    near = np.abs(t) < lanes * cell / 2
    if not near.any():
        return core0, core1
    lo = float(s[near].min())
    k = np.floor((s[near] - lo) / cell).astype(np.int64)
    j = np.floor((t[near] + lanes * cell / 2) / cell).astype(np.int64)
    uniq = np.unique(k * (lanes + 1) + j)
    occupied = np.bincount(uniq // (lanes + 1), minlength=int(k.max()) + 1)
    full = occupied >= 0.75 * lanes
    full |= np.r_[False, full[:-2] & full[2:], False] if full.size > 2 else full  # a dropout
    a = int(np.clip(np.floor((core0 - lo) / cell), 0, full.size - 1))
    b = int(np.clip(np.floor((core1 - lo) / cell), 0, full.size - 1))
    while a > 0 and full[a - 1]:
        a -= 1
    while b < full.size - 1 and full[b + 1]:
        b += 1
    return lo + a * cell, lo + (b + 1) * cell


def fill(xy: np.ndarray, strip: Strip, cell: float) -> float:
    """Fraction of the strip's cells that hold points."""
    inside = xy[in_strip(xy, strip, 0.0)]
    if len(inside) == 0:
        return 0.0
    rel = inside - strip.point
    s = np.floor((rel @ strip.direction - strip.s0_m) / cell).astype(np.int64)
    t = np.floor((rel @ strip.normal + strip.width_m / 2) / cell).astype(np.int64)
    n_cells = max(1.0, np.ceil((strip.s1_m - strip.s0_m) / cell) * np.ceil(strip.width_m / cell))
    return len(np.unique(s * 100003 + t)) / n_cells


def occupied_area(xy: np.ndarray, cell_m: float) -> float:
    ij = np.floor((xy - xy.min(axis=0)) / cell_m).astype(np.int64)
    return float(len(np.unique(ij[:, 0] * (ij[:, 1].max() + 1) + ij[:, 1]))) * cell_m**2


def in_strip(pts: np.ndarray, strip: Strip, tol: float) -> np.ndarray:
    rel = pts - strip.point
    s, t = rel @ strip.direction, rel @ strip.normal
    half = strip.width_m / 2 + tol
    return (np.abs(t) <= half) & (s >= strip.s0_m - tol) & (s <= strip.s1_m + tol)


def along_extent(xy, p, d, width, cell) -> tuple[float, float]:
    """Longest gap-free run along the strip, over all points within its width."""
    n = np.array([-d[1], d[0]])
    rel = xy - p
    s = rel @ d
    s = np.sort(s[np.abs(rel @ n) <= width / 2])
    if s.size == 0:
        return 0.0, 0.0
    gaps = np.flatnonzero(np.diff(s) > max(3 * cell, 0.3 * width))
    starts = np.concatenate([[0], gaps + 1])
    stops = np.concatenate([gaps, [s.size - 1]])
    j = int(np.argmax(stops - starts))
    return float(s[starts[j]]), float(s[stops[j]])
