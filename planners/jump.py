"""Inch-worm jump planning (thesis 3.2): from perceived surfaces to a sequence of foot steps.

Frame: the robot base frame at perception time (front foot frame: x forward, z up, z = 0 on the
surface the robot stands on). A plan is: drive `drive_m` straight ahead in mobile mode (to the
convenient pose P_conv), then a list of single-foot steps, each with the swinging foot's target
pose; the robot ends in the mobile configuration (feet `spacing_m` apart, home pose) on the
target surface.

Two gaits, chosen by the angle between the base and target planes:

- `cross` (>= `cross_angle_deg`, e.g. a perpendicular wall, thesis 5.2.2): the front foot lands
  on the target with its x axis up the target's slope, far enough up that the rear foot fits
  below it, then the rear foot follows to the mobile pose: two steps, as in Fig. 5.4. Where
  the target is beyond the arm's reach from the mobile pose, the rear foot first gathers up
  behind (or beside) the front foot; where only the target's near part is in reach, the rear
  foot lands beside the front one instead of below it and the front steps up to the mobile
  spacing. The drive stops `wall_clearance_m` short of a rising target;
- `walk` (near-parallel surfaces: steps up or down, gaps): with level feet the arm spans at most
  0.5 m, so the feet shuffle across one at a time (separation between `min_separation_m` and the
  reach the IK allows), landing only where a whole foot fits on steel. A target that runs out
  of the image's top edge ahead is assumed to continue (as in the cross gait); in the jump-*
  scenarios, where the camera can see the steel a plan assumes there,
  `controllers.jump_look` checks it before any magnet changes (the bridge's splice jump does
  not look).

Between `both_gaits_deg` (10-45 deg) the other gait is tried when the one the angle chooses
finds no plan (a 25-30 deg slope the cross gait cannot climb within reach, the walk gait can).
In both gaits a rear foot landing beside the front lands on its own side of it first.

Departures from the thesis: the target pose comes from the same safe area check as S_am
(outline containment, holes included) and must also leave room for the whole robot in its
mobile configuration; every step's reach is checked with the robot's IK (the `reach` callable)
before any magnet changes, and the plan is refused with a reason instead of attempted. A
cross-gait landing must also leave its approach clear of the base: the foot, moved out along
the target's normal to the executor's transfer height, keeps its housing out of the base's
steel (a wall standing in a gap beyond the base with its bottom below the base's level: a foot
landed low on it is approached through the slab's edge, and no carry reaches it).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
import shapely
import shapely.affinity
from shapely.geometry import Polygon

from perception.boundary import from_plane_2d, plane_basis, to_plane_2d
from planners.surfaces import FOOT_LENGTH_M, FOOT_WIDTH_M, Surface, extended, foot_pose


@dataclass(frozen=True)
class Step:
    swing: str  # "front" or "rear": the foot that moves; the other one is clamped
    target: np.ndarray  # (4, 4) the swing foot's pose at touch-down, perception frame
    surface: int  # index of the surface it lands on (0 = base, 1 = target)


@dataclass(frozen=True)
class JumpPlan:
    gait: str
    drive_m: float
    steps: tuple[Step, ...]
    target: Surface
    base: Surface | None = None  # the base surface as the robot knows it (`known_base`)


@dataclass(frozen=True)
class Refusal:
    reason: str


@dataclass(frozen=True)
class JumpConfig:
    spacing_m: float = 0.5  # foot centres in the mobile configuration
    min_separation_m: float = 0.25  # feet closer than this collide
    cross_angle_deg: float = 25.0
    both_gaits_deg: tuple[float, float] = (10.0, 45.0)  # the other gait is tried if one fails
    max_drive_m: float = 1.5
    margin_m: float = 0.01
    landing_margin_m: float = 0.03  # walk gait on the target: its perceived edge is +-2 cm off
    search_step_m: float = 0.02
    coarse_step_m: float = 0.05  # candidate spacing of the cross-gait search (IK-checked)
    max_steps: int = 8
    corner_gap_m: float = 0.12
    wall_clearance_m: float = 0.03  # the drive stops short of a rising target by this much
    blind_zone_m: float = 0.45  # ahead of the front foot the camera sees nothing this close
    assume_beyond_view_m: float = 0.8  # a surface cut off by the image edge continues this far
    beside_shift_m: tuple[float, ...] = (0.0, 0.1, -0.1)  # the beside pair's offsets across
    # a cross-gait landing is approached along the target's normal from `approach_clear_m`
    # out (the executor's transfer height): on that way the foot's housing (`foot_height_m`
    # above its sole) keeps `base_clear_m` out of the base's steel, its outline grown by
    # `base_grow_m` (the executor's carry checks the same solid)
    foot_height_m: float = 0.112
    approach_clear_m: float = 0.07
    base_clear_m: float = 0.005
    base_grow_m: float = 0.05


# reach(swing, base_pose, swing_pose) -> bool, poses (4, 4) in the perception frame
Reach = Callable[[str, np.ndarray, np.ndarray], bool]


def mobile_rear(front: np.ndarray, spacing: float) -> np.ndarray:
    rear = front.copy()
    rear[:3, 3] = front[:3, 3] - spacing * front[:3, 0]
    return rear


def robot_at(drive: float, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    front = np.eye(4)
    front[0, 3] = drive
    return front, mobile_rear(front, spacing)


def _world_x(surface: Surface, region) -> np.ndarray:
    """Robot-frame x of the corners of a plane-coordinate region's bounding box."""
    env = np.asarray(region.envelope.exterior.coords)
    return from_plane_2d(env, surface.origin, surface.normal)[:, 0]


