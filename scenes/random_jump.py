"""A seeded random jump world: a start slab and one steel target plate, labelled feasible or not.

The draw (issue 5, `jump-random`): the target plate rises away from the robot at an angle of
0-90 deg to the start slab, its near edge -0.15 to +0.15 m above the start slab's top and a
gap of 0.05-0.8 m beyond the slab's edge; one draw in four is a small plate (0.10-0.45 m a
side: no room for the robot). The start pose (distance to the edge, lateral offset, yaw), the
depth sensor's noise, each magnet array's force (+-20 %) and the steel's friction (0.4-0.8)
are drawn too and travel in the truth's `params`.

The label is the ground truth a jump is scored against, decided from the scene's geometry
alone (never from the robot's planner):

- *too small*: the plate cannot hold the robot in its mobile configuration (two feet 0.5 m
  apart, each 0.21 x 0.19 m, 1 cm margin);
- *reach*: the arm spans at most `SPAN_M` (0.5 m: joint 1 to joint 6, the sum of the five link
  offsets between them, arm straight) between the tops of the two feet's pillars (sole to
  joint 1 / joint 6: `PILLAR_M`, on the normal through the foot's centre). Two envelopes
  measure the pillar-top distance a jump needs, and the label takes each where it is sure:

  - the *honest* envelope (`nearest_placement`, `Label.reach_m`): the nearest pair of pillar
    tops over every placement of a clamped foot on the start slab and every touch-down of
    the other foot on the target face (below). No jump needs less, so `reach_m >= SPAN_M +
    GUARD_OUT_M` is *beyond reach*: no way of standing brings the pillar tops within the
    straight arm's span, with 1 cm to spare for what the envelope approximates (its 1 mm
    steps up the face, the pillar's cylinder as the square prism round it);
  - the *pinned* envelope (`pinned_placement`, `Label.pinned_reach_m`): one way of standing,
    the clamped foot at the slab's edge `BESIDE_M` (0.205 m) across from the landing foot's
    lane, both feet along x, the nearest landing up the face that keeps clear of the slab.
    *Within reach* is `pinned_reach_m <= SPAN_M - GUARD_IN_M` and `reach_m` there too: a
    placement the arm spans 6 cm short of straight, out of the singular stretch where joint
    limits and the 45 N m of the pitch joints decide. The pinned pair's own clearance test is
    cruder (a box to the foot's 0.112 m and the pillar's top point): on a few low, shallow
    targets near the slab its pair would graze the slab in the honest model, and the honest
    pair, 6 cm inside the span as well, is the placement that stands there. The pinned
    envelope was never nearer than the honest one where tried (3.9-21 cm farther on 1,000
    seeds' draws and on 200 seeds' 41 grid gaps each), but the label does not rely on it.

  Between the two, pinned beyond `SPAN_M - GUARD_IN_M` and honest short of `SPAN_M +
  GUARD_OUT_M`, is the exclusion band: `label` says *undecided* there, and the generator
  never leaves a draw in it. In gaps (1 m x 0.7 m plate): a level plate at the slab's
  height is within reach up to 0.159 m and beyond from 0.300 m; a 45 deg plate up to 0.401
  and from 0.540 m; a wall up to 0.569 and from 0.700 m. Geometry alone cannot tell a target
  in the band: the robot may land it by standing as the pinned envelope does not (trial 46
  of `ara-sim bench jump`, first drawn 0.516 m pinned, 0.455 m honest, landed cleanly) or
  find it out of reach (a stretched arm, joint limits, torques).

Why this label is honest. It is a labelled test set with an exclusion band, as a classifier is
tested with a margin about its decision boundary: every target kept carries a label its
geometry proves, a placement 6 cm inside the arm's span for *within reach*, no placement
within 1 cm beyond it for *beyond reach*; targets whose truth the geometry cannot tell are
left out of the set, never guessed. A robot is then blamed only for refusing a target it
could stand to or for attempting one no placement reaches. The cost, stated: the set says
nothing about the robot in the band, where landing and refusing are both defensible. A draw
in the band has its gap drawn again (`draw_jump`), from the decided gaps of the kind first
drawn: rejection sampling, so the beyond-reach gaps kept are as if drawn from the honest
envelope's alone, and the within-reach ones are the pinned envelope's as before (the
generator never offers gaps only the honest envelope reaches: steep plates far out, where
the robot's camera does not see them). Only draws that land in the band change: 14 of the
200 of `ara-sim bench jump` (67 of a batch's first 1,000), all first drawn beyond reach by the
pinned envelope.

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

Crossing. A foot cannot swing through the other one: while the first foot crosses, the
clamped foot stands beside its path (0.205 m across: a foot's width and 1.5 cm), or the
crossing foot was ahead of it from the start. Passing beside is well inside the arm's span,
and the pillar tops the arm can hold (at most `SPAN_M` from the clamped one: a ball) form a
convex set, so a crossing never needs more reach than its touch-down; only the touch-down
is checked. Not modelled: the swing's swept volume (against the clamped foot, the edges,
the arm's own links), joint limits and torques, and the second foot's crossing (it then
moves on one plane).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

from ara_sim import ConfigError
from scenes.truth import SceneTruth, SteelSurface
from scenes.world import SceneSpec, StaticPiece, frame_quat

START_TOP_M = 0.30  # the start slab's top: the lowest target (-0.15 m) stays above the ground
START_HALF_M = (0.8, 0.4)  # the start slab's half sizes; its far edge is at x = 0
FOOT_LENGTH_M, FOOT_WIDTH_M, FOOT_HEIGHT_M = 0.21, 0.19, 0.112
HOUSING_TOP_M = FOOT_HEIGHT_M + 0.02  # sole to the housing's top (0.02 m of wheels below it)
PILLAR_RADIUS_M = 0.03
MARGIN_M = 0.01
SPACING_M = 0.5  # foot centres in the mobile configuration
PILLAR_M = FOOT_HEIGHT_M + 0.02 + 0.163  # sole to the top of the pillar (joint 1 / joint 6)
SPAN_M = 0.089 + 0.085 + 0.152 + 0.085 + 0.089  # joint 1 to joint 6 axes, arm straight
GUARD_IN_M = 0.06
GUARD_OUT_M = 0.01
BESIDE_M = FOOT_WIDTH_M + 0.015  # the pinned envelope: the clamped foot this far across
STEP_M = 0.001  # landing positions up the face are tried this far apart
GAP_RANGE_M = (0.05, 0.8)
ANGLE_RANGE_DEG = (0.0, 90.0)
HEIGHT_RANGE_M = (-0.15, 0.15)
# a foot's yaw on its surface (deg), its half extents along and across the surface's x
YAWS = ((90.0, FOOT_WIDTH_M / 2, FOOT_LENGTH_M / 2), (0.0, FOOT_LENGTH_M / 2, FOOT_WIDTH_M / 2))
REASON_SMALL = "target too small for the robot"
REASON_WITHIN = "within reach"
REASON_BEYOND = "target beyond the arm's reach"
REASON_BAND = "undecided: between the pinned and the honest envelope"


@dataclass(frozen=True)
class JumpDraw:
    """One trial's random parameters (lengths in m, angles in deg)."""

    angle_deg: float
    height_m: float  # the target's near edge above the start slab's top
    gap_m: float  # start slab edge to the target's near edge, along x
    length_m: float  # the target face up its slope
    width_m: float  # the target face across
    thickness_m: float
    spawn_back_m: float  # front foot centre to the start slab's edge
    spawn_y_m: float
    spawn_yaw_deg: float
    noise_scale: float  # depth noise relative to the Xtion's
    magnet_scale: tuple[float, float]
    friction: float
    want_feasible: bool


