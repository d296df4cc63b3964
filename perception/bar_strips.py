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
   a fifth of a width join the nearest cluster, and unclaimed points take their nearest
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
    xy: np.ndarray, seed: int = 0, cell_m: float = 0.02, hypotheses: int = 256,
    min_support: float = 1.0,
) -> tuple[np.ndarray, list[str]]:
    """Labels (N,) and kinds ("bar" / "cross") per label of a projected structure cloud."""
    rng = np.random.default_rng(seed)
    w = estimate_width(xy, cell_m)
    density = len(xy) / _occupied_area(xy, cell_m)
    claimed = np.full(len(xy), -1)
    strips: list[Strip] = []
    while True:
        free = np.flatnonzero(claimed < 0)
        if len(free) < max(3, min_support * w * w * density):
            break
        strip = _best_strip(xy, free, w, cell_m, rng, hypotheses)
        if strip is None:
            break
        members = free[_in_strip(xy[free], strip, 1.5 * cell_m)]
        if len(members) < min_support * w * w * density:
            break
        claimed[members] = len(strips)
        strips.append(strip)
    return _label(xy, claimed, strips, cell_m)


def _occupied_area(xy: np.ndarray, cell_m: float) -> float:
    ij = np.floor((xy - xy.min(axis=0)) / cell_m).astype(np.int64)
    return float(len(np.unique(ij[:, 0] * (ij[:, 1].max() + 1) + ij[:, 1]))) * cell_m**2


def _in_strip(pts: np.ndarray, strip: Strip, tol: float) -> np.ndarray:
    rel = pts - strip.point
    s, t = rel @ strip.direction, rel @ strip.normal
    return (np.abs(t) <= strip.width_m / 2 + tol) & (s >= strip.s0_m - tol) & (s <= strip.s1_m + tol)


def _best_strip(xy, free, w, cell, rng, k) -> Strip | None:
    pts = xy[free]
    sub = pts[rng.choice(len(pts), size=min(1500, len(pts)), replace=False)]
    a = pts[rng.integers(0, len(pts), k)]
    b = pts[rng.integers(0, len(pts), k)]
    d = b - a
    length = np.linalg.norm(d, axis=1)
    ok = length >= w
    if not ok.any():
        return None
    d = d[ok] / length[ok, None]
    a = a[ok]
    n = np.stack([-d[:, 1], d[:, 0]], axis=1)
    t = sub @ n.T - np.einsum("ij,ij->i", a, n)
    score = (np.abs(t) <= w / 2).sum(axis=0)
    best, best_count = None, -1
    for j in np.argsort(score)[::-1][:6]:
        strip = _refine(xy, pts, a[j], d[j], w, cell)
        if strip is None:
            continue
        count = int(_in_strip(pts, strip, 1.5 * cell).sum())
        if count > best_count:
            best, best_count = strip, count
    return best


def _refine(xy, pts, p, d, w, cell) -> Strip | None:
    """Axis, centre, width and extent of the strip near the line (p, d)."""
    width = w
    s0, s1 = -np.inf, np.inf
    for _ in range(3):
        n = np.array([-d[1], d[0]])
        rel = pts - p
        s, t = rel @ d, rel @ n
        band = (np.abs(t) <= 0.75 * w) & (s >= s0) & (s <= s1)
        if band.sum() < 3:
            return None
        t0, t1 = _across_extent(t[band & (np.abs(t) <= 0.75 * w)], cell)
        width = t1 - t0
        p = p + n * (t0 + t1) / 2
        core = pts[band & (np.abs(t - (t0 + t1) / 2) <= width / 2)]
        if len(core) < 3:
            return None
        centred = core - core.mean(axis=0)
        axis = np.linalg.svd(centred, full_matrices=False)[2][0]
        d = axis if axis @ d >= 0 else -axis
        p = core.mean(axis=0) + np.array([-d[1], d[0]]) * (((p - core.mean(axis=0)) @ np.array(
            [-d[1], d[0]])))
        s0, s1 = _along_extent(xy, p, d, width, cell)
    return Strip(p, d, float(width), float(s0), float(s1))


def _across_extent(t: np.ndarray, cell: float) -> tuple[float, float]:
    """The run of well-filled bins across the strip that holds t = 0."""
    edges = np.arange(t.min(), t.max() + cell, cell)
    if len(edges) < 2:
        return float(t.min()), float(t.max())
    counts, edges = np.histogram(t, bins=edges)
    full = counts >= 0.4 * np.median(counts[counts > 0])
    centre = int(np.clip(np.searchsorted(edges, 0.0) - 1, 0, len(counts) - 1))
    if not full[centre]:
        centre = int(np.argmax(counts))
    lo = hi = centre
    while lo > 0 and full[lo - 1]:
        lo -= 1
    while hi < len(counts) - 1 and full[hi + 1]:
        hi += 1
    return float(edges[lo]), float(edges[hi + 1])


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
    rects = [s.polygon() for s in strips]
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
            if extent < 0.2 * strip.width_m:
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
