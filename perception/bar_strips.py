"""The improved mode of Algorithm 3: a structure cloud decomposed into bar strips.

Not in the thesis; it replaces the EM-GMM sweep of Algorithm 3 (see `segmentation.py` for why).
Flat bars are strips of constant width, so the decomposition fits them as such:

1. estimate the widest bar from the distance transform of the cloud's occupancy raster;
2. sequential RANSAC of strips: the line (through two random points) whose band of that width
   holds the most unclaimed points is refined (principal axis, centre and width from the
   histogram across it, extent as the longest gap-free run along it); its points are claimed;
   repeat while a strip holds at least `min_support` bar widths squared of points;
3. cross areas are the overlaps of two strips (merged when they touch, convex hull), as a
   junction is where two bars' steel overlaps;
4. each strip less the cross areas splits along its axis into bar members; scraps shorter than
   half a width join the nearest cluster, and unclaimed points take their nearest
   neighbour's cluster.

Seeded: the same seed gives the same decomposition.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from scipy import ndimage
from scipy.spatial import cKDTree
from shapely.geometry import Polygon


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
    grid = np.zeros(tuple(ij.max(axis=0) + 3), dtype=bool)
    grid[ij[:, 0], ij[:, 1]] = True
    grid = ndimage.binary_closing(grid, structure=np.ones((3, 3), bool))
    edt = ndimage.distance_transform_edt(grid) * cell_m
    ridge = grid & (edt >= ndimage.maximum_filter(edt, size=3)) & (edt > cell_m)
    values = edt[ridge] if ridge.any() else edt[grid]
    return float(max(2.0 * np.percentile(values, 75) - cell_m, 3 * cell_m))


def decompose(
    xy: np.ndarray, seed: int = 0, cell_m: float = 0.02, min_support: float = 0.5,
) -> tuple[np.ndarray, list[str]]:
    """Labels (N,) and kinds ("bar" / "cross") per label of a projected structure cloud."""
    rng = np.random.default_rng(seed)
    w = estimate_width(xy, cell_m)
    votes = _line_votes(xy, w, cell_m)
    strips: list[Strip] = []
    free = np.ones(len(votes), dtype=bool)
    min_votes = max(3, int(min_support * w * w / cell_m**2))
    while free.sum() >= min_votes:
        voters = _densest_line(votes, free, w, rng)
        if voters.size < min_votes:
            break
        free[voters] = False
        strip = _fit_strip(xy, votes[voters], w, cell_m)
        if strip is not None:
            strips.append(strip)
    claimed = np.full(len(xy), -1)
    for k, strip in enumerate(strips):
        claimed[(claimed < 0) & _in_strip(xy, strip, 1.5 * cell_m)] = k
    return _label(xy, claimed, strips, cell_m)


def _line_votes(xy: np.ndarray, w: float, cell: float) -> np.ndarray:
    """Per occupied raster cell with a bar-like neighbourhood: (theta, rho, x_c, y_c).

    The first and second moments of the occupancy in a disc of radius 1.2 w (FFT convolution)
    give each cell's local axis; moving each cell across that axis to its neighbourhood's mean,
    four times, brings it onto the centre line of its bar, so a bar's cells vote for one line.
    """
    from scipy.signal import fftconvolve

    origin = xy.min(axis=0) - 2 * cell
    ij = np.floor((xy - origin) / cell).astype(np.int64)
    grid = np.zeros(tuple(ij.max(axis=0) + 3), dtype=float)
    grid[ij[:, 0], ij[:, 1]] = 1.0
    grid = ndimage.binary_closing(grid > 0, structure=np.ones((3, 3), bool)).astype(float)
    gx, gy = np.meshgrid((np.arange(grid.shape[0]) + 0.5) * cell,
                         (np.arange(grid.shape[1]) + 0.5) * cell, indexing="ij")
    r = int(np.ceil(1.2 * w / cell))
    kx, ky = np.mgrid[-r:r + 1, -r:r + 1]
    kernel = ((kx**2 + ky**2) <= r * r).astype(float)
    moments = [fftconvolve(grid * f, kernel, mode="same")
               for f in (1.0, gx, gy, gx * gx, gx * gy, gy * gy)]
    m0 = np.maximum(moments[0], 1e-9)
    mx, my = moments[1] / m0, moments[2] / m0
    cxx = moments[3] / m0 - mx**2
    cxy = moments[4] / m0 - mx * my
    cyy = moments[5] / m0 - my**2
    occ = np.argwhere(grid > 0)
    a, b, c = cxx[occ[:, 0], occ[:, 1]], cxy[occ[:, 0], occ[:, 1]], cyy[occ[:, 0], occ[:, 1]]
    half_tr = (a + c) / 2
    root = np.sqrt(np.maximum(((a - c) / 2) ** 2 + b**2, 0.0))
    lam1, lam2 = half_tr + root, half_tr - root
    theta = np.mod(0.5 * np.arctan2(2 * b, a - c), np.pi)
    linear = lam2 <= 0.35 * np.maximum(lam1, 1e-12)
    normal = np.stack([-np.sin(theta), np.cos(theta)], axis=1)
    pos = (occ + 0.5) * cell
    shape = np.array(grid.shape)
    for _ in range(4):
        k = np.clip(np.floor(pos / cell).astype(np.int64), 0, shape - 1)
        shift = np.stack([mx[k[:, 0], k[:, 1]], my[k[:, 0], k[:, 1]]], axis=1) - pos
        pos = pos + normal * np.einsum("ij,ij->i", shift, normal)[:, None]
    rho = np.einsum("ij,ij->i", pos, normal)
    out = np.column_stack([theta, rho, pos + origin])[linear]
    return out


def _densest_line(votes: np.ndarray, free: np.ndarray, w: float, rng) -> np.ndarray:
    """Indices of the free votes around the densest (theta, rho) mode."""
    idx = np.flatnonzero(free)
    theta, rho = votes[idx, 0], votes[idx, 1]
    n_t = 60
    t_bin = np.minimum((theta / np.pi * n_t).astype(int), n_t - 1)
    r_step = w / 4
    r_bin = np.floor((rho - rho.min()) / r_step).astype(int)
    hist = np.zeros((n_t, r_bin.max() + 1))
    np.add.at(hist, (t_bin, r_bin), 1.0)
    hist = ndimage.uniform_filter(hist, size=3, mode=("wrap", "constant"))
    ti, ri = np.unravel_index(np.argmax(hist), hist.shape)
    t0 = (ti + 0.5) * np.pi / n_t
    sel = idx[np.flatnonzero((t_bin == ti) & (r_bin == ri))]
    if sel.size:
        t0 = votes[sel[np.argmin(np.abs(votes[sel, 0] - t0))], 0]
    d_t = np.abs(theta - t0)
    wrapped = d_t > np.pi / 2
    d_t = np.where(wrapped, np.pi - d_t, d_t)
    # the same line seen across theta = 0 / pi has the opposite rho
    n0 = np.array([-np.sin(t0), np.cos(t0)])
    rho0 = np.median(votes[idx, 2:4][d_t <= np.radians(4)] @ n0) if (d_t <= np.radians(4)).any() \
        else 0.0
    near = (d_t <= np.radians(8)) & (np.abs(votes[idx, 2:4] @ n0 - rho0) <= w / 4)
    del rng
    return idx[near]


def _fit_strip(xy: np.ndarray, votes: np.ndarray, w: float, cell: float) -> Strip | None:
    """The strip of one line's votes (M, 4): axis from their angles, width from the points."""
    if len(votes) < 3:
        return None
    centres = votes[:, 2:4]
    phi = np.angle(np.mean(np.exp(2j * votes[:, 0]))) / 2
    d = np.array([np.cos(phi), np.sin(phi)])
    n = np.array([-d[1], d[0]])
    mean = centres.mean(axis=0)
    mean = mean + n * float(np.median((centres - mean) @ n))
    step = max(w / 2, 2 * cell)
    centre, width = mean, 0.8 * w
    for _ in range(3):
        lo_s, hi_s = _along_extent(xy, centre, d, width, cell)
        rel = xy - centre
        s, t = rel @ d, rel @ n
        band = (np.abs(t) <= 0.75 * max(width, 0.8 * w)) & (s >= lo_s) & (s <= hi_s)
        if band.sum() < 10:
            return None
        slot = np.floor((s[band] - lo_s) / step).astype(int)
        order = np.argsort(slot, kind="stable")
        slot, tb = slot[order], t[band][order]
        starts = np.flatnonzero(np.r_[True, np.diff(slot) > 0])
        sizes = np.diff(np.r_[starts, slot.size])
        keep = (sizes >= 5) & (slot[starts] > 0) & (slot[starts] < slot.max())
        if not keep.any():
            keep = sizes >= 1
        lo = np.minimum.reduceat(tb, starts)[keep]
        hi = np.maximum.reduceat(tb, starts)[keep]
        extent = hi - lo
        width = float(np.percentile(extent, 30) + cell / 1.5)
        typical = extent <= 1.2 * width
        centre = centre + n * float(np.median(((lo + hi) / 2)[typical]))
    s0, s1 = _along_extent(xy, centre, d, width, cell)
    return Strip(centre, d, width, s0, s1)