def _strip(base: Surface, x0: float, x1: float, half_width: float) -> Polygon:
    corners = np.array(
        [
            [x0, -half_width, 0.0],
            [x1, -half_width, 0.0],
            [x1, half_width, 0.0],
            [x0, half_width, 0.0],
        ]
    )
    return Polygon(to_plane_2d(corners, base.origin, base.normal))


def known_base(base: Surface, target: Surface, cfg: JumpConfig) -> Surface:
    """The base surface as far as the robot knows it.

    The camera does not see the steel under the robot; the robot stands on it, so the strip it
    covers counts as base surface. Where the base runs into a rising target (a corner), the
    last few centimetres before the corner are lost to mixed pixels: if the seen base ends
    within `corner_gap_m` of the target plane along the robot's path, the base is taken to
    reach it.
    """
    hl, hw = FOOT_LENGTH_M / 2, FOOT_WIDTH_M / 2 + 2 * cfg.margin_m
    known = base.outline.union(_strip(base, -cfg.spacing_m - hl, hl, hw))
    # the camera's blind zone (closer than its minimum range) ahead of the front foot: if the
    # seen base starts within it along the path, the floor in between is the same surface
    ahead = base.outline.intersection(_strip(base, hl, hl + cfg.blind_zone_m, hw))
    if not ahead.is_empty:
        first = float(_world_x(base, ahead).min())
        known = known.union(_strip(base, hl - 0.01, first + 0.01, hw))
        # as wide as the camera sees the base over its first 15 cm (nearer, the field of view
        # narrows, not the steel): the floor beside the robot's path in the blind zone, where
        # a foot gathers beside the other
        row = base.outline.intersection(_strip(base, first - 0.01, first + 0.15, 1.0))
        if not row.is_empty:
            env = np.asarray(row.envelope.exterior.coords)
            ys = from_plane_2d(env, base.origin, base.normal)[:, 1]
            lo, hi = float(ys.min()), float(ys.max())
            end = min(first + 0.15, float(_world_x(base, row).max()))
            if hi > lo:
                width = Polygon(
                    to_plane_2d(
                        np.array([[-hl, lo, 0], [end, lo, 0], [end, hi, 0], [-hl, hi, 0]]),
                        base.origin,
                        base.normal,
                    )
                )
                known = known.union(width)
    n = target.normal
    if abs(n[0]) > 1e-6 and target.angle_to(base) >= cfg.cross_angle_deg:
        x_corner = float(
            target.origin[0] + (n[1] * target.origin[1] + n[2] * target.origin[2]) / n[0]
        )
        path = known.intersection(_strip(base, 0.0, 5.0, hw))
        seen_end = float(_world_x(base, path).max()) if not path.is_empty else 0.0
        if 0.0 < x_corner - seen_end < cfg.corner_gap_m:
            known = known.union(_strip(base, seen_end - 0.01, x_corner - 0.005, hw))
    return Surface(base.normal, base.origin, known.buffer(0), base.n_points)


