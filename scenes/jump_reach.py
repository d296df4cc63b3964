"""The jump-random reach envelopes, from the scene's geometry alone: the honest one
(`nearest_placement`) and the pinned one (`pinned_placement`), each a nearest pair of pillar
tops; `scenes.random_jump` labels its draws with them (its docstring says how).

Placements (what the honest envelope models). A foot is its housing, a box 0.21 x 0.19 m from the
sole to the housing's top (`HOUSING_TOP_M`, wheels and magnet array inside that footprint),
and its pillar, a square prism `2 * PILLAR_RADIUS_M` across (around the pillar's cylinder) up
to joint 1. The clamped foot stands anywhere on the slab, the landing foot anywhere on the
face, each 1 cm inside its surface's edges, at any lateral position: the feet are then on
different surfaces and need only not overlap (in 3-D: housings and pillars of the one against
those of the other). The landing foot, pillar included, keeps 1 cm clear of the start slab's
body (slab and plinth down to the ground). Nothing else can collide: the target plate lies
beyond x = gap > 0 and rises away, the clamped foot stays 1 cm behind x = 0, and a foot on a
face no steeper than 90 deg stands above the target's near edge, above the ground.

Yaw. A foot's yaw moves neither pillar top (joint 1 stands on the foot's centre normal,
`models/ara.xml`); it changes only the footprint. Turned by psi from its surface's edges, a
footprint reaches a|cos psi| + b|sin psi| toward an edge (a = 0.105, b = 0.095 m): turned
across (90 deg) a foot stands 1 cm nearer the slab's edge or the face's near edge than
turned along, up to 2 cm of reach for the two feet, more than the 1 cm guard. So the
envelope tries each foot at 0 and at 90 deg, and no other yaw can do better: an oblique
footprint reaches at least b toward every edge (the side edges, 0.6 m apart or more, never
bind), and in the side view (x-z), which alone
decides clearing the slab (the slab runs across the whole face in y), it spans at least as
much as the 90 deg one, which it contains. The one constraint an oblique foot could ease is
the feet's overlap, and that binds only with the housings close together, the pillar tops
far inside reach (within 0.08 m of each other on 3000 random targets). The tests' brute
force over both yaws in 30 deg steps checks this on its targets.

Crossing. A foot cannot swing through the other one: while the first foot crosses, the clamped
foot stands beside its path (0.205 m across: a foot's width and 1.5 cm), or the crossing foot
was ahead of it from the start. Passing beside is well inside the arm's span, and the pillar
tops the arm can hold (at most `scenes.random_jump.SPAN_M` from the clamped one: a ball) form a
convex set, so a crossing never needs more reach than its touch-down; only the touch-down is
checked. Not modelled: the swing's swept volume (against the clamped foot, the edges, the arm's
own links), joint limits and torques, and the second foot's crossing (it then moves on one
plane).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from scenes.random_jump import JumpDraw

START_TOP_M = 0.30  # the start slab's top: the lowest target (-0.15 m) stays above the ground
START_HALF_M = (0.8, 0.4)  # the start slab's half sizes; its far edge is at x = 0
FOOT_LENGTH_M, FOOT_WIDTH_M, FOOT_HEIGHT_M = 0.21, 0.19, 0.112
HOUSING_TOP_M = FOOT_HEIGHT_M + 0.02  # sole to the housing's top (0.02 m of wheels below it)
PILLAR_RADIUS_M = 0.03
MARGIN_M = 0.01
PILLAR_M = FOOT_HEIGHT_M + 0.02 + 0.163  # sole to the top of the pillar (joint 1 / joint 6)
BESIDE_M = FOOT_WIDTH_M + 0.015  # the pinned envelope: the clamped foot this far across
STEP_M = 0.001  # landing positions up the face are tried this far apart
# a foot's yaw on its surface (deg), its half extents along and across the surface's x
YAWS = ((90.0, FOOT_WIDTH_M / 2, FOOT_LENGTH_M / 2), (0.0, FOOT_LENGTH_M / 2, FOOT_WIDTH_M / 2))


@dataclass(frozen=True)
class Placement:
    """The nearest pair of feet (world frame, m; yaws in deg from the surface's own x axis:
    the slab's x, the face's slope)."""

    clamped_xy: tuple[float, float]  # the clamped foot's centre on the slab
    clamped_yaw_deg: float
    landing_up_m: float  # the landing foot's centre up the face from its near edge
    landing_y_m: float  # and across it
    landing_yaw_deg: float
    clamped_pillar: tuple[float, float, float]  # pillar tops
    landing_pillar: tuple[float, float, float]
    reach_m: float


def _frame(angle_deg: float) -> tuple[np.ndarray, np.ndarray]:
    a = np.radians(angle_deg)
    ascent = np.array([np.cos(a), 0.0, np.sin(a)])
    normal = np.array([-np.sin(a), 0.0, np.cos(a)])
    return ascent, normal


def _side_rects(
    centres: np.ndarray, ascent: np.ndarray, normal: np.ndarray, half: float, h0: float, h1: float
) -> np.ndarray:
    """Side views (N, 4, 2) (x, z) of boxes on the face at `centres` (N, 2): `half` either way
    along `ascent`, from `h0` to `h1` along `normal` (ascent, normal: x-z unit vectors)."""
    offsets = np.array(
        [sa * half * ascent + h * normal for sa, h in ((-1, h0), (1, h0), (1, h1), (-1, h1))]
    )
    return centres[:, None, :] + offsets[None]


def _meets_box(rects: np.ndarray, axes: tuple[np.ndarray, ...], lo: np.ndarray, hi: np.ndarray):
    """(N,) True where the rectangles (N, 4, 2), with edges along `axes`, meet the axis-aligned
    box [lo, hi] (x, z) by more than touching (separating axes)."""
    box = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    meets = np.ones(len(rects), dtype=bool)
    for axis in (np.array([1.0, 0.0]), np.array([0.0, 1.0]), *axes):
        r, b = rects @ axis, box @ axis
        meets &= (r.max(axis=1) > b.min()) & (r.min(axis=1) < b.max())
    return meets


def _band_x(rects: np.ndarray, bands: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x extent (lo, hi), each (N, B), of the convex polygons (N, K, 2) cut to each band
    z0 <= z <= z1 of `bands` (B, 2); lo = inf, hi = -inf where a polygon misses a band."""
    x, z = rects[..., 0, None], rects[..., 1, None]  # (N, K, 1)
    following = np.roll(np.arange(rects.shape[1]), -1)
    xn, zn = x[:, following], z[:, following]
    z0, z1 = bands[:, 0], bands[:, 1]
    points, valid = [np.broadcast_to(x, z.shape[:2] + (len(bands),))], [(z >= z0) & (z <= z1)]
    dz = zn - z
    flat = dz == 0
    for level in (z0, z1):
        u = (level - z) / np.where(flat, 1.0, dz)
        points.append(x + u * (xn - x))
        valid.append(~flat & (u >= 0) & (u <= 1))
    points, valid = np.concatenate(points, axis=1), np.concatenate(valid, axis=1)
    lo = np.where(valid, points, np.inf).min(axis=1)
    hi = np.where(valid, points, -np.inf).max(axis=1)
    return lo, hi


