"""The improved mode of Algorithm 3: a structure cloud decomposed into bar strips.

Not in the thesis; it replaces the EM-GMM sweep of Algorithm 3 (see `segmentation.py` for why).
Flat bars are strips of constant width, so the decomposition fits them as such:

1. candidate strips: lines fitted by RANSAC to the ridge of the occupancy raster's distance
   transform (bar centre lines, half-width = ridge value), pairs of long, parallel, facing
   edges of the outline (a bar's two sides), and single long edges with the steel's width
   measured inward across them (a bar meeting others at shallow angles may show one side
   only); each candidate's extent is the run of slices, grown from its core, that hold steel
   across its width (a bar is full to its ends and through its junctions, a bar meeting it at
   an angle only right at the junction), within the longest gap-free run of points along it;
2. strips are chosen greedily by the points they hold that no chosen strip holds yet, times
   their fill squared, while they hold at least half a width squared of points; a strip
   lying along a chosen one (within 15 degrees, overlapping) is a second fit of that bar;
3. a strip that runs into the middle of another ends at that one's centre line;
4. cross areas are the overlaps of two strips (each reaching across the bar it ends in),
   merged when close, convex hull, as a junction is where two bars' steel overlaps;
5. points inside several strips go to the strip whose centre line is nearest; each strip
   less the cross areas splits at gaps and at junction centres into bar members; scraps
   (shorter than half a width, or a quarter of a width squared of points) and unclaimed
   points take their nearest neighbour's cluster.

Seeded: the same seed gives the same decomposition.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from scipy import ndimage
from scipy.spatial import cKDTree
from shapely.geometry import Polygon

from perception.boundary import outline_polygon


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
    xy: np.ndarray, seed: int = 0, cell_m: float = 0.02, hypotheses: int = 200,
) -> tuple[np.ndarray, list[str]]:
    """Labels (N,) and kinds ("bar" / "cross") per label of a projected structure cloud."""
    rng = np.random.default_rng(seed)
    ridge_xy, half_w = _ridge(xy, cell_m)
    w = float(2 * np.median(half_w) - cell_m) if len(half_w) else 3 * cell_m
    min_inliers = max(6, int(np.ceil(0.5 * w / cell_m)))
    free = np.ones(len(ridge_xy), dtype=bool)
    candidates: list[Strip] = []
    for _ in range(12):
        if free.sum() < min_inliers:
            break
        inliers = _ridge_line(ridge_xy, half_w, free, cell_m, rng, hypotheses)
        if inliers.size < min_inliers:
            break
        free[inliers] = False
        strip = _fit_strip(xy, ridge_xy[inliers], half_w[inliers], cell_m)
        if strip is not None and _fill(xy, strip, cell_m) >= 0.6:
            candidates.append(strip)
    candidates += [c for c in _edge_strips(xy, w, cell_m) if _fill(xy, c, cell_m) >= 0.75]
    candidates += [c for c in _side_strips(xy, w, cell_m) if _fill(xy, c, cell_m) >= 0.75]
    density = len(xy) / _occupied_area(xy, cell_m)
    min_points = 0.5 * w * w * density
    strips, reach = _clip_ends(xy, _greedy(xy, candidates, min_points, cell_m), cell_m)
    claimed = np.full(len(xy), -1)
    kept: list[Strip] = []
    spans: list[Strip] = []
    for strip, span in zip(strips, reach, strict=True):
        mine = (claimed < 0) & _in_strip(xy, strip, 1.5 * cell_m)
        if mine.sum() >= min_points:
            claimed[mine] = len(kept)
            kept.append(strip)
            spans.append(span)
    claimed = _nearest_strip(xy, claimed, kept, 1.5 * cell_m)
    return _label(xy, claimed, kept, spans, cell_m, density)


def _nearest_strip(xy, claimed, strips, tol) -> np.ndarray:
    """Points inside several strips go to the one whose centre line is nearest relative to its
    half-width (the greedy order would hand a through bar's end to a bar crossing it)."""
    if not strips:
        return claimed
    depth = np.full((len(strips), len(xy)), np.inf)
    for k, strip in enumerate(strips):
        inside = _in_strip(xy, strip, tol)
        t = np.abs((xy[inside] - strip.point) @ strip.normal)
        depth[k, inside] = t / (strip.width_m / 2)
    best = np.argmin(depth, axis=0)
    several = (np.isfinite(depth).sum(axis=0) > 1) & (claimed >= 0)
    out = claimed.copy()
    out[several] = best[several]
    return out


def _greedy(xy: np.ndarray, candidates: list[Strip], min_points: float, cell: float):
    """Strips in turn by the points they hold that no chosen strip holds yet, times their fill
    squared (a strip wider than its bar, or across two bars, is poorly filled)."""
    inside = [_in_strip(xy, c, 1.5 * cell) for c in candidates]
    fills = [_fill(xy, c, cell) for c in candidates]
    free = np.ones(len(xy), dtype=bool)
    chosen: list[Strip] = []
    while inside:
        support = np.array([int((m & free).sum()) for m in inside])
        k = int(np.argmax(support * np.asarray(fills) ** 2))
        if support[k] < min_points:
            break
        if not any(_same_bar(candidates[k], c) for c in chosen):
            chosen.append(candidates[k])
            free &= ~inside[k]
        del inside[k], candidates[k], fills[k]
    return chosen


def _same_bar(a: Strip, b: Strip) -> bool:
    """Whether strip `a` lies along `b` (within 15 degrees, its centre inside b's width, the
    two overlapping along b): a second fit of one bar, not another bar (bars here meet at 35
    degrees or more, and parallel bars lie apart)."""
    if abs(a.direction @ b.direction) < np.cos(np.radians(15)):
        return False
    mid = a.point + a.direction * (a.s0_m + a.s1_m) / 2
    if abs((mid - b.point) @ b.normal) > b.width_m / 2:
        return False
    ends = [(a.point + a.direction * e - b.point) @ b.direction for e in (a.s0_m, a.s1_m)]
    return min(max(ends), b.s1_m) - max(min(ends), b.s0_m) > 0


def _edge_strips(xy: np.ndarray, w: float, cell: float) -> list[Strip]:
    """Strips between pairs of long, parallel, facing edges of the structure's outline."""
    outline = outline_polygon(xy, cell).simplify(1.5 * cell)
    rings = []
    for poly in getattr(outline, "geoms", [outline]):
        if not poly.is_empty:
            rings += [np.asarray(poly.exterior.coords)] + [np.asarray(r.coords)
                                                           for r in poly.interiors]
    segs = [(a, b) for r in rings for a, b in zip(r[:-1], r[1:], strict=True)
            if np.linalg.norm(b - a) >= max(0.5 * w, 4 * cell)]
    out = []
    for i, (a1, b1) in enumerate(segs):
        d1 = (b1 - a1) / np.linalg.norm(b1 - a1)
        n1 = np.array([-d1[1], d1[0]])
        for a2, b2 in segs[i + 1:]:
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
            s0, s1_ = _along_extent(xy, centre, d, width, cell)
            s0, s1_ = max(s0, lo - 2 * width), min(s1_, hi + 2 * width)
            if s1_ - s0 >= width / 2:
                out.append(Strip(centre, d, width, float(s0), float(s1_)))
    return out


def _side_strips(xy: np.ndarray, w: float, cell: float) -> list[Strip]:
    """Strips along single long, straight edges of the outline, as wide as the steel measured
    inward across the edge (the lower quartile along it: where another bar joins, the steel
    runs on). A bar meeting others at shallow angles may show only one long side."""
    outline = outline_polygon(xy, cell).simplify(1.5 * cell)
    origin = xy.min(axis=0) - 2 * cell
    ij = np.floor((xy - origin) / cell).astype(np.int64)
    grid = np.zeros(tuple(ij.max(axis=0) + 3), dtype=bool)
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
            s0, s1 = _along_extent(xy, centre, d, width, cell)
            f0, f1 = _full_run(xy, centre, d, width, cell, 0.15 * length, 0.85 * length)
            s0, s1 = max(s0, f0), min(s1, f1)
            if s1 - s0 >= width / 2:
                out.append(Strip(centre, d, width, float(s0), float(s1)))
    return out


def _clip_ends(
    xy: np.ndarray, strips: list[Strip], cell: float
) -> tuple[list[Strip], list[Strip]]:
    """End each strip that runs into the middle of another at that one's centre line.

    A bar butting into (or laid over) a through bar shows as a strip reaching the far edge of
    the through bar, or beyond it at a shallow angle; the steel beyond the through bar's
    centre line is the through bar's. A strip ends in another if its shorter part past the
    other's centre line has 75 % of its points inside the other; where two strips would end in
    each other (bars meeting at a shallow angle) only the more covered one is cut. Ends at
    another's own end (an L) are kept. Returns the cut strips, and the same strips cut at the
    other's far edge instead (they span the junction, for the cross areas).
    """
    clips: dict[tuple[int, int], tuple[str, float, float]] = {}
    for i, a in enumerate(strips):
        for j, b in enumerate(strips):
            sin = a.direction[0] * b.direction[1] - a.direction[1] * b.direction[0]
            if i == j or abs(sin) < 0.2:
                continue
            off = b.point - a.point
            s_x = (off[0] * b.direction[1] - off[1] * b.direction[0]) / sin
            u_x = float((a.point + s_x * a.direction - b.point) @ b.direction)
            margin = a.width_m / 2 + 0.25 * b.width_m  # b passes through, not ends, there
            if not (b.s0_m + margin < u_x < b.s1_m - margin and a.s0_m < s_x < a.s1_m):
                continue
            rect = b.polygon(cell)
            end = "s0" if s_x - a.s0_m < a.s1_m - s_x else "s1"
            lo, hi = (a.s0_m, s_x) if end == "s0" else (s_x, a.s1_m)
            cover = _covered(xy, a, lo, hi, rect)
            if cover >= 0.75:
                clips[(i, j)] = (end, float(s_x), cover)
    out, reach = [], []
    for i, a in enumerate(strips):
        s0, s1 = a.s0_m, a.s1_m
        r0, r1 = a.s0_m, a.s1_m
        for (p, q), (end, s_x, cover) in clips.items():
            if p != i or ((q, p) in clips and clips[(q, p)][2] > cover):
                continue
            b = strips[q]
            sin = abs(a.direction[0] * b.direction[1] - a.direction[1] * b.direction[0])
            far = b.width_m / 2 / sin  # from b's centre line to its far edge, along a
            if end == "s0":
                s0, r0 = max(s0, s_x), max(r0, s_x - far)
            else:
                s1, r1 = min(s1, s_x), min(r1, s_x + far)
        out.append(Strip(a.point, a.direction, a.width_m, float(s0), float(s1)))
        reach.append(Strip(a.point, a.direction, a.width_m, float(r0), float(r1)))
    return out, reach


def _covered(xy: np.ndarray, a: Strip, s0: float, s1: float, rect: Polygon) -> float:
    """Fraction of the points of strip `a` between s0 and s1 that lie inside `rect`."""
    pts = xy[_in_strip(xy, Strip(a.point, a.direction, a.width_m, s0, s1), 0.0)]
    if len(pts) == 0:
        return 1.0
    return float(shapely.contains_xy(rect, pts[:, 0], pts[:, 1]).mean())


def _ridge(xy: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Centres (M, 2) and distance-to-edge values (M,) [m] of the distance transform's ridge:
    occupied cells not lower than any of their 8 neighbours, the centre lines of the bars."""
    origin = xy.min(axis=0) - 2 * cell
    ij = np.floor((xy - origin) / cell).astype(np.int64)
    grid = np.zeros(tuple(ij.max(axis=0) + 3), dtype=bool)
    grid[ij[:, 0], ij[:, 1]] = True
    grid = ndimage.binary_closing(grid, structure=np.ones((3, 3), bool))
    edt = ndimage.distance_transform_edt(grid) * cell
    ridge = grid & (edt >= ndimage.maximum_filter(edt, size=3) - 0.5 * cell) & (edt > 1.5 * cell)
    cells = np.argwhere(ridge)
    return origin + (cells + 0.5) * cell, edt[ridge]


def _ridge_line(pts, half_w, free, cell, rng, k) -> np.ndarray:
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


def _fit_strip(
    xy: np.ndarray, centres: np.ndarray, half_w: np.ndarray, cell: float
) -> Strip | None:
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
        near = (np.abs(rel @ np.array([-d[1], d[0]])) <= 0.75 * width) \
            & (along >= ridge_s.min()) & (along <= ridge_s.max())
        if near.sum() < 10:
            break
        c_new = xy[near].mean(axis=0)
        d_new = np.linalg.svd(xy[near] - c_new, full_matrices=False)[2][0]
        d = d_new if d_new @ d >= 0 else -d_new
        c = c_new
        ridge_s = (centres - c) @ d
    s0, s1 = _along_extent(xy, c, d, width, cell)
    f0, f1 = _full_run(xy, c, d, width, cell, float(ridge_s.min()), float(ridge_s.max()))
    s0, s1 = max(s0, f0), min(s1, f1)
    if s1 - s0 < width / 2:
        return None
    return Strip(c, d, width, s0, s1)


def _full_run(xy, p, d, width, cell, core0, core1) -> tuple[float, float]:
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


def _fill(xy: np.ndarray, strip: Strip, cell: float) -> float:
    """Fraction of the strip's cells that hold points."""
    inside = xy[_in_strip(xy, strip, 0.0)]
    if len(inside) == 0:
        return 0.0
    rel = inside - strip.point
    s = np.floor((rel @ strip.direction - strip.s0_m) / cell).astype(np.int64)
    t = np.floor((rel @ strip.normal + strip.width_m / 2) / cell).astype(np.int64)
    n_cells = max(1.0, np.ceil((strip.s1_m - strip.s0_m) / cell) * np.ceil(strip.width_m / cell))
    return len(np.unique(s * 100003 + t)) / n_cells


def _occupied_area(xy: np.ndarray, cell_m: float) -> float:
    ij = np.floor((xy - xy.min(axis=0)) / cell_m).astype(np.int64)
    return float(len(np.unique(ij[:, 0] * (ij[:, 1].max() + 1) + ij[:, 1]))) * cell_m**2


def _in_strip(pts: np.ndarray, strip: Strip, tol: float) -> np.ndarray:
    rel = pts - strip.point
    s, t = rel @ strip.direction, rel @ strip.normal
    half = strip.width_m / 2 + tol
    return (np.abs(t) <= half) & (s >= strip.s0_m - tol) & (s <= strip.s1_m + tol)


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


def _label(xy, claimed, strips, spans, cell, density) -> tuple[np.ndarray, list[str]]:
    labels = np.full(len(xy), -1)
    kinds: list[str] = []
    rects = [s.polygon() for s in spans]  # strips reaching across the bars they end in
    pieces = []
    for i in range(len(strips)):
        for j in range(i + 1, len(strips)):
            inter = rects[i].intersection(rects[j])
            if inter.area > 0.1 * min(strips[i].width_m, strips[j].width_m) ** 2:
                pieces.append(inter)
    crosses: list[Polygon] = []
    for piece in pieces:
        for k, c in enumerate(crosses):
            if c.distance(piece) <= max(cell, 0.5 * max(s.width_m for s in strips)):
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
        along = (xy[mine] - strip.point) @ strip.direction
        order = np.argsort(along)
        s = along[order]
        cuts = np.flatnonzero(np.diff(s) > max(3 * cell, 0.3 * strip.width_m)) + 1
        # a member ends at the junction's centre, even where the junction's steel does not
        # cut the strip across (the far half of a through bar at a T)
        at = [float((np.asarray(c.centroid.coords[0]) - strip.point) @ strip.direction)
              for c in crosses if c.intersects(rects[k])]
        cuts = np.unique(np.concatenate([cuts, np.searchsorted(s, at)])).astype(int)
        for run in np.split(order, cuts):
            if run.size == 0:
                continue
            idx = mine[run]
            extent = np.ptp((xy[idx] - strip.point) @ strip.direction)
            if extent < 0.5 * strip.width_m or idx.size < 0.25 * density * strip.width_m**2:
                continue  # a scrap: it joins its nearest cluster below
            labels[idx] = len(kinds)
            kinds.append("bar")
    if not kinds:
        return np.zeros(len(xy), dtype=int), ["bar"]
    known = labels >= 0
    if not known.all():
        _, nearest = cKDTree(xy[known]).query(xy[~known])
        labels[~known] = labels[known][nearest]
    used, labels = np.unique(labels, return_inverse=True)
    return labels, [kinds[k] for k in used]