def _max_drive(base: Surface, cfg: JumpConfig) -> float:
    """How far the robot can drive straight ahead with both feet on the (known) base."""
    d = 0.0
    while d + cfg.search_step_m <= cfg.max_drive_m:
        front, _ = robot_at(d + cfg.search_step_m, cfg.spacing_m)
        if not base.foot_fits(front, cfg.margin_m):
            break
        d += cfg.search_step_m
    return d


def plan_jump(
    base: Surface, target: Surface, reach: Reach, config: JumpConfig | None = None
) -> JumpPlan | Refusal:
    """A step sequence from the base surface onto `target`, or the reason there is none."""
    cfg = config or JumpConfig()
    cross = target.angle_to(base) >= cfg.cross_angle_deg
    if cross and target.open_direction is not None:
        a = _ascent(base, target)
        if target.open_direction @ a > 0.7:
            target = extended(target, a, cfg.assume_beyond_view_m)
    elif target.open_direction is not None:
        # a near-parallel target running out of the image's top edge ahead: its far end is
        # not in view (the walk needs a mobile configuration's length of it), it continues
        ahead = target.project(np.array([1.0, 0.0, 0.0])) - target.project(np.zeros(3))
        ahead /= np.linalg.norm(ahead)
        if target.open_direction @ ahead > 0.7:
            target = extended(target, ahead, cfg.assume_beyond_view_m)
    if not _fits_somewhere(target, cfg):
        return Refusal("target too small: no foot placement fits on it (Algorithm 2)")
    base = known_base(base, target, cfg)
    d_max = _max_drive(base, cfg)
    n = target.normal
    if cross and n[0] < -1e-6:
        # a rising target ahead: the front foot's nose stops `wall_clearance_m` short of where
        # its plane meets the base plane (driven against it, the foot bumps up off the steel)
        x_corner = float(
            target.origin[0] + (n[1] * target.origin[1] + n[2] * target.origin[2]) / n[0]
        )
        d_max = min(d_max, x_corner - FOOT_LENGTH_M / 2 - cfg.wall_clearance_m)
    gaits = (_plan_cross, _plan_walk) if cross else (_plan_walk, _plan_cross)
    plan = gaits[0](base, target, reach, d_max, cfg)
    lo, hi = cfg.both_gaits_deg
    if isinstance(plan, Refusal) and lo <= target.angle_to(base) <= hi:
        # near the angle that divides the gaits either may be the one that gets there
        other = gaits[1](base, target, reach, d_max, cfg)
        plan = other if isinstance(other, JumpPlan) else plan
    return replace(plan, base=base) if isinstance(plan, JumpPlan) else plan


def _fits_somewhere(target: Surface, cfg: JumpConfig) -> bool:
    inner = target.outline.buffer(-(FOOT_WIDTH_M / 2 + cfg.margin_m))
    if inner.is_empty:
        return False
    # a foot fits if a rectangle fits at some orientation: test the inner region's extent
    mrr = shapely.minimum_rotated_rectangle(target.outline)
    xy = np.asarray(mrr.exterior.coords)[:4]
    sides = sorted(np.linalg.norm(np.roll(xy, -1, axis=0) - xy, axis=1))
    return (
        sides[0] >= FOOT_WIDTH_M + 2 * cfg.margin_m
        and sides[-1] >= FOOT_LENGTH_M + 2 * cfg.margin_m
    )