@dataclass(frozen=True)
class Label:
    feasible: bool
    reason: str
    reach_m: float  # the honest envelope's nearest pillar-top distance (inf: no placement)
    pinned_reach_m: float  # the pinned envelope's (inf: no placement)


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
    touch-down on the target face (see the module docstring); None if no foot fits the face.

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
    """The conservative envelope's pair (see the module docstring): the clamped foot at the
    slab's edge, `BESIDE_M` across from the landing lane, both feet along x; the landing foot
    up the face (2 mm steps) nearest to it whose box and pillar top keep clear of the slab's
    body. None if no landing position keeps clear."""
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


def _too_small(draw: JumpDraw) -> bool:
    need_length = SPACING_M + FOOT_LENGTH_M + 2 * MARGIN_M
    need_width = FOOT_WIDTH_M + 2 * MARGIN_M
    return draw.length_m < need_length or draw.width_m < need_width


def _reach(placement: Placement | None) -> float:
    return placement.reach_m if placement is not None else float("inf")


def label(draw: JumpDraw) -> Label:
    """Feasible, infeasible or undecided from the geometry alone (see the module docstring):
    beyond reach if even the honest envelope's nearest pair is `GUARD_OUT_M` past the span,
    within reach if the pinned pair and the honest one are `GUARD_IN_M` inside it; undecided
    (the exclusion band, never drawn) otherwise."""
    if _too_small(draw):
        return Label(False, REASON_SMALL, float("inf"), float("inf"))
    nearest = _reach(nearest_placement(draw))
    pinned = _reach(pinned_placement(draw))
    if nearest >= SPAN_M + GUARD_OUT_M:
        return Label(False, REASON_BEYOND, nearest, pinned)
    if pinned <= SPAN_M - GUARD_IN_M and nearest <= SPAN_M - GUARD_IN_M:
        return Label(True, REASON_WITHIN, nearest, pinned)
    return Label(False, REASON_BAND, nearest, pinned)


