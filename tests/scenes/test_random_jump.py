"""The jump-random reach envelopes (`scenes.jump_reach`) and label (`scenes.random_jump`)
against independent truths.

A brute force over a grid of clamped and landing placements, each foot built as 3-D boxes and
checked with the separating-axis test (none of the module's side views or stretches), and
hand-computed targets whose near edge is just inside or just outside reach. The draws: none
of many seeds is left in the exclusion band, a drawn "beyond reach" target has no placement
within reach by the brute force, a "within reach" one has a 3-D-valid pair inside the span,
and only the draws first drawn into the band change.
"""

from dataclasses import asdict, replace

import numpy as np
import pytest

from ara_sim.batch import trial_seed
from scenes import jump_reach as jr
from scenes import random_jump as rj

A, B = jr.FOOT_LENGTH_M / 2, jr.FOOT_WIDTH_M / 2  # a foot's half length and half width
M = jr.MARGIN_M
Z0 = jr.START_TOP_M
EYE = np.eye(3)
HOUSING = np.array([A, B, jr.HOUSING_TOP_M / 2])  # half sizes
PILLAR = np.array([jr.PILLAR_RADIUS_M, jr.PILLAR_RADIUS_M, (jr.PILLAR_M - jr.HOUSING_TOP_M) / 2])
PILLAR_MID = (jr.PILLAR_M + jr.HOUSING_TOP_M) / 2  # sole to the pillar's middle
TOL = 1e-9


def _draw(**changes) -> rj.JumpDraw:
    base = rj.draw_jump(0)
    return rj.JumpDraw(**{**asdict(base), "length_m": 1.0, "width_m": 0.7, **changes})


def _yawed(axes: np.ndarray, yaw_deg: float) -> np.ndarray:
    """The rows (x, y, z) of `axes` turned by `yaw_deg` about its z row."""
    c, s = np.cos(np.radians(yaw_deg)), np.sin(np.radians(yaw_deg))
    return np.array([c * axes[0] + s * axes[1], -s * axes[0] + c * axes[1], axes[2]])


def _overlap(c1, ax1, h1, c2, ax2, h2) -> np.ndarray:
    """Oriented boxes (centres (N, 3), axis rows (3, 3), half sizes (3,)) that overlap by more
    than touching: no separating axis among the 15 of the separating-axis theorem."""
    c1, c2 = np.atleast_2d(c1), np.atleast_2d(c2)
    axes = [ax1[i] for i in range(3)] + [ax2[j] for j in range(3)]
    axes += [np.cross(ax1[i], ax2[j]) for i in range(3) for j in range(3)]
    overlap = np.ones(np.broadcast_shapes(c1.shape, c2.shape)[0], dtype=bool)
    for axis in axes:
        norm = np.linalg.norm(axis)
        if norm < 1e-9:  # parallel edges: the face axes decide
            continue
        axis = axis / norm
        r1 = sum(h1[i] * abs(ax1[i] @ axis) for i in range(3))
        r2 = sum(h2[j] * abs(ax2[j] @ axis) for j in range(3))
        overlap &= np.abs((c2 - c1) @ axis) < r1 + r2 - TOL
    return overlap


def _placements_ok(draw, x, yc, c_yaw, up, yl, l_yaw) -> np.ndarray:
    """(N,) True where the clamped foot at (x, yc) (arrays) on the slab, turned `c_yaw` deg,
    and the landing foot `up` the face from its near edge and `yl` across, turned `l_yaw` deg
    from its slope, are a valid pair: each footprint 1 cm inside its surface, the landing
    foot (housing and pillar) 1 cm clear of the slab's body, no part of one foot in the other."""
    a = np.radians(draw.angle_deg)
    ascent = np.array([np.cos(a), 0.0, np.sin(a)])
    normal = np.array([-np.sin(a), 0.0, np.cos(a)])
    side = np.array([0.0, 1.0, 0.0])
    face = np.array([ascent, side, normal])
    edge = np.array([draw.gap_m, 0.0, Z0 + draw.height_m])
    hx, hy = jr.START_HALF_M
    c_axes, l_axes = _yawed(EYE, c_yaw), _yawed(face, l_yaw)
    ok = np.ones(len(x), dtype=bool)
    for sx in (-1, 1):
        for sy in (-1, 1):
            cx, cy, _ = sx * A * c_axes[0] + sy * B * c_axes[1]
            ok &= (x + cx >= -2 * hx + M - TOL) & (x + cx <= -M + TOL)
            ok &= np.abs(yc + cy) <= hy - M + TOL
            k = sx * A * l_axes[0] + sy * B * l_axes[1]
            along, across = up + k @ ascent, yl + k @ side
            ok &= (along >= M - TOL) & (along <= draw.length_m - M + TOL)
            ok &= np.abs(across) <= draw.width_m / 2 - M + TOL
    base = edge + up[:, None] * ascent + yl[:, None] * side
    landing = (
        (base + jr.HOUSING_TOP_M / 2 * normal, l_axes, HOUSING),
        (base + PILLAR_MID * normal, face, PILLAR),  # the pillar's prism keeps to the face's axes
    )
    zeros = np.zeros_like(x)
    others = (
        (np.stack([x, yc, zeros + Z0 + jr.HOUSING_TOP_M / 2], axis=1), c_axes, HOUSING),
        (np.stack([x, yc, zeros + Z0 + PILLAR_MID], axis=1), EYE, PILLAR),
        (np.array([[-hx, 0.0, Z0 / 2]]), EYE, np.array([hx + M, hy + M, Z0 / 2 + M])),  # slab
    )
    for lc, la, lh in landing:
        for oc, oa, oh in others:
            ok &= ~_overlap(lc, la, lh, oc, oa, oh)
    return ok