def _touchdowns(
    centres: np.ndarray,
    frame: tuple[np.ndarray, np.ndarray],
    landing: tuple[float, float],
    clamped: tuple[float, float],
    room_y: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Landing feet at `centres` (N, 2) (x, z) on the face (`frame`: its ascent and normal in
    x-z), half extents `landing` (along the slope, across), against a clamped foot of half
    extents `clamped` (along x, across), the two at most `room_y` apart across: the nearest
    pillar-top distance of each (inf: none), the clamped foot's x there and how far across
    the two are set apart (each (N,)).

    The clamped foot's best x is exact: its pillar top straight across from the landing one,
    or the nearest end of the slab's room, or an end of a stretch of x where the feet would
    overlap unless set apart across (by the two parts' half widths), whichever is nearest."""
    ascent, normal = frame
    (l_along, l_across), (c_along, c_across) = landing, clamped
    hx = START_HALF_M[0]
    pillars = centres + PILLAR_M * normal
    parts = (  # the landing foot's side views and half widths across: housing, pillar
        (_side_rects(centres, ascent, normal, l_along, 0.0, HOUSING_TOP_M), l_across),
        (
            _side_rects(centres, ascent, normal, PILLAR_RADIUS_M, HOUSING_TOP_M, PILLAR_M),
            PILLAR_RADIUS_M,
        ),
    )
    slab_lo = np.array([-2 * hx - MARGIN_M, -MARGIN_M])
    slab_hi = np.array([MARGIN_M, START_TOP_M + MARGIN_M])
    clear = np.ones(len(centres), dtype=bool)
    # a landing foot wholly beyond x = MARGIN_M meets neither the slab nor the clamped foot
    near = min(rects[..., 0].min() for rects, _ in parts) <= MARGIN_M
    for rects, _ in parts if near else ():
        clear &= ~_meets_box(rects, (ascent, normal), slab_lo, slab_hi)
    top = START_TOP_M + PILLAR_M
    clamped_parts = (  # the clamped foot's z bands, half extents along x and across
        (START_TOP_M, START_TOP_M + HOUSING_TOP_M, c_along, c_across),
        (START_TOP_M + HOUSING_TOP_M, top, PILLAR_RADIUS_M, PILLAR_RADIUS_M),
    )
    x_lo, x_hi = -2 * hx + c_along + MARGIN_M, -(c_along + MARGIN_M)
    # the open stretches (a, b) of the clamped foot's x where one of its parts meets one of
    # the landing foot's, and how far across that pair must be set apart there
    bands = np.array([part[:2] for part in clamped_parts])
    stretches = []
    for rects, across in parts if near else ():
        lo, hi = _band_x(rects, bands)
        for k, (_, _, half_x, half_y) in enumerate(clamped_parts):
            stretches.append((lo[:, k] - half_x, hi[:, k] + half_x, half_y + across))
    n = len(centres)
    x = np.column_stack(
        [pillars[:, 0], np.full(n, x_lo), np.full(n, x_hi)]
        + [end for a, b, _ in stretches for end in (a, b)]
    )
    x = np.clip(x, x_lo, x_hi)
    apart = np.zeros_like(x)
    for a, b, need in stretches:
        inside = (x > a[:, None]) & (x < b[:, None])
        apart = np.where(inside, np.maximum(apart, need), apart)
    dist = np.sqrt((pillars[:, :1] - x) ** 2 + (pillars[:, 1:] - top) ** 2 + apart**2)
    dist = np.where(clear[:, None] & (apart <= room_y), dist, np.inf)
    k = np.argmin(dist, axis=1)
    rows = np.arange(n)
    return dist[rows, k], x[rows, k], apart[rows, k]


def nearest_placement(draw: JumpDraw) -> Placement | None:
    """The nearest pair of pillar tops over every clamped foot on the start slab and every
    touch-down on the target face (see the module docstring and `scenes.random_jump`'s); None if
    no foot fits the face.

    Landing positions up the face are `STEP_M` apart (the reach found is within about STEP_M
    of the exact one), each foot at 0 and 90 deg. No clamped foot is nearer to a landing pillar
    top than the slab's room straight across from it, so positions are tried nearest by
    that bound first, and the rest left once the bound passes the best pair found."""
    ascent, normal = (v[[0, 2]] for v in _frame(draw.angle_deg))
    edge = np.array([draw.gap_m, START_TOP_M + draw.height_m])
    hx, hy = START_HALF_M
    top = START_TOP_M + PILLAR_M
    best: Placement | None = None
    for l_yaw, l_along, l_across in YAWS:
        lo, hi = l_along + MARGIN_M, draw.length_m - l_along - MARGIN_M
        room_l = draw.width_m / 2 - l_across - MARGIN_M  # the landing centre's room across
        if hi < lo or room_l < 0:
            continue
        up = np.append(np.arange(lo, hi, STEP_M), hi)
        centres = edge + up[:, None] * ascent
        pillars = centres + PILLAR_M * normal
        for c_yaw, c_along, c_across in YAWS:
            room_c = hy - c_across - MARGIN_M
            x_lo, x_hi = -2 * hx + c_along + MARGIN_M, -(c_along + MARGIN_M)
            bound = np.hypot(
                pillars[:, 0] - np.clip(pillars[:, 0], x_lo, x_hi), pillars[:, 1] - top
            )
            order = np.argsort(bound, kind="stable")
            start, size = 0, 32
            while start < len(order) and bound[order[start]] < (best.reach_m if best else np.inf):
                rows = order[start : start + size]
                start, size = start + size, 4 * size
                dist, x, apart = _touchdowns(
                    centres[rows],
                    (ascent, normal),
                    (l_along, l_across),
                    (c_along, c_across),
                    room_c + room_l,
                )
                i = int(np.argmin(dist))
                if not np.isfinite(dist[i]) or (best is not None and dist[i] >= best.reach_m):
                    continue
                j, d = rows[i], float(apart[i])
                y_l = min(room_l, max(d / 2, d - room_c))  # set apart across within both rooms
                best = Placement(
                    clamped_xy=(float(x[i]), y_l - d),
                    clamped_yaw_deg=c_yaw,
                    landing_up_m=float(up[j]),
                    landing_y_m=y_l,
                    landing_yaw_deg=l_yaw,
                    clamped_pillar=(float(x[i]), y_l - d, top),
                    landing_pillar=(float(pillars[j, 0]), y_l, float(pillars[j, 1])),
                    reach_m=float(dist[i]),
                )
    return best


def _inside_start(points: np.ndarray, clearance: float = MARGIN_M) -> np.ndarray:
    """Points (N, 3) inside the start slab's body (with its plinth, down to the ground)."""
    hx, hy = START_HALF_M
    return (
        (points[:, 0] < clearance)
        & (points[:, 0] > -2 * hx - clearance)
        & (np.abs(points[:, 1]) < hy + clearance)
        & (points[:, 2] < START_TOP_M + clearance)
    )


def _foot_corners(centres: np.ndarray, ascent: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """The 8 corners (N, 8, 3) of feet standing on the face at `centres` (N, 3), along its
    slope, from the sole to `FOOT_HEIGHT_M`."""
    side = np.cross(normal, ascent)
    offsets = np.array(
        [
            sx * FOOT_LENGTH_M / 2 * ascent + sy * FOOT_WIDTH_M / 2 * side + h * normal
            for sx in (-1, 1)
            for sy in (-1, 1)
            for h in (0.0, FOOT_HEIGHT_M)
        ]
    )
    return centres[:, None, :] + offsets[None]


def pinned_placement(draw: JumpDraw) -> Placement | None:
    """The conservative envelope's pair (see `scenes.random_jump`'s docstring): the clamped
    foot at the slab's edge, `BESIDE_M` across from the landing lane, both feet along x; the
    landing foot up the face (2 mm steps) nearest to it whose box and pillar top keep clear of
    the slab's body. None if no landing position keeps clear."""
    ascent, normal = _frame(draw.angle_deg)
    edge = np.array([draw.gap_m, 0.0, START_TOP_M + draw.height_m])
    base_x = -(FOOT_LENGTH_M / 2 + MARGIN_M)  # a clamped foot as far out as the slab allows
    base_pillar = np.array([base_x, BESIDE_M, START_TOP_M + PILLAR_M])
    lo = FOOT_LENGTH_M / 2 + MARGIN_M
    s = np.arange(lo, draw.length_m - lo + 1e-9, 0.002)
    if not len(s):
        return None
    centres = edge + s[:, None] * ascent
    corners = _foot_corners(centres, ascent, normal)
    clear = ~_inside_start(corners.reshape(-1, 3)).reshape(len(s), -1).any(axis=1)
    pillars = centres + PILLAR_M * normal
    clear &= (pillars[:, 2] >= 0.0) & ~_inside_start(pillars)
    if not clear.any():
        return None
    dist = np.where(clear, np.linalg.norm(pillars - base_pillar, axis=1), np.inf)
    j = int(np.argmin(dist))
    return Placement(
        clamped_xy=(float(base_x), float(BESIDE_M)),
        clamped_yaw_deg=0.0,
        landing_up_m=float(s[j]),
        landing_y_m=0.0,
        landing_yaw_deg=0.0,
        clamped_pillar=tuple(float(v) for v in base_pillar),
        landing_pillar=tuple(float(v) for v in pillars[j]),
        reach_m=float(dist[j]),
    )
