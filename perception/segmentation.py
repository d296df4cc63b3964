"""Algorithm 3 of the thesis: steel-structure segmentation into bars and cross areas.

`segment(points_xy, mode=...)` takes the structure cloud projected onto the robot's xy plane.

mode="faithful" is Algorithm 3: for every cluster count n_c in [N_cmin, N_cmax] an EM-GMM
(scikit-learn, full covariances) clusters the points; two clusters are neighbours if they share
a border at least l_b long; with n_m and n_s the largest and second-largest neighbour counts,
r = n_m / (n_m + n_s) + n_m / n_c (Eq. 4.1), and the n_c of the highest r wins. Clusters with
n_m >= 2 neighbours are cross areas, the rest bars. Departures: the border between clusters is
measured on an occupancy raster of the labels (4-adjacent cells of different labels, times the
cell size) rather than by intersecting NCBE boundaries; the final EM-GMM run of line 14 reuses
the sweep's fit for n_o (same seed, same result); ties in r go to the smaller n_c.

mode="improved" (default) keeps the neighbour-cluster idea but replaces the EM-GMM sweep: a
GMM on uniform-density bars splits them at seed-dependent places, and the ratio r prefers the
three-cluster split of an I-shape (the thesis's stated failure). Instead `bar_strips` fits the
physical bars as strips by sequential RANSAC, makes the overlaps of strips the cross areas and
the rest of each strip its bar members, and neighbour borders (>= l_b) are then computed as in
the faithful mode and reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.cloud import raster_shape
from perception.errors import InputError, PerceptionError

MODES = ("improved", "faithful")


@dataclass(frozen=True)
class Cluster:
    """One segment: `kind` "bar" or "cross"; points (k, 2) and centroid (2,) in metres."""

    id: int
    kind: str
    points_xy: np.ndarray
    centroid_xy: np.ndarray
    n_neighbours: int = 0


@dataclass(frozen=True)
class Segmentation:
    """The clusters of a structure cloud and the values that chose them."""

    clusters: tuple[Cluster, ...]
    mode: str
    n_components: int
    labels: np.ndarray  # (N,) cluster id of every input point
    neighbours: tuple[tuple[int, int, float], ...]  # (a, b, border length [m]) with border >= l_b
    ratios: dict[int, float]  # faithful mode: r of Eq. 4.1 per n_c (empty in improved mode)

    @property
    def bars(self) -> tuple[Cluster, ...]:
        return tuple(c for c in self.clusters if c.kind == "bar")

    @property
    def cross_areas(self) -> tuple[Cluster, ...]:
        return tuple(c for c in self.clusters if c.kind == "cross")

    def to_dict(self) -> dict:
        return {
            "mode": self.mode,
            "n_components": self.n_components,
            "clusters": [
                {
                    "id": c.id,
                    "kind": c.kind,
                    "centroid": c.centroid_xy.tolist(),
                    "n_points": int(len(c.points_xy)),
                    "n_neighbours": c.n_neighbours,
                }
                for c in self.clusters
            ],
            "bars": [c.id for c in self.bars],
            "cross_areas": [c.id for c in self.cross_areas],
            "neighbours": [list(n) for n in self.neighbours],
        }


def check_points_xy(points_xy: np.ndarray, minimum: int = 3) -> np.ndarray:
    """`points_xy` as a finite (N, 2) float array with N >= `minimum`, else InputError."""
    try:
        xy = np.array(points_xy, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"points_xy are not numeric: {exc}") from None
    if xy.ndim != 2 or xy.shape[1] != 2:
        raise InputError(f"points_xy must have shape (N, 2), got {xy.shape}")
    if not np.isfinite(xy).all():
        raise InputError("points_xy hold NaN or infinite values")
    if xy.shape[0] < minimum:
        raise InputError(f"segmentation needs at least {minimum} points, got {xy.shape[0]}")
    if np.linalg.matrix_rank(xy - xy.mean(axis=0), tol=1e-9) < 2:
        raise InputError("points_xy are collinear: no structure to segment")
    return xy


def border_lengths(
    xy: np.ndarray, labels: np.ndarray, cell_m: float
) -> dict[tuple[int, int], float]:
    """Length [m] of the border between every pair of labels, on a raster of cell `cell_m`."""
    ij = np.rint((xy - xy.min(axis=0)) / cell_m).astype(np.int64)
    shape = raster_shape(ij.max(axis=0) + 1, cell_m)
    grid = np.full(shape, -1, dtype=np.int64)
    grid[ij[:, 0], ij[:, 1]] = labels
    out: dict[tuple[int, int], float] = {}
    for a, b in ((grid[1:, :], grid[:-1, :]), (grid[:, 1:], grid[:, :-1])):
        m = (a >= 0) & (b >= 0) & (a != b)
        if not m.any():
            continue
        pairs = np.stack([np.minimum(a[m], b[m]), np.maximum(a[m], b[m])], axis=1)
        uniq, counts = np.unique(pairs, axis=0, return_counts=True)
        for (p, q), n in zip(uniq, counts, strict=True):
            out[(int(p), int(q))] = out.get((int(p), int(q)), 0.0) + float(n) * cell_m
    return out


def neighbour_counts(
    borders: dict[tuple[int, int], float], n: int, l_b: float
) -> tuple[np.ndarray, tuple[tuple[int, int, float], ...]]:
    """Neighbour count of each of `n` labels (borders >= l_b) and the neighbour pairs."""
    counts = np.zeros(n, dtype=int)
    pairs = []
    for (a, b), length in sorted(borders.items()):
        if length >= l_b:
            counts[a] += 1
            counts[b] += 1
            pairs.append((a, b, round(length, 4)))
    return counts, tuple(pairs)


def ratio_r(counts: np.ndarray) -> float:
    """Eq. 4.1 from the neighbour counts of one segmentation."""
    if counts.size == 0:
        return 0.0
    srt = np.sort(counts)[::-1]
    n_m = float(srt[0])
    n_s = float(srt[1]) if srt.size > 1 else 0.0
    if n_m + n_s == 0:
        return 0.0
    return n_m / (n_m + n_s) + n_m / counts.size


def segment(
    points_xy: np.ndarray,
    mode: str = "improved",
    seed: int = 0,
    n_range: tuple[int, int] = (2, 8),
    l_b: float = 0.15,
    cell_m: float | None = None,
) -> Segmentation:
    """Segment a projected structure cloud (N, 2) [m] into bar and cross-area clusters."""
    if mode not in MODES:
        raise InputError(f"unknown segmentation mode {mode!r} (choose from {', '.join(MODES)})")
    lo, hi = n_range
    if not 1 <= lo <= hi:
        raise InputError(f"n_range must satisfy 1 <= N_cmin <= N_cmax, got {n_range}")
    xy = check_points_xy(points_xy, minimum=max(3, hi))
    cell = cell_m if cell_m is not None else _cell_size(xy)
    if mode == "faithful":
        labels, ratios = _faithful_labels(xy, seed, lo, hi, l_b, cell)
        kinds = None
    else:
        from perception.bar_strips import decompose

        labels, kinds = decompose(xy, seed=seed, cell_m=cell)
        ratios = {}
    n = int(labels.max()) + 1
    counts, pairs = neighbour_counts(border_lengths(xy, labels, cell), n, l_b)
    if kinds is None:
        top = counts.max() if n else 0
        kinds = ["cross" if top >= 2 and c == top else "bar" for c in counts]
    clusters = tuple(
        Cluster(k, kinds[k], xy[labels == k], xy[labels == k].mean(axis=0), int(counts[k]))
        for k in range(n)
    )
    return Segmentation(clusters, mode, n, labels, pairs, ratios)


def _cell_size(xy: np.ndarray) -> float:
    """Raster cell [m]: about 1.5 times the median point spacing."""
    from scipy.spatial import cKDTree

    sample = xy[:: max(1, len(xy) // 2000)]
    d, _ = cKDTree(xy).query(sample, k=2)
    return float(max(1.5 * np.median(d[:, 1]), 1e-3))


def _faithful_labels(xy, seed, lo, hi, l_b, cell):
    from sklearn.mixture import GaussianMixture

    best_r, best_labels = -1.0, None
    ratios: dict[int, float] = {}
    for n_c in range(lo, min(hi, len(xy)) + 1):
        gmm = GaussianMixture(
            n_components=n_c,
            covariance_type="full",
            random_state=seed,
            max_iter=200,
            reg_covar=1e-6,
        )
        raw = gmm.fit_predict(xy)
        _, labels = np.unique(raw, return_inverse=True)  # drop components left without points
        n = int(labels.max()) + 1
        counts, _ = neighbour_counts(border_lengths(xy, labels, cell), n, l_b)
        r = ratio_r(counts)
        ratios[n_c] = r
        if r > best_r:
            best_r, best_labels = r, labels
    if best_labels is None:
        raise PerceptionError("EM-GMM produced no clustering")
    return best_labels, ratios