def _pillar_distance(draw, x, yc, up, yl) -> np.ndarray:
    a = np.radians(draw.angle_deg)
    landing = np.stack(
        [
            draw.gap_m + up * np.cos(a) - jr.PILLAR_M * np.sin(a),
            yl,
            Z0 + draw.height_m + up * np.sin(a) + jr.PILLAR_M * np.cos(a),
        ],
        axis=1,
    )
    clamped = np.stack([x, yc, np.full_like(x, Z0 + jr.PILLAR_M)], axis=1)
    return np.linalg.norm(landing - clamped, axis=1)


def _brute_force(draw: rj.JumpDraw, yaws=(0, 30, 60, 90, 120, 150)) -> float:
    """The nearest valid pillar-top pair over a 1 cm grid of placements, both feet at each of
    `yaws` (deg), inf if none. The clamped foot stays within 0.9 m of the slab's edge: every
    landing pillar top lies at x >= gap - PILLAR_M >= -0.245 m, so one farther back is more
    than 0.65 m away. The grids start 1 cm plus a half width in from the edges."""
    xs = -(B + M) - 0.01 * np.arange(80)
    ups = (B + M) + 0.01 * np.arange(int((draw.length_m - 2 * (B + M)) / 0.01 + TOL) + 1)
    dys = 0.01 * np.arange(-30, 31)  # landing y minus clamped y: -dy / 2 and +dy / 2
    x, up, dy = (g.ravel() for g in np.meshgrid(xs, ups, dys, indexing="ij"))
    dist = _pillar_distance(draw, x, -dy / 2, up, dy / 2)
    order = np.argsort(dist, kind="stable")
    for start in range(0, len(order), 4096):
        rows = order[start : start + 4096]
        ok = np.zeros(len(rows), dtype=bool)
        for c_yaw in yaws:
            for l_yaw in yaws:
                ok |= _placements_ok(
                    draw, x[rows], -dy[rows] / 2, c_yaw, up[rows], dy[rows] / 2, l_yaw
                )
        if ok.any():
            return float(dist[rows[np.argmax(ok)]])
    return float("inf")


def _random_targets(n: int, seed: int) -> list[dict]:
    rng = np.random.default_rng(seed)
    return [
        {
            "angle_deg": float(rng.uniform(0, 90)),
            "height_m": float(rng.uniform(-0.15, 0.15)),
            "gap_m": float(rng.uniform(0.05, 0.8)),
            "length_m": float(rng.uniform(0.9, 1.1)),
            "width_m": float(rng.uniform(0.6, 0.8)),
        }
        for _ in range(n)
    ]


TARGETS = [
    # trial 46 of `ara-sim bench jump` as first drawn (seed 1520975963): landed cleanly
    {"angle_deg": 29.66, "height_m": 0.0899, "gap_m": 0.3925, "length_m": 0.949, "width_m": 0.604},
    # a slope right at the slab's edge: the feet's housings would overlap in one lane
    {"angle_deg": 35.86, "height_m": 0.023, "gap_m": 0.0517},
    # a wall and a steep plate low beside the slab: the landing foot must clear its body
    {"angle_deg": 90.0, "height_m": -0.15, "gap_m": 0.05},
    {"angle_deg": 70.0, "height_m": -0.12, "gap_m": 0.12},
    *_random_targets(5, seed=3),
]


