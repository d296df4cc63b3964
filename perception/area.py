"""Algorithm 2 of the thesis: area checking and foot pose estimation on a planar surface.

All geometry is in the plane's own 2-D coordinates (see `boundary.plane_basis`). The thesis's
test is `thesis_check`: for each of the n boundary points closest to the centroid it builds a
foot rectangle (corners and edge midpoints, R) and accepts it if, for every r in R, r is nearer
the centroid than its m closest boundary points, or farther by less than the fraction t.

Departures, each because the thesis's version can accept a foot that overhangs the steel:

- the rectangle is w wide across e_x and l long, and runs from N_i towards the centroid (read
  literally, line 8-11 of the algorithm builds it outwards from N_i, 2w wide);
- acceptance is exact containment of the foot rectangle in the ordered outline with holes
  (`boundary.outline_polygon`) shrunk by `margin_m`, not the distance test (which passes points
  over a hole or a notch, and on non-convex plates whenever the boundary bends inwards). The
  thesis's verdict is still computed and reported (`thesis_accepts`);
- candidates are not only the thesis's n rectangles (moved inwards by the margin) but the
  outline's pole of inaccessibility, the centroid and a grid of centres, each in a fan of
  orientations; the first group with a fitting foot wins, and in it the pose farthest from the
  outline's edge;
- the position is the rectangle's centre (the thesis shifts it by l/4 along y for its robot).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
from scipy.spatial import cKDTree
from shapely.geometry import MultiPolygon, Polygon
from shapely.ops import polylabel

from perception.errors import InputError

FOOT_W_L_M = (0.19, 0.21)  # the ARA foot: width, length [m]


@dataclass(frozen=True)
class AreaConfig:
    """Algorithm 2 parameters (thesis defaults n=5, m=3, t=0.02) and the safety additions."""

    n_closest: int = 5
    m_closest: int = 3
    tolerance: float = 0.02
    margin_m: float = 0.0
    grid_step_m: float = 0.01
    angle_step_deg: float = 5.0
    max_grid_centres: int = 600


@dataclass(frozen=True)
class FootPlacement:
    """A foot rectangle in plane coordinates: centre (2,) [m], yaw [rad] of its length axis."""

    centre_xy: np.ndarray
    yaw_rad: float
    clearance_m: float  # distance from the rectangle to the outline's edge [m]
    source: str  # "thesis", "pole", "centroid" or "grid"
    thesis_accepts: bool | None = None  # Algorithm 2's own verdict for thesis candidates


@dataclass(frozen=True)
class AreaResult:
    """S_am and the chosen placement, with Algorithm 2's intermediate values."""

    available: bool
    placement: FootPlacement | None
    thesis_available: bool  # Algorithm 2's verdict on its own rectangles
    candidates_tested: int
    nearest_boundary_xy: np.ndarray = field(repr=False)  # N_clos (n, 2)


def foot_rectangles(centres: np.ndarray, yaws: np.ndarray, w: float, l: float) -> np.ndarray:
    """Corners (K, 4, 2) of rectangles l long along yaw and w wide, centred at `centres` (K, 2)."""
    ex = np.stack([np.cos(yaws), np.sin(yaws)], axis=1)
    ey = np.stack([-ex[:, 1], ex[:, 0]], axis=1)
    hl, hw = (l / 2) * ex, (w / 2) * ey
    c = np.asarray(centres, dtype=np.float64)
    return np.stack([c + hl + hw, c - hl + hw, c - hl - hw, c + hl - hw], axis=1)


def thesis_check(
    corners: np.ndarray, boundary_xy: np.ndarray, centroid_xy: np.ndarray, m: int, t: float
) -> bool:
    """Lines 12-20 of Algorithm 2 for one rectangle's corners (4, 2)."""
    mids = (corners + np.roll(corners, -1, axis=0)) / 2
    r = np.vstack([corners, mids])
    k = min(m, boundary_xy.shape[0])
    _, idx = cKDTree(boundary_xy).query(r, k=k)
    q = boundary_xy[np.asarray(idx).reshape(len(r), k)]
    d_r = np.linalg.norm(r - centroid_xy, axis=1)
    d_q = np.linalg.norm(q - centroid_xy, axis=2).mean(axis=1)
    ok = (d_r < d_q) | ((d_r - d_q) / np.maximum(d_r, 1e-12) < t)
    return bool(ok.all())


