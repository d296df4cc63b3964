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

import numpy as np
import shapely
from scipy.spatial import cKDTree
from shapely.geometry import Polygon

from perception.strip_candidates import (
    Strip,
    edge_strips,
    fill,
    fit_strip,
    in_strip,
    occupied_area,
    ridge,
    ridge_line,
    side_strips,
)


def decompose(
    xy: np.ndarray,
    seed: int = 0,
    cell_m: float = 0.02,
    hypotheses: int = 200,
) -> tuple[np.ndarray, list[str]]:
    """Labels (N,) and kinds ("bar" / "cross") per label of a projected structure cloud."""
    rng = np.random.default_rng(seed)
    ridge_xy, half_w = ridge(xy, cell_m)
    w = float(2 * np.median(half_w) - cell_m) if len(half_w) else 3 * cell_m
    min_inliers = max(6, int(np.ceil(0.5 * w / cell_m)))
    free = np.ones(len(ridge_xy), dtype=bool)
    candidates: list[Strip] = []
    for _ in range(12):
        if free.sum() < min_inliers:
            break
        inliers = ridge_line(ridge_xy, half_w, free, cell_m, rng, hypotheses)
        if inliers.size < min_inliers:
            break
        free[inliers] = False
        strip = fit_strip(xy, ridge_xy[inliers], half_w[inliers], cell_m)
        if strip is not None and fill(xy, strip, cell_m) >= 0.6:
            candidates.append(strip)
    candidates += [c for c in edge_strips(xy, w, cell_m) if fill(xy, c, cell_m) >= 0.75]
    candidates += [c for c in side_strips(xy, w, cell_m) if fill(xy, c, cell_m) >= 0.75]
    density = len(xy) / occupied_area(xy, cell_m)
    min_points = 0.5 * w * w * density
    strips, reach = _clip_ends(xy, _greedy(xy, candidates, min_points, cell_m), cell_m)
    claimed = np.full(len(xy), -1)
    kept: list[Strip] = []
    spans: list[Strip] = []
    for strip, span in zip(strips, reach, strict=True):
        mine = (claimed < 0) & in_strip(xy, strip, 1.5 * cell_m)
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
        inside = in_strip(xy, strip, tol)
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
    inside = [in_strip(xy, c, 1.5 * cell) for c in candidates]
    fills = [fill(xy, c, cell) for c in candidates]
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


def _clip_ends(xy: np.ndarray, strips: list[Strip], cell: float) -> tuple[list[Strip], list[Strip]]:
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
    pts = xy[in_strip(xy, Strip(a.point, a.direction, a.width_m, s0, s1), 0.0)]
    if len(pts) == 0:
        return 1.0
    return float(shapely.contains_xy(rect, pts[:, 0], pts[:, 1]).mean())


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
        at = [
            float((np.asarray(c.centroid.coords[0]) - strip.point) @ strip.direction)
            for c in crosses
            if c.intersects(rects[k])
        ]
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