@pytest.mark.parametrize("target", TARGETS)
def test_nearest_pair_is_valid_and_no_grid_placement_is_nearer(target):
    draw = _draw(**target)
    p = jr.nearest_placement(draw)
    one = [np.array([v]) for v in (*p.clamped_xy, p.landing_up_m, p.landing_y_m)]
    # the module's pair is a real placement (the brute force's own checks) at its reach
    assert _placements_ok(
        draw, one[0], one[1], p.clamped_yaw_deg, one[2], one[3], p.landing_yaw_deg
    )[0]
    assert _pillar_distance(draw, *one)[0] == pytest.approx(p.reach_m, abs=1e-9)
    assert np.linalg.norm(np.subtract(p.landing_pillar, p.clamped_pillar)) == pytest.approx(
        p.reach_m
    )
    # no valid placement of the grid, at any of its yaws, is nearer; the grid's best is
    # within its 1 cm steps of the module's
    brute = min(_brute_force(draw), 0.65)
    assert min(p.reach_m, 0.65) <= brute + 1e-9
    assert brute <= p.reach_m + 0.01


def test_bench_trial_46_as_first_drawn_is_in_the_band():
    # the robot landed this target cleanly in the twin; the pinned envelope (clamped foot
    # 0.205 m across from the landing) put it 0.516 m away, beyond reach: the truth is in the
    # band, where neither envelope decides
    lab = rj.label(_draw(**TARGETS[0]))
    assert lab.reach_m < rj.SPAN_M - 0.04
    assert rj.SPAN_M - rj.GUARD_IN_M < lab.pinned_reach_m < rj.SPAN_M + 0.05
    assert lab.reason == rj.REASON_BAND and not lab.feasible


# Hand-computed reach, the honest envelope. Turned across (90 deg), a foot's half width B stands
# 1 cm in from an edge: the clamped pillar top at x = -(B + M), z = Z0 + PILLAR_M, the nearest
# landing centre B + M up the face. Just outside the span's guard it is beyond reach; just
# inside the arm's guard it is not within reach yet: the pinned pair is farther (the band).
INSIDE_M = rj.SPAN_M - rj.GUARD_IN_M - 0.003
OUTSIDE_M = rj.SPAN_M + rj.GUARD_OUT_M + 0.003
HONEST = [(INSIDE_M, rj.REASON_BAND), (OUTSIDE_M, rj.REASON_BEYOND)]


@pytest.mark.parametrize("height", [-0.12, 0.0, 0.1])
@pytest.mark.parametrize("reach, reason", HONEST)
def test_level_target_just_inside_and_outside_honest_reach(height, reach, reason):
    # a level plate: both pillars stand straight up, the landing one (gap + 2 (B + M)) ahead
    # and `height` above, in the same lane (the feet are on different surfaces)
    gap = np.sqrt(reach**2 - height**2) - 2 * (B + M)
    lab = rj.label(_draw(angle_deg=0.0, gap_m=gap, height_m=height))
    assert lab.reach_m == pytest.approx(reach, abs=1e-9)
    assert lab.reason == reason and not lab.feasible


@pytest.mark.parametrize("height", [-0.15, 0.05, 0.15])
@pytest.mark.parametrize("reach, reason", HONEST)
def test_wall_just_inside_and_outside_honest_reach(height, reach, reason):
    # a wall: the landing pillar points back at the slab, PILLAR_M out from the wall; with
    # the landing centre PILLAR_M - height up the wall (inside the 1 m face) the two pillar
    # tops are level, gap - PILLAR_M + B + M apart
    gap = reach + jr.PILLAR_M - (B + M)
    lab = rj.label(_draw(angle_deg=90.0, gap_m=gap, height_m=height))
    assert lab.reach_m == pytest.approx(reach, abs=1e-6)
    assert lab.reason == reason and not lab.feasible


# Hand-computed reach, the pinned envelope: the clamped foot along x at the slab's edge (its
# pillar top at x = -(A + M)), BESIDE_M across from the landing foot's lane, the landing foot
# along the slope. Just inside the arm's guard it is within reach; just outside, in the band
# (the honest pair is nearer still, far short of beyond).
PINNED = [(INSIDE_M, rj.REASON_WITHIN), (INSIDE_M + 0.006, rj.REASON_BAND)]


@pytest.mark.parametrize("height", [-0.12, 0.0, 0.1])
@pytest.mark.parametrize("reach, reason", PINNED)
def test_level_target_just_inside_and_outside_pinned_reach(height, reach, reason):
    # the landing centre A + M beyond the gap: the pillars 2 (A + M) + gap apart along x
    gap = np.sqrt(reach**2 - jr.BESIDE_M**2 - height**2) - 2 * (A + M)
    lab = rj.label(_draw(angle_deg=0.0, gap_m=gap, height_m=height))
    assert lab.pinned_reach_m == pytest.approx(reach, abs=1e-9)
    assert lab.reason == reason and lab.feasible is (reason == rj.REASON_WITHIN)