def _ascent(base: Surface, target: Surface) -> np.ndarray:
    """Unit in-plane direction of the target pointing away from the base surface."""
    a = base.normal - (base.normal @ target.normal) * target.normal
    return a / np.linalg.norm(a)


def _line_point(
    target: Surface, along: np.ndarray, s: float, lateral_ref: np.ndarray, y: float = 0.0
) -> np.ndarray:
    """Point on the target plane in the robot's vertical mid-plane (or the plane at `y`),
    `s` along `along`."""
    p0 = target.project(lateral_ref)
    p = p0 + s * along
    # keep y (the robot's mid-plane) by sliding along the in-plane direction normal to `along`
    side = np.cross(target.normal, along)
    if abs(side[1]) > 1e-6:
        p = p - ((p[1] - y) / side[1]) * side
    return p


def _plan_cross(
    base: Surface, target: Surface, reach: Reach, d_max: float, cfg: JumpConfig
) -> JumpPlan | Refusal:
    """Front foot onto the target, rear foot below it, then the front up to the mobile spacing.

    With level feet the arm spans 0.5 m, but onto a steep surface the rear foot cannot follow
    straight to 0.5 m below the front: it lands closer (arm folded), and a last step of the
    front foot up the target re-forms the mobile configuration.
    """
    a = _ascent(base, target)
    corners = np.asarray(target.outline.exterior.coords)
    u, v = plane_basis(target.normal)
    pts3 = target.origin + corners[:, :1] * u + corners[:, 1:2] * v
    low = pts3[np.argmin(pts3 @ a)]
    lowest = FOOT_LENGTH_M / 2 + cfg.margin_m  # the lowest foot centre on the target

    def on_target(dist: float, y: float = 0.0) -> np.ndarray | None:
        pose = foot_pose(_line_point(target, a, dist, low, y), a, target.normal)
        return pose if target.foot_fits(pose, cfg.margin_m) else None

    base_solid = _BaseSolid(base, cfg)

    def landing(dist: float, y: float = 0.0) -> np.ndarray | None:
        """A foot pose on the target whose approach keeps its housing out of the base."""
        pose = on_target(dist, y)
        return pose if pose is not None and base_solid.approach_clear(pose) else None

    if on_target(lowest) is None and on_target(lowest + cfg.spacing_m) is None:
        room = [
            on_target(x) is not None for x in np.arange(lowest, lowest + cfg.spacing_m + 0.01, 0.02)
        ]
        if not any(room):
            return Refusal("target too small: no foot placement fits on it (Algorithm 2)")
    step = cfg.coarse_step_m
    front_max, _ = robot_at(d_max, cfg.spacing_m)
    gathers = [
        g
        for g in _gathers(base, front_max, reach, cfg)
        if g[1][0, 3] < front_max[0, 3] - 1e-6 or abs(g[1][1, 3]) > 1e-6
    ]
    # the rear foot as the base: where the drive leaves it, or first gathered up to (or
    # beside) the front foot at the end of the drive, which reaches farther
    bases = [
        ([], robot_at(float(d), cfg.spacing_m)[1], float(d))
        for d in np.arange(d_max, max(d_max - 0.8, -0.3), -step)
    ]
    bases[1:1] = [([Step("rear", rear_g, 0)], rear_g, d_max) for _, rear_g in gathers]
    for s_f in np.arange(lowest + cfg.min_separation_m, lowest + 1.0, step):
        front_t = landing(float(s_f))
        if front_t is None:
            continue
        for first, rear0, d in bases:
            if not reach("front", rear0, front_t):
                continue
            for s_r in np.arange(float(s_f) - cfg.min_separation_m, lowest - 1e-9, -step):
                rear_t = landing(float(s_r))
                if rear_t is None or not reach("rear", front_t, rear_t):
                    continue
                steps = [*first, Step("front", front_t, 1), Step("rear", rear_t, 1)]
                if abs(s_f - s_r - cfg.spacing_m) > 1e-6:
                    final = landing(float(s_r) + cfg.spacing_m)
                    if final is None or not reach("front", rear_t, final):
                        continue
                    steps.append(Step("front", final, 1))
                return JumpPlan("cross", d, tuple(steps), target)
    beside = _plan_cross_beside(on_target, landing, lowest, bases, reach, cfg)
    if beside is not None:
        return JumpPlan("cross", beside[1], beside[0], target)
    if on_target(lowest) is None or all(
        on_target(x) is None for x in np.arange(lowest + cfg.spacing_m, lowest + 1.0, step)
    ):
        return Refusal("target too small for the robot's mobile configuration")
    return Refusal("target out of reach from every convenient pose")