def _occupied_area(xy: np.ndarray, cell_m: float) -> float:
    ij = np.floor((xy - xy.min(axis=0)) / cell_m).astype(np.int64)
    return float(len(np.unique(ij[:, 0] * (ij[:, 1].max() + 1) + ij[:, 1]))) * cell_m**2


def _in_strip(pts: np.ndarray, strip: Strip, tol: float) -> np.ndarray:
    rel = pts - strip.point
    s, t = rel @ strip.direction, rel @ strip.normal
    return (np.abs(t) <= strip.width_m / 2 + tol) & (s >= strip.s0_m - tol) & (s <= strip.s1_m + tol)


def _along_extent(xy, p, d, width, cell) -> tuple[float, float]:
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


def _label(xy, claimed, strips, cell) -> tuple[np.ndarray, list[str]]:
    labels = np.full(len(xy), -1)
    kinds: list[str] = []
    rects = [s.polygon(1.5 * cell) for s in strips]
    pieces = []
    for i in range(len(strips)):
        for j in range(i + 1, len(strips)):
            inter = rects[i].intersection(rects[j])
            if inter.area > 0.1 * min(strips[i].width_m, strips[j].width_m) ** 2:
                pieces.append(inter)
    crosses: list[Polygon] = []
    for piece in pieces:
        for k, c in enumerate(crosses):
            if c.distance(piece) <= cell:
                crosses[k] = c.union(piece).convex_hull
                break
        else:
            crosses.append(piece.convex_hull)
    for c in crosses:
        inside = (labels < 0) & shapely.contains_xy(c.buffer(cell / 2), xy[:, 0], xy[:, 1])
        labels[inside] = len(kinds)
        kinds.append("cross")
    for k, strip in enumerate(strips):
        mine = np.flatnonzero((claimed == k) & (labels < 0))
        if mine.size == 0:
            continue
        s = np.sort((xy[mine] - strip.point) @ strip.direction)
        order = np.argsort((xy[mine] - strip.point) @ strip.direction)
        cuts = np.flatnonzero(np.diff(s) > max(3 * cell, 0.3 * strip.width_m)) + 1
        for run in np.split(order, cuts):
            idx = mine[run]
            extent = np.ptp((xy[idx] - strip.point) @ strip.direction)
            if extent < 0.5 * strip.width_m:
                continue  # a scrap: it joins its nearest cluster below
            labels[idx] = len(kinds)
            kinds.append("bar")
    if not kinds:
        return np.zeros(len(xy), dtype=int), ["bar"]
    known = labels >= 0
    if not known.all():
        _, nearest = cKDTree(xy[known]).query(xy[~known])
        labels[~known] = labels[known][nearest]
    return labels, kinds