def find_foot_placement(
    outline: Polygon | MultiPolygon,
    boundary_xy: np.ndarray,
    centroid_xy: np.ndarray,
    foot: tuple[float, float] = FOOT_W_L_M,
    config: AreaConfig | None = None,
) -> AreaResult:
    """S_am: a foot (w, l) [m] placement inside `outline`, or none (`available` False)."""
    cfg = config or AreaConfig()
    w, l = (float(foot[0]), float(foot[1]))
    if not (w > 0 and l > 0 and np.isfinite([w, l]).all()):
        raise InputError(f"foot size must be two positive lengths (w, l) [m], got {foot}")
    b = np.asarray(boundary_xy, dtype=np.float64).reshape(-1, 2)
    c = np.asarray(centroid_xy, dtype=np.float64).reshape(2)
    empty = AreaResult(False, None, False, 0, np.empty((0, 2)))
    if outline.is_empty or b.shape[0] < 3:
        return empty
    safe = outline.buffer(-cfg.margin_m, join_style="mitre") if cfg.margin_m > 0 else outline
    if safe.is_empty:
        return empty
    shapely.prepare(safe)
    order = np.argsort(np.linalg.norm(b - c, axis=1))[: cfg.n_closest]
    nearest = b[order]
    fan = np.radians(np.arange(0.0, 180.0, cfg.angle_step_deg))
    tested = 0
    thesis_any = False
    for source, centres, yaws in _candidate_groups(safe, nearest, c, w, l, fan, cfg):
        corners = foot_rectangles(centres, yaws, w, l)
        tested += len(corners)
        rects = shapely.polygons(corners)
        inside = shapely.contains(safe, rects)
        verdicts: list[bool | None] = [None] * len(corners)
        if source == "thesis":
            verdicts = [thesis_check(k, b, c, cfg.m_closest, cfg.tolerance) for k in corners]
            thesis_any = any(verdicts)
        if inside.any():
            hits = np.flatnonzero(inside)
            clear = shapely.distance(rects[hits], safe.boundary)
            j = hits[int(np.argmax(clear))]
            place = FootPlacement(
                centres[j], float(yaws[j]), float(clear.max()) + cfg.margin_m, source, verdicts[j]
            )
            return AreaResult(True, place, thesis_any, tested, nearest)
    return AreaResult(False, None, thesis_any, tested, nearest)


def _candidate_groups(safe, nearest, c, w, l, fan, cfg):
    """Candidate (centres, yaws) groups in order of preference."""
    # Thesis rectangles: from N_i inwards along e_x = (C - N_i)/|C - N_i|, l long, w wide.
    d = c - nearest
    norm = np.linalg.norm(d, axis=1)
    ok = norm > 1e-9
    if ok.any():
        ex = d[ok] / norm[ok, None]
        centres = nearest[ok] + ex * (l / 2 + cfg.margin_m)
        yield "thesis", centres, np.arctan2(ex[:, 1], ex[:, 0])
    parts = list(getattr(safe, "geoms", [safe]))
    biggest = max(parts, key=lambda g: g.area)
    pole = polylabel(biggest, tolerance=0.002)
    axes = _edge_yaws(biggest)
    yaws = np.unique(np.concatenate([fan, axes]))
    pole_xy = np.array([[pole.x, pole.y]])
    yield "pole", np.repeat(pole_xy, len(yaws), 0), yaws
    yield "centroid", np.repeat(c[None], len(yaws), 0), yaws
    core = safe.buffer(-min(w, l) / 2)
    if core.is_empty:
        return
    x0, y0, x1, y1 = core.bounds
    gx, gy = np.meshgrid(
        np.arange(x0, x1 + 1e-9, cfg.grid_step_m), np.arange(y0, y1 + 1e-9, cfg.grid_step_m)
    )
    g = np.stack([gx.ravel(), gy.ravel()], axis=1)
    g = g[shapely.contains_xy(core, g[:, 0], g[:, 1])]
    g = g[np.argsort(np.linalg.norm(g - c, axis=1))][: cfg.max_grid_centres]
    if len(g):
        k = len(yaws)
        for start in range(0, len(g), 50):
            chunk = g[start : start + 50]
            yield "grid", np.repeat(chunk, k, 0), np.tile(yaws, len(chunk))


def _edge_yaws(poly: Polygon) -> np.ndarray:
    """Directions [rad, mod pi] of the outline's longest edges and of its minimum rectangle."""
    ring = np.asarray(poly.exterior.coords)
    seg = np.diff(ring, axis=0)
    lengths = np.linalg.norm(seg, axis=1)
    top = seg[np.argsort(lengths)[::-1][:4]]
    rect = np.asarray(shapely.minimum_rotated_rectangle(poly).exterior.coords)
    e = rect[1] - rect[0] if len(rect) > 1 else np.array([1.0, 0.0])
    dirs = np.vstack([top, e[None]])
    return np.mod(np.arctan2(dirs[:, 1], dirs[:, 0]), np.pi)