def _plan_cross_beside(on_target, landing, lowest: float, bases, reach: Reach, cfg: JumpConfig):
    """The cross gait with the rear foot landing beside the front on the target, not below it.

    For targets whose near part is all the arm reaches: the front foot lands low on the
    target, the rear lands beside it (across the ascent), and the front steps up to the mobile
    spacing ahead of the rear. The pair may sit off the robot's mid-plane (`beside_shift_m`):
    the camera sees a near wall's full width only ahead of it, and the rear foot, gathered
    beside the front, crosses shortest to the wall on its own side. `on_target` gives a foot
    pose that fits on the target, `landing` one whose approach is clear of the base too.
    Returns (steps, drive) or None.
    """
    side = FOOT_WIDTH_M + 0.015
    for y_f in cfg.beside_shift_m:
        fine = [
            x for x in np.arange(lowest, lowest + 0.3, 0.01) if on_target(float(x), y_f) is not None
        ]
        if not fine:
            continue
        # the rear lands on its own side of the front first, wherever up the target that is:
        # across, the arm swings it over the front foot, a long lever on the one foot that
        # then holds the robot on the target
        for across in (False, True):
            for s_f in np.arange(fine[0], fine[0] + 0.3, cfg.coarse_step_m):
                front_t = landing(float(s_f), y_f)
                if front_t is None:
                    continue
                for first, rear0, d in bases:
                    if not reach("front", rear0, front_t):
                        continue
                    sy = -1 if rear0[1, 3] < y_f - 1e-6 else 1
                    sy = -sy if across else sy
                    for s_r in (float(s_f), float(s_f) - 0.05):
                        rear_t = landing(s_r, y_f + sy * side)
                        if rear_t is None or not reach("rear", front_t, rear_t):
                            continue
                        final = landing(s_r + cfg.spacing_m, y_f + sy * side)
                        if final is None or not reach("front", rear_t, final):
                            continue
                        steps = (
                            *first,
                            Step("front", front_t, 1),
                            Step("rear", rear_t, 1),
                            Step("front", final, 1),
                        )
                        return steps, d
    return None


class _BaseSolid:
    """The base surface as a solid below its face, its outline grown by `base_grow_m`: what a
    foot approaching a cross-gait landing must keep its housing out of."""

    def __init__(self, base: Surface, cfg: JumpConfig):
        self.base, self.cfg = base, cfg
        self.grown = base.outline.buffer(cfg.base_grow_m)
        shapely.prepare(self.grown)
        half = np.array([FOOT_LENGTH_M, FOOT_WIDTH_M, cfg.foot_height_m]) / 2
        grid = np.stack(np.meshgrid([-1, 0, 1], [-1, 0, 1], [-1, 0, 1]), -1).reshape(-1, 3)
        # the housing's corners, edge midpoints and face centres (homogeneous, foot frame)
        pts = np.array([0.0, 0.0, half[2]]) + half * grid[np.any(grid != 0, axis=1)]
        self.housing = np.hstack([pts, np.ones((len(pts), 1))])
        self.heights = np.linspace(0.0, cfg.approach_clear_m, 8)

    def approach_clear(self, pose: np.ndarray) -> bool:
        """True if the housing of a foot at `pose` (4, 4), and at every sampled height up to
        `approach_clear_m` out along its normal, is `base_clear_m` out of the solid."""
        pts = (pose @ self.housing.T).T[:, :3]
        lifted = np.concatenate([pts + h * pose[:3, 2] for h in self.heights])
        uv = to_plane_2d(lifted, self.base.origin, self.base.normal)
        depth = (lifted - self.base.origin) @ self.base.normal
        over = shapely.contains_xy(self.grown, uv[:, 0], uv[:, 1])
        return not bool(np.any(depth[over] < self.cfg.base_clear_m))


