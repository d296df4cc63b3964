"""RANSAC plane detection (thesis section 3.1, "plane detection applied the RANSAC method").

Sequential RANSAC: find the plane with the most inliers, refit it by least squares, remove its
inliers and look again, up to `max_planes`. Departures from the thesis (which used PCL's
SACSegmentation with a fixed iteration count and took any plane it returned):

- the iteration count adapts to the best inlier ratio seen (confidence `confidence`), capped;
- hypotheses are scored by MSAC's truncated quadratic cost rather than by inlier count, so a
  plane tilted across two parallel faces a few millimetres apart (a bar top and the ground
  beside it) loses to either face;
- hypotheses are generated in batches and scored on a random subset first; only the best few
  are scored on the whole cloud (preemptive scoring, same plane, less work);
- the winner is refit by least squares (smallest eigenvector of the scatter) on its inliers,
  twice;
- a plane is reported only if it has at least `min_inliers` points and `min_fraction` of the
  cloud, and if its inliers hug it (RMS distance <= `max_rms_ratio` * threshold). Points spread
  uniformly through the inlier band, as in clutter, have an RMS of threshold / sqrt(3), so
  unstructured clutter yields no plane.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from perception.cloud import as_points
from perception.errors import InputError


@dataclass(frozen=True)
class RansacConfig:
    """Parameters of `detect_planes`; distances in metres."""

    distance_threshold_m: float = 0.006
    confidence: float = 0.995
    max_iterations: int = 1000
    batch: int = 64
    score_subset: int = 600
    finalists: int = 2
    min_inliers: int = 50
    min_fraction: float = 0.05
    max_rms_ratio: float = 0.4
    max_planes: int = 3

    def validate(self) -> None:
        if not self.distance_threshold_m > 0 or not 0 < self.confidence < 1:
            raise InputError("RANSAC needs distance_threshold_m > 0 and 0 < confidence < 1")
        if self.max_iterations < 1 or self.batch < 1 or self.max_planes < 1 or self.min_inliers < 3:
            raise InputError("RANSAC needs iterations, batch, max_planes >= 1, min_inliers >= 3")


@dataclass(frozen=True)
class Plane:
    """A plane normal . x = offset_m (unit normal), with the indices of its inlier points."""

    normal: np.ndarray  # (3,) unit
    offset_m: float
    inliers: np.ndarray = field(repr=False)  # (k,) int indices into the input points
    centroid: np.ndarray = field(default_factory=lambda: np.zeros(3))  # (3,) [m]
    rms_m: float = 0.0  # RMS point-to-plane distance of the inliers [m]
    iterations: int = 0

    @property
    def n_inliers(self) -> int:
        return int(self.inliers.size)

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distances [m] of `points` (N, 3) from the plane, positive along the normal."""
        return np.asarray(points) @ self.normal - self.offset_m


def fit_plane_lsq(points: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
    """Least-squares plane through `points` (k >= 3, not collinear): (normal, offset, centroid)."""
    pts = as_points(points)
    if pts.shape[0] < 3:
        raise InputError(f"a plane needs at least 3 points, got {pts.shape[0]}")
    centroid = pts.mean(axis=0)
    centred = pts - centroid
    evals, evecs = np.linalg.eigh(centred.T @ centred)  # ascending: the normal comes first
    if evals[1] <= 1e-12 * max(evals[2], 1e-24):
        raise InputError("points are collinear (or coincident): no unique plane")
    normal = evecs[:, 0]
    return normal, float(normal @ centroid), centroid


def detect_planes(
    points: np.ndarray,
    config: RansacConfig | None = None,
    seed: int = 0,
    up: np.ndarray | None = None,
) -> list[Plane]:
    """Planes of `points` (N, 3), largest first; normals point along `up` (default: towards the
    origin, i.e. the sensor in the camera frame). Empty list if there is no plane."""
    cfg = config or RansacConfig()
    cfg.validate()
    pts = as_points(points)
    if not np.isfinite(pts).all():
        raise InputError("points hold NaN or infinite values")
    rng = np.random.default_rng(seed)
    remaining = np.arange(pts.shape[0])
    planes: list[Plane] = []
    min_count = max(cfg.min_inliers, int(np.ceil(cfg.min_fraction * pts.shape[0])))
    while len(planes) < cfg.max_planes and remaining.size >= max(min_count, 3):
        plane = _best_plane(pts[remaining], cfg, rng)
        if plane is None or plane.n_inliers < min_count:
            break
        if plane.rms_m > cfg.max_rms_ratio * cfg.distance_threshold_m:
            break
        normal, offset = plane.normal, plane.offset_m
        ref = -plane.centroid if up is None else np.asarray(up, dtype=np.float64)
        if normal @ ref < 0:
            normal, offset = -normal, -offset
        planes.append(
            Plane(
                normal,
                offset,
                remaining[plane.inliers],
                plane.centroid,
                plane.rms_m,
                plane.iterations,
            )
        )
        remaining = np.delete(remaining, plane.inliers)
    return planes


def _best_plane(pts: np.ndarray, cfg: RansacConfig, rng: np.random.Generator) -> Plane | None:
    n = pts.shape[0]
    thr = cfg.distance_threshold_m
    subset = pts[rng.choice(n, size=min(cfg.score_subset, n), replace=False)]
    best_normal, best_offset, best_count, best_cost = None, 0.0, -1, np.inf
    needed, done = cfg.max_iterations, 0
    while done < min(needed, cfg.max_iterations):
        k = min(cfg.batch, cfg.max_iterations - done)
        idx = rng.integers(0, n, size=(k, 3))
        a, b, c = pts[idx[:, 0]], pts[idx[:, 1]], pts[idx[:, 2]]
        normals = np.cross(b - a, c - a)
        norms = np.linalg.norm(normals, axis=1)
        ok = norms > 1e-12
        done += k
        if not ok.any():
            continue
        normals = normals[ok] / norms[ok, None]
        offsets = np.einsum("ij,ij->i", normals, a[ok])
        sub_cost = np.minimum((subset @ normals.T - offsets) ** 2, thr * thr).sum(axis=0)
        for j in np.argsort(sub_cost)[: cfg.finalists]:
            d2 = (pts @ normals[j] - offsets[j]) ** 2
            cost = float(np.minimum(d2, thr * thr).sum())
            if cost < best_cost:
                best_normal, best_offset, best_cost = normals[j], float(offsets[j]), cost
                best_count = int((d2 <= thr * thr).sum())
        w = best_count / n
        if w >= 1.0:
            break
        if w > 0:
            needed = int(np.ceil(np.log(1 - cfg.confidence) / np.log(1 - w**3)))
    if best_normal is None or best_count < 3:
        return None
    normal, offset = best_normal, best_offset
    inliers = np.flatnonzero(np.abs(pts @ normal - offset) <= thr)
    for _ in range(2):
        try:
            normal, offset, _ = fit_plane_lsq(pts[inliers])
        except InputError:
            return None
        inliers = np.flatnonzero(np.abs(pts @ normal - offset) <= thr)
        if inliers.size < 3:
            return None
    d = pts[inliers] @ normal - offset
    centroid = pts[inliers].mean(axis=0)
    return Plane(normal, offset, inliers, centroid, float(np.sqrt(np.mean(d**2))), done)