def _pinned_reach_at(base: JumpDraw, gap: float) -> float:
    return _reach(pinned_placement(replace(base, gap_m=gap)))


def _gap_from(rng: np.random.Generator, pool: np.ndarray, step: float, keep) -> float:
    """A gap from the grid gaps `pool`, jittered up to half a `step` either way; back to the
    nearest gap of the pool if the jittered one fails `keep` (gap -> bool)."""
    g0, g1 = GAP_RANGE_M
    gap = float(np.clip(rng.choice(pool) + rng.uniform(-0.5, 0.5) * step, g0, g1))
    if not keep(gap):
        gap = float(pool[np.argmin(np.abs(pool - gap))])
    return gap


@dataclass
class _FirstDraw:
    """A draw with its gap from the pinned envelope alone, and what drawing again needs."""

    draw: JumpDraw
    rng: np.random.Generator  # the trial's generator, where the draw left it
    grid: np.ndarray | None  # the grid gaps (m; None for a small plate)
    near: bool  # drawn from the pinned envelope's gaps within reach


def _first_draw(seed: int) -> _FirstDraw:
    """The random parameters of trial `seed`, the gap drawn from the pinned envelope's gaps:
    within reach or beyond it, on 41 gaps over the range, then jittered up to half a grid
    step (a jittered gap in the pinned envelope's own guard band steps back to its grid gap)."""
    rng = np.random.default_rng([seed, 0x1A3])
    angle = float(rng.uniform(*ANGLE_RANGE_DEG))
    height = float(rng.uniform(*HEIGHT_RANGE_M))
    small = bool(rng.random() < 0.25)
    if small:
        length, width = (float(v) for v in rng.uniform(0.10, 0.45, 2))
    else:
        length, width = float(rng.uniform(0.9, 1.1)), float(rng.uniform(0.6, 0.8))
    want_feasible = bool(rng.random() < 0.5)
    steep = angle / 90.0
    base = JumpDraw(
        angle_deg=angle,
        height_m=height,
        gap_m=0.0,
        length_m=length,
        width_m=width,
        thickness_m=float(rng.uniform(0.012, 0.02)),
        # near-parallel targets are seen from farther back (the camera sees nothing within
        # 0.45 m); a wall ahead from closer, or its upper part leaves the image
        spawn_back_m=float(0.85 - 0.3 * steep + rng.uniform(-0.05, 0.05)),
        spawn_y_m=float(rng.uniform(-0.03, 0.03)),
        spawn_yaw_deg=float(rng.uniform(-3.0, 3.0)),
        noise_scale=float(rng.uniform(0.5, 1.5)),
        magnet_scale=(float(rng.uniform(0.8, 1.2)), float(rng.uniform(0.8, 1.2))),
        friction=float(rng.uniform(0.4, 0.8)),
        want_feasible=want_feasible,
    )
    g0, g1 = GAP_RANGE_M
    if small:
        return _FirstDraw(replace(base, gap_m=float(rng.uniform(g0, g1))), rng, None, False)
    # the gaps within the pinned reach and those beyond it, on a grid (the reach need not grow
    # with the gap everywhere: a low target close to the slab lands its foot higher up)
    grid = np.linspace(g0, g1, 41)
    pinned = np.array([_pinned_reach_at(base, float(g)) for g in grid])
    inside = grid[pinned <= SPAN_M - GUARD_IN_M]
    outside = grid[pinned >= SPAN_M + GUARD_OUT_M]
    near = bool((want_feasible and len(inside)) or not len(outside))

    def decided(gap: float) -> bool:
        reach = _pinned_reach_at(base, gap)
        return reach <= SPAN_M - GUARD_IN_M or reach >= SPAN_M + GUARD_OUT_M

    gap = _gap_from(rng, inside if near else outside, float(grid[1] - grid[0]), decided)
    return _FirstDraw(replace(base, gap_m=gap), rng, grid, near)