@pytest.mark.parametrize("gap, height", [(0.3, 0.05), (0.5, 0.15), (0.25, -0.12)])
def test_wall_pinned_reach_in_closed_form(gap, height):
    # the nearest pinned pillar top is level with the clamped foot's unless that needs a foot
    # below the wall's lowest landing; landings are tried 2 mm apart up the wall
    lab = rj.label(_draw(angle_deg=90.0, gap_m=gap, height_m=height))
    up = min(max(jr.PILLAR_M - height, A + M), 1.0 - (A + M))  # foot centre up the wall
    landing = np.array([gap - jr.PILLAR_M, 0.0, Z0 + height + up])
    clamped = np.array([-(A + M), jr.BESIDE_M, Z0 + jr.PILLAR_M])
    assert lab.pinned_reach_m == pytest.approx(np.linalg.norm(landing - clamped), abs=2e-3)


def test_a_face_with_no_room_for_a_foot_has_no_placement():
    assert jr.nearest_placement(_draw(length_m=0.2)) is None
    assert rj.label(_draw(length_m=0.2)).reason == "target too small for the robot"


# The draws. Seeds 0-399 and the 200 of `ara-sim bench jump` (batch seed 0).
SEEDS = sorted({*range(400), *(trial_seed(0, i) for i in range(200))})


@pytest.fixture(scope="module")
def drawn():
    """Per seed: the first draw (the pinned envelope's gap), the draw, and their labels."""
    out = {}
    for seed in SEEDS:
        first = rj._first_draw(seed).draw
        draw = rj.draw_jump(seed)
        out[seed] = (first, rj.label(first), draw, rj.label(draw))
    return out


def test_no_draw_is_left_in_the_band_and_only_band_draws_change(drawn):
    redrawn = 0
    for seed, (first, first_label, draw, lab) in drawn.items():
        assert lab.reason != rj.REASON_BAND, seed
        if first_label.reason == rj.REASON_BAND:
            # drawn again: the gap alone, to a decided label of the kind first drawn
            redrawn += 1
            assert replace(draw, gap_m=first.gap_m) == first and draw.gap_m != first.gap_m
            pinned_near = first_label.pinned_reach_m <= rj.SPAN_M - rj.GUARD_IN_M
            assert lab.reason == (rj.REASON_WITHIN if pinned_near else rj.REASON_BEYOND), seed
        else:
            assert draw == first, seed
    # the band is met often enough for this test to see the drawing again at work
    assert redrawn >= 10


def test_within_reach_draws_have_a_valid_pair_inside_the_arms_span(drawn):
    inside = rj.SPAN_M - rj.GUARD_IN_M
    within = [draw for _, _, draw, lab in drawn.values() if lab.reason == rj.REASON_WITHIN]
    assert len(within) > 100
    for draw in within:
        # the honest pair: a real placement by the brute force's 3-D checks, inside the span
        p = jr.nearest_placement(draw)
        one = [np.array([v]) for v in (*p.clamped_xy, p.landing_up_m, p.landing_y_m)]
        assert _placements_ok(
            draw, one[0], one[1], p.clamped_yaw_deg, one[2], one[3], p.landing_yaw_deg
        )[0]
        assert _pillar_distance(draw, *one)[0] <= inside
        # the pinned pair, where the first draw's gap came from, is inside it too
        q = jr.pinned_placement(draw)
        one = [np.array([v]) for v in (*q.clamped_xy, q.landing_up_m, q.landing_y_m)]
        assert q.clamped_xy == (-(A + M), jr.BESIDE_M) and q.landing_y_m == 0.0
        assert _pillar_distance(draw, *one)[0] <= inside


def _beyond(drawn, redrawn: bool) -> list[rj.JumpDraw]:
    return [
        draw
        for first, first_label, draw, lab in drawn.values()
        if lab.reason == rj.REASON_BEYOND and (first_label.reason == rj.REASON_BAND) is redrawn
    ]


@pytest.mark.parametrize("redrawn", [True, False], ids=["drawn-again", "first-drawn"])
def test_beyond_reach_draws_have_no_placement_within_the_span_by_brute_force(drawn, redrawn):
    # every draw drawn again out of the band, and the first 30 others (0.2 s each)
    draws = _beyond(drawn, redrawn)[: None if redrawn else 30]
    assert len(draws) >= 10
    for draw in draws:
        assert _brute_force(draw) >= rj.SPAN_M + rj.GUARD_OUT_M, draw


def test_bench_trial_46_is_drawn_again_beyond_reach():
    seed = trial_seed(0, 46)
    draw = rj.draw_jump(seed)
    # the plate as first drawn (TARGETS[0], rounded), farther out
    for key, value in TARGETS[0].items():
        assert getattr(draw, key) == pytest.approx(value, abs=5e-3) or key == "gap_m"
    assert draw.gap_m > TARGETS[0]["gap_m"] + 0.05
    assert rj.label(draw).reason == rj.REASON_BEYOND
    assert _brute_force(draw) >= rj.SPAN_M + rj.GUARD_OUT_M
