"""Clusters and clouds sampled from scene truth, independent of perception and planners."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import LineString, MultiLineString, Polygon, box

from planners.footprint import Footprint
from scenes.flat_bars import layout


@dataclass(frozen=True)
class TruthCluster:
    id: int
    kind: str
    points_xy: np.ndarray
    centroid_xy: np.ndarray


def sample_polygon(poly: Polygon, n: int, rng: np.random.Generator) -> np.ndarray:
    x0, y0, x1, y1 = poly.bounds
    out = np.empty((0, 2))
    while out.shape[0] < n:
        cand = rng.uniform([x0, y0], [x1, y1], size=(2 * n, 2))
        out = np.concatenate([out, cand[shapely.contains_xy(poly, cand[:, 0], cand[:, 1])]])
    return out[:n]


def truth_clusters(shape: str, seed: int, density: float = 10000.0, noise_m: float = 0.003):
    """(truth, clusters, outline polygon): every bar region and cross area as a noisy cluster."""
    _, truth = layout(shape, seed)
    rng = np.random.default_rng([seed, 99])
    parts = [("bar", Polygon(b.region)) for b in truth.bars]
    parts += [("cross", Polygon(c.outline)) for c in truth.cross_areas]
    clusters = []
    for k, (kind, poly) in enumerate(parts):
        pts = sample_polygon(poly, max(30, int(density * poly.area)), rng)
        pts = pts + rng.normal(0, noise_m, pts.shape)
        clusters.append(TruthCluster(k, kind, pts, pts.mean(axis=0)))
    outline = Polygon(np.asarray(truth.steel_surfaces[0].outline)[:, :2])
    return truth, clusters, outline


def graph_scores(truth, segments: np.ndarray, outline: Polygon, step_m: float = 0.005):
    """(worst share of a true centre line within w/2 of an edge, worst share of an edge's length
    on steel (1 mm tolerance))."""
    lines = MultiLineString([list(map(tuple, s)) for s in segments])
    covered = []
    for bar in truth.bars:
        p0, p1 = np.asarray(bar.p0), np.asarray(bar.p1)
        f = np.linspace(0, 1, max(20, int(bar.length / step_m)))
        pts = shapely.points(p0 + f[:, None] * (p1 - p0))
        covered.append(float(np.mean(shapely.distance(lines, pts) <= bar.width / 2)))
    steel = outline.buffer(1e-3)
    on = []
    for a, b in segments:  # exact share of the edge's length on steel
        edge = LineString([a, b])
        on.append(1.0 - edge.difference(steel).length / max(edge.length, 1e-12))
    return min(covered), min(on)


def exact_pose_valid(outline, fp: Footprint, pose) -> bool:
    """Both feet rectangles and all wheels covered by the outline, by shapely."""
    x, y, yaw = pose
    hx, hy = fp.half_extents
    parts = [box(cx - hx, -hy, cx + hx, hy) for cx, _ in fp.foot_centres]
    parts += [shapely.Point(w) for w in fp.wheels]
    placed = [
        affinity.translate(affinity.rotate(p, yaw, origin=(0, 0), use_radians=True), x, y)
        for p in parts
    ]
    return all(outline.buffer(1e-7).covers(p) for p in placed)