def draw_jump(seed: int) -> JumpDraw:
    """The random parameters of trial `seed`: the same seed, the same draw.

    The first draw's gap comes from the pinned envelope (`_first_draw`). If its label is
    undecided (the exclusion band), the gap alone is drawn again, with the trial's generator
    where the first draw left it, from the grid gaps whose label is of the kind first drawn
    and decided: beyond reach by the honest envelope, or within reach by both (jittered as
    before; back to the nearest such grid gap if the jitter lands off it). Every other draw is
    the first one, unchanged."""
    first = _first_draw(seed)
    if first.grid is None or label(first.draw).reason != REASON_BAND:
        return first.draw
    base, grid = first.draw, first.grid
    kind = REASON_WITHIN if first.near else REASON_BEYOND

    def of_kind(gap: float) -> bool:
        return label(replace(base, gap_m=gap)).reason == kind

    pool = np.array([g for g in grid if of_kind(float(g))])
    if not len(pool):
        raise ConfigError(f"jump-random seed {seed}: no gap in range is {kind!r}")
    return replace(base, gap_m=_gap_from(first.rng, pool, float(grid[1] - grid[0]), of_kind))


def build_random_jump(seed: int = 0) -> SceneSpec:
    """The world of trial `seed`: start slab, target plate, truth with label and draw."""
    if not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"seed must be a non-negative integer, got {seed!r}")
    d = draw_jump(seed)
    lab = label(d)
    pieces: list[StaticPiece] = []
    surfaces: list[SteelSurface] = []
    hx, hy = START_HALF_M
    t = d.thickness_m
    pieces.append(StaticPiece("start_slab", (-hx, 0.0, START_TOP_M - t / 2), size=(hx, hy, t / 2)))
    below = START_TOP_M - t
    pieces.append(
        StaticPiece("start_plinth", (-hx, 0.0, below / 2), size=(hx, hy, below / 2), steel=False)
    )
    surfaces.append(
        SteelSurface(
            "start_slab_top",
            (0.0, 0.0, 1.0),
            START_TOP_M,
            [
                [-2 * hx, -hy, START_TOP_M],
                [0.0, -hy, START_TOP_M],
                [0.0, hy, START_TOP_M],
                [-2 * hx, hy, START_TOP_M],
            ],
        )
    )
    ascent, normal = _frame(d.angle_deg)
    side = np.array([0.0, 1.0, 0.0])
    edge = np.array([d.gap_m, 0.0, START_TOP_M + d.height_m])
    centre = edge + d.length_m / 2 * ascent - t / 2 * normal
    pieces.append(
        StaticPiece(
            "target_plate",
            tuple(float(v) for v in centre),
            quat=frame_quat(ascent, normal),
            size=(d.length_m / 2, d.width_m / 2, t / 2),
        )
    )
    w = d.width_m / 2
    corners = [edge - w * side, edge + w * side]
    corners += [c + d.length_m * ascent for c in corners[::-1]]
    surfaces.append(
        SteelSurface(
            "target_plate_face",
            tuple(float(v) for v in normal),
            float(normal @ edge),
            [[float(v) for v in c] for c in corners],
        )
    )
    yaw = np.radians(d.spawn_yaw_deg)
    truth = SceneTruth(
        shape="random-jump",
        seed=int(seed),
        params={k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(d).items()},
        steel_surfaces=surfaces,
        spawn={"pos": [-d.spawn_back_m, d.spawn_y_m, START_TOP_M], "yaw": float(yaw)},
        extras={
            "target_surface": "target_plate_face",
            "feasible": lab.feasible,
            "label_reason": lab.reason,
            "reach_m": lab.reach_m if np.isfinite(lab.reach_m) else None,
            "pinned_reach_m": lab.pinned_reach_m if np.isfinite(lab.pinned_reach_m) else None,
        },
    )
    return SceneSpec(pieces=pieces, truth=truth)