def _gathers(base: Surface, front: np.ndarray, reach: Reach, cfg: JumpConfig):
    """Rear-foot placements on the base close behind or beside `front`, reachable, clear of it:
    (label, pose) pairs, behind first (beside reaches farther forward)."""
    side = FOOT_WIDTH_M + 0.015
    xf, yf = front[0, 3], front[1, 3]
    # behind first: the arm folds up in its own plane (an inch-worm's arch); beside needs the
    # yaw joints near their stops and seats the foot less reliably
    spots = [(xf - s_, yf) for s_ in (cfg.min_separation_m, cfg.min_separation_m + 0.05)]
    spots += [(xf - dx, yf + sy * side) for dx in (0.0, 0.05, 0.1) for sy in (1, -1)]
    for x, y in spots:
        pose = _on_plane(base, x, y)
        if pose is None or not base.foot_fits(pose, cfg.margin_m):
            continue
        if not _clear(pose, front) or not reach("rear", front, pose):
            continue
        yield (x, y), pose


def _on_plane(s: Surface, x: float, y: float) -> np.ndarray | None:
    """A foot pose heading along x at (x, y) on the plane of `s` (None for a steep plane)."""
    n = s.normal
    if abs(n[2]) < 1e-6:
        return None
    z = s.origin[2] - (n[0] * (x - s.origin[0]) + n[1] * (y - s.origin[1])) / n[2]
    return foot_pose(np.array([x, y, z]), np.array([1.0, 0.0, 0.0]), n)


def _clear(a: np.ndarray, b: np.ndarray) -> bool:
    d = np.abs(a[:3, 3] - b[:3, 3])
    return d[0] >= FOOT_LENGTH_M + 0.01 or d[1] >= FOOT_WIDTH_M + 0.01


def _plan_walk(
    base: Surface, target: Surface, reach: Reach, d_max: float, cfg: JumpConfig
) -> JumpPlan | Refusal:
    """Feet one at a time across an edge, a step or a gap between near-parallel surfaces.

    With level feet the arm spans 0.5 m between foot centres, so to reach across an edge the
    rear foot first gathers close to the front foot (behind it, or beside it where the surface
    is wide enough: beside gives the longest reach), the front foot lands on the target, the
    rear follows (behind or beside), and a last step re-forms the mobile configuration. Each
    stage tries a few candidate placements, nearest first, and backtracks; every candidate is a
    whole foot on steel, clear of the other foot, and reachable by the IK.
    """
    heading = np.array([1.0, 0.0, 0.0])
    surfaces = (base, target)
    side = FOOT_WIDTH_M + 0.015  # beside: centres this far apart across the heading

    def pose_on(k: int, x: float, y: float) -> np.ndarray | None:
        s = surfaces[k]
        n = s.normal
        if abs(n[2]) < 1e-6:
            return None
        z = s.origin[2] - (n[0] * (x - s.origin[0]) + n[1] * (y - s.origin[1])) / n[2]
        p = foot_pose(np.array([x, y, z]), heading, n)
        return p if s.foot_fits(p, cfg.landing_margin_m if k == 1 else cfg.margin_m) else None

    def clear(a: np.ndarray, b: np.ndarray) -> bool:
        d = np.abs(a[:3, 3] - b[:3, 3])
        return d[0] >= FOOT_LENGTH_M + 0.01 or d[1] >= FOOT_WIDTH_M + 0.01

    front0, rear0 = robot_at(d_max, cfg.spacing_m)
    xf, yf = front0[0, 3], front0[1, 3]
    # where the target starts along the path
    xs = np.arange(xf, xf + 1.2, 0.01)
    on_t = [x for x in xs if pose_on(1, float(x), yf) is not None]
    if not on_t:
        return Refusal("target out of reach: no foot placement on it ahead of the robot")
    x_near = on_t[0]
    gathers = (
        [None]
        + [(xf - dx, yf + sy * side) for dx in (0.0, 0.05, 0.1) for sy in (1, -1)]
        + [(xf - s_, yf) for s_ in (cfg.min_separation_m, cfg.min_separation_m + 0.05)]
    )
    for g in gathers:
        steps: list[Step] = []
        rear = rear0
        if g is not None:
            rear = pose_on(0, *g)
            if rear is None or not clear(rear, front0) or not reach("rear", front0, rear):
                continue
            steps.append(Step("rear", rear, 0))
        # the front lands on the robot's path, or half a foot-pair across from it: then the
        # rear lands beside it with both feet well inside a target the camera saw narrower
        for x1, dy in (
            (x, dy)
            for dy in (0.0, side / 2, -side / 2)
            for x in np.arange(x_near, x_near + 0.35, 0.05)
        ):
            front1 = pose_on(1, float(x1), yf + dy)
            if front1 is None or not clear(front1, rear) or not reach("front", rear, front1):
                continue
            for rear1 in _rear_options(pose_on, front1, rear, side, cfg):
                if not clear(rear1, front1) or not reach("rear", front1, rear1):
                    continue
                tail = _align(pose_on, reach, front1, rear1, cfg)
                if tail is None:
                    continue
                plan = [*steps, Step("front", front1, 1), Step("rear", rear1, 1), *tail]
                return JumpPlan("walk", d_max, tuple(plan), target)
    return Refusal("target out of reach: no sequence of foot steps gets both feet onto it")


