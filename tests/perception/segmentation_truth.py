"""Scoring a segmentation against a flat-bar scene's ground truth (independent of perception/).

A segmentation matches the truth when:
- it has as many bar clusters as the scene has bar members and as many cross clusters as cross
  areas;
- bar clusters and members pair one to one (Hungarian on shared points) so that each member's
  core points (inside its region and more than half a width from every cross area) lie at least
  90 % in its cluster, and each bar cluster lies at least 80 % inside its member's region or
  next to a cross area (the scene's convention for where a junction ends is arbitrary there);
- cross clusters and cross areas pair one to one with centroids within half a bar width of the
  junction centres.
"""

from __future__ import annotations

import numpy as np
import shapely
from scipy.optimize import linear_sum_assignment
from shapely.geometry import Polygon

from tests.perception.synthetic import structure_xy


def scene_cloud(shape: str, seed: int, noise: bool = True):
    """(truth, steel polygon, projected structure cloud (N, 2)) of a flat-bar scene."""
    from scenes.flat_bars import layout

    _, truth = layout(shape, seed)
    poly = Polygon([p[:2] for p in truth.steel_surfaces[0].outline])
    xy = structure_xy(poly, np.random.default_rng(1000 + seed), noise=noise)
    return truth, poly, xy


def matches_truth(seg, truth, xy: np.ndarray) -> tuple[bool, str]:
    """(ok, why not) for a perception Segmentation of the cloud `xy` of scene `truth`."""
    bars = [c for c in seg.clusters if c.kind == "bar"]
    crosses = [c for c in seg.clusters if c.kind == "cross"]
    if len(bars) != len(truth.bars) or len(crosses) != len(truth.cross_areas):
        return False, (
            f"{len(bars)} bars / {len(crosses)} crosses, truth "
            f"{len(truth.bars)} / {len(truth.cross_areas)}"
        )
    labels = np.asarray(seg.labels)
    w_max = max(b.width for b in truth.bars)
    cross_polys = [Polygon(c.outline) for c in truth.cross_areas]
    cross_zone = (
        shapely.union_all([p.buffer(0.5 * w_max) for p in cross_polys])
        if cross_polys
        else Polygon()
    )
    regions = [Polygon(b.region) for b in truth.bars]
    overlap = np.zeros((len(bars), len(regions)))
    for i, c in enumerate(bars):
        mine = labels == c.id
        for j, r in enumerate(regions):
            overlap[i, j] = shapely.contains_xy(r, xy[mine, 0], xy[mine, 1]).sum()
    rows, cols = linear_sum_assignment(-overlap)
    for i, j in zip(rows, cols, strict=True):
        c, r = bars[i], regions[j]
        in_r = shapely.contains_xy(r, xy[:, 0], xy[:, 1])
        core = in_r & ~shapely.contains_xy(cross_zone, xy[:, 0], xy[:, 1])
        if core.sum() and (labels[core] == c.id).mean() < 0.9:
            return False, f"bar {truth.bars[j].id}: {(labels[core] == c.id).mean():.0%} of core"
        mine = labels == c.id
        allowed = shapely.union_all([r.buffer(0.02), cross_zone])
        inside = shapely.contains_xy(allowed, xy[mine, 0], xy[mine, 1]).mean()
        if inside < 0.8:
            return False, f"bar cluster {c.id}: only {inside:.0%} inside bar {truth.bars[j].id}"
    if crosses:
        centres = np.array([c.centre for c in truth.cross_areas])
        got = np.array([c.centroid_xy for c in crosses])
        dist = np.linalg.norm(got[:, None] - centres[None], axis=2)
        rows, cols = linear_sum_assignment(dist)
        worst = dist[rows, cols].max()
        if worst > 0.5 * w_max:
            return False, f"cross cluster {worst:.3f} m from its junction"
    return True, ""
