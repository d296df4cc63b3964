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
- *reach*: the arm spans at most `SPAN_M` (0.5 m, joint 2 to joint 5 axes, straight) between
  the tops of the two feet's pillars (sole to joint 1 / joint 6: `PILLAR_M`). Over every
  placement of a clamped foot on the start slab and every placement of the other foot on the
  target face (inside it with margin, soles on the face, clear of the start slab's body), the
  nearest pair of pillar tops is `reach_m` apart. A foot cannot swing through the other one,
  so while the first foot crosses, the clamped foot stands beside its path (`BESIDE_M`
  across). Feasible if `reach_m <= SPAN_M - GUARD_IN_M`, infeasible if `reach_m >= SPAN_M +
  GUARD_OUT_M`.

Between the two (a fully stretched, singular arm; joint limits and the 45 N m of the pitch
joints decide there, which this label does not model) the truth is not known from geometry:
the generator does not place targets in that band (it draws the gap again). Within reach the
gap is drawn uniformly from the reachable gaps, beyond reach from the rest, half the draws
each, so both kinds come up equally often at every angle and height. Known limits of the
envelope: it checks the first crossing only (the second foot then moves on one plane), and it
ignores collisions of the arm's links with the edges.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ara_sim import ConfigError
from scenes.truth import SceneTruth, SteelSurface
from scenes.world import SceneSpec, StaticPiece, frame_quat

START_TOP_M = 0.30  # the start slab's top: the lowest target (-0.15 m) stays above the ground
START_HALF_M = (0.8, 0.4)  # the start slab's half sizes; its far edge is at x = 0
FOOT_LENGTH_M, FOOT_WIDTH_M, FOOT_HEIGHT_M = 0.21, 0.19, 0.112
MARGIN_M = 0.01
SPACING_M = 0.5  # foot centres in the mobile configuration
PILLAR_M = FOOT_HEIGHT_M + 0.02 + 0.163  # sole to the top of the pillar (joint 1 / joint 6)
SPAN_M = 0.089 + 0.085 + 0.152 + 0.085 + 0.089  # joint 1 to joint 6 axes, arm straight
BESIDE_M = FOOT_WIDTH_M + 0.015  # the clamped foot beside the crossing foot's path
GUARD_IN_M = 0.06
GUARD_OUT_M = 0.01
GAP_RANGE_M = (0.05, 0.8)
ANGLE_RANGE_DEG = (0.0, 90.0)
HEIGHT_RANGE_M = (-0.15, 0.15)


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
    reach_m: float  # nearest pillar-top distance (inf: no placement on the target at all)


def _frame(angle_deg: float) -> tuple[np.ndarray, np.ndarray]:
    a = np.radians(angle_deg)
    ascent = np.array([np.cos(a), 0.0, np.sin(a)])
    normal = np.array([-np.sin(a), 0.0, np.cos(a)])
    return ascent, normal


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
    """The 8 corners (N, 8, 3) of feet standing on the face at `centres` (N, 3)."""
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


def label(draw: JumpDraw) -> Label:
    """Feasible or not from the geometry alone (see the module docstring)."""
    need_length = SPACING_M + FOOT_LENGTH_M + 2 * MARGIN_M
    need_width = FOOT_WIDTH_M + 2 * MARGIN_M
    if draw.length_m < need_length or draw.width_m < need_width:
        return Label(False, "target too small for the robot", float("inf"))
    ascent, normal = _frame(draw.angle_deg)
    edge = np.array([draw.gap_m, 0.0, START_TOP_M + draw.height_m])
    base_x = -(FOOT_LENGTH_M / 2 + MARGIN_M)  # a clamped foot as far out as the slab allows
    base_pillar = np.array([base_x, BESIDE_M, START_TOP_M + PILLAR_M])
    lo = FOOT_LENGTH_M / 2 + MARGIN_M
    s = np.arange(lo, draw.length_m - lo + 1e-9, 0.002)
    centres = edge + s[:, None] * ascent
    corners = _foot_corners(centres, ascent, normal)
    clear = ~_inside_start(corners.reshape(-1, 3)).reshape(len(s), -1).any(axis=1)
    pillars = centres + PILLAR_M * normal
    clear &= (pillars[:, 2] >= 0.0) & ~_inside_start(pillars)
    dist = np.linalg.norm(pillars - base_pillar, axis=1)
    best = float(dist[clear].min()) if clear.any() else float("inf")
    if best <= SPAN_M - GUARD_IN_M:
        return Label(True, "within reach", best)
    if best >= SPAN_M + GUARD_OUT_M:
        return Label(False, "target beyond the arm's reach", best)
    return Label(False, "ambiguous: at the edge of the reach envelope", best)


def _reach_at(base: JumpDraw, gap: float) -> float:
    return label(JumpDraw(**{**asdict(base), "gap_m": gap})).reach_m


def draw_jump(seed: int) -> JumpDraw:
    """The random parameters of trial `seed`: the same seed, the same draw."""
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
    fields = {
        "angle_deg": angle,
        "height_m": height,
        "gap_m": 0.0,
        "length_m": length,
        "width_m": width,
        "thickness_m": float(rng.uniform(0.012, 0.02)),
        # near-parallel targets are seen from farther back (the camera sees nothing within
        # 0.45 m); a wall ahead from closer, or its upper part leaves the image
        "spawn_back_m": float(0.85 - 0.3 * steep + rng.uniform(-0.05, 0.05)),
        "spawn_y_m": float(rng.uniform(-0.03, 0.03)),
        "spawn_yaw_deg": float(rng.uniform(-3.0, 3.0)),
        "noise_scale": float(rng.uniform(0.5, 1.5)),
        "magnet_scale": (float(rng.uniform(0.8, 1.2)), float(rng.uniform(0.8, 1.2))),
        "friction": float(rng.uniform(0.4, 0.8)),
        "want_feasible": want_feasible,
    }
    base = JumpDraw(**fields)
    # the reachable gaps: reach grows with the gap beyond the nearest landing, so bisect for
    # the gaps where the reach crosses the two guard lines
    g0, g1 = GAP_RANGE_M
    grid = np.linspace(g0, g1, 41)
    reach = np.array([_reach_at(base, float(g)) for g in grid]) if not small else None
    if small or reach is None:
        gap = float(rng.uniform(g0, g1))
    else:
        inside = grid[reach <= SPAN_M - GUARD_IN_M]
        outside = grid[reach >= SPAN_M + GUARD_OUT_M]
        pool = inside if (want_feasible and len(inside)) or not len(outside) else outside
        gap = float(rng.choice(pool) + rng.uniform(-0.5, 0.5) * (grid[1] - grid[0]))
        gap = float(np.clip(gap, g0, g1))
        # the jitter may land in the band: step back to the nearest grid gap of the pool
        if label(JumpDraw(**{**fields, "gap_m": gap})).reason.startswith("ambiguous"):
            gap = float(pool[np.argmin(np.abs(pool - gap))])
    return JumpDraw(**{**fields, "gap_m": gap})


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
        },
    )
    return SceneSpec(pieces=pieces, truth=truth)