def _rear_options(pose_on, front: np.ndarray, rear: np.ndarray, side: float, cfg: JumpConfig):
    """Rear-foot landings on the target once the front is on it: behind it, then beside it
    (also a little ahead: where the front only just reached the target's near edge, the only
    room beside it is farther in), on the side the rear foot is on first: to land on the
    other side it must swing its arm across the front foot."""
    xf, yf = front[0, 3], front[1, 3]
    for s_ in np.arange(cfg.spacing_m, cfg.min_separation_m - 1e-9, -0.05):
        p = pose_on(1, xf - float(s_), yf)
        if p is not None:
            yield p
    near = -1 if rear[1, 3] < yf - 1e-6 else 1
    for sy in (near, -near):
        for dx in (0.0, 0.05, -0.05, 0.1, -0.1):
            p = pose_on(1, xf - dx, yf + sy * side)
            if p is not None:
                yield p


def _align(
    pose_on, reach: Reach, front: np.ndarray, rear: np.ndarray, cfg: JumpConfig
) -> list[Step] | None:
    """One or two steps that end with the rear foot `spacing_m` straight behind the front.

    The spacing is measured along the target plane (the feet's x axes lie in it): on a
    tilted target `spacing_m` along x would stretch the arm past its span.
    """
    sp = cfg.spacing_m * float(rear[0, 0])  # x across which the plane spans `spacing_m`
    xf, yf, xr, yr = front[0, 3], front[1, 3], rear[0, 3], rear[1, 3]
    if abs(xf - xr - sp) < 1e-6 and abs(yf - yr) < 1e-6:
        return []
    ahead = pose_on(1, xr + sp, yr)
    if ahead is not None and reach("front", rear, ahead):
        return [Step("front", ahead, 1)]
    behind = pose_on(1, xf - sp, yf)
    if behind is not None and reach("rear", front, behind):
        return [Step("rear", behind, 1)]
    # front to a new spot in line with the rear, then the rear to 0.5 m behind it
    for x2 in np.arange(xr + sp - 0.05, xr + cfg.min_separation_m - 1e-9, -0.05):
        f2 = pose_on(1, float(x2), yr)
        r2 = pose_on(1, float(x2) - sp, yr)
        if f2 is None or r2 is None:
            continue
        if reach("front", rear, f2) and reach("rear", f2, r2):
            return [Step("front", f2, 1), Step("rear", r2, 1)]
    return None
