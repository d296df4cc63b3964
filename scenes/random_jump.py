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

The two envelopes, and what the honest one models (placements, yaw, crossing):
`scenes.jump_reach`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

from ara_sim import ConfigError
from scenes.jump_reach import (
    FOOT_LENGTH_M,
    FOOT_WIDTH_M,
    MARGIN_M,
    START_HALF_M,
    START_TOP_M,
    Placement,
    _frame,
    nearest_placement,
    pinned_placement,
)
from scenes.truth import SceneTruth, SteelSurface
from scenes.world import SceneSpec, StaticPiece, frame_quat

SPACING_M = 0.5  # foot centres in the mobile configuration
SPAN_M = 0.089 + 0.085 + 0.152 + 0.085 + 0.089  # joint 1 to joint 6 axes, arm straight
GUARD_IN_M = 0.06
GUARD_OUT_M = 0.01
GAP_RANGE_M = (0.05, 0.8)
ANGLE_RANGE_DEG = (0.0, 90.0)
HEIGHT_RANGE_M = (-0.15, 0.15)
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
