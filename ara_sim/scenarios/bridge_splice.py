"""The jump across a bridge span's splice: a thin layer over `controllers.jump_mission`.

At the line-up (`ara_sim.scenarios.bridge_parts`) the robot looks at the splice with the depth
camera, plans the walk-gait steps (`planners.jump`) and jumps, or refuses before any magnet
changes. `SpliceJump` departs from the plain `JumpMission` in what it picks from the depth
frame: the base is the level surface through z = 0 with the most steel just ahead under the
robot's path (the ground beside a narrow member is level with it within a bar thickness), cut
where the part's structure map says the steel ends (the frame put the splice's edge up to 3 cm
too far, and a gathered foot stood on the bearing beyond); the target is the nearest surface
ahead across a path as wide as a foot (the plain mission's 0.6 m path takes the ground or a
bearing between the members) that is not level with the base (the ground, 1-2 cm below a flat
bar, seen through the splice gap reached into that path nearer than the next part: `_level`).

A plan with a landing beyond what the camera saw of the target (`planners.jump` takes a target
that runs out of view to continue as wide as it was, a splice's transverse member included)
gets steps along the member the front foot landed on instead (`onto_seen`): front ahead, rear
in line behind it, front to the mobile spacing, each inside the seen target and IK-checked; a
rear foot landing beside the front one on the target keeps 4.5 cm between the housings, not
1.5, and where a foot along the heading has no room beside the front (a 26 cm transverse
member, a notch where a diagonal leaves the corner) it lands turned a quarter across the
member (`_beside`).

Every joint target the mission sends is inside the joint ranges (`_within_range`): the jump
holds the arm at the joints it measured when a step's phase begins, and a joint the IK had
driven to its limit reads a hair past it (seed 1: joint 3 at -2.97006 against -2.97), which
the safety guard clipped and counted.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import shapely

from controllers.hardware import Command, Observation
from controllers.jump_mission import JumpMission
from controllers.reach import IKReach
from perception.boundary import plane_basis, to_plane_2d
from planners.jump import JumpConfig as StepConfig
from planners.jump import JumpPlan, Refusal, Step
from planners.surfaces import FOOT_LENGTH_M, FOOT_WIDTH_M, choose_target, foot_pose

SPACING_M = 0.5
BESIDE_M = 0.235  # a rear foot beside the front one on the target: centres this far apart
BESIDE_DY_M = (BESIDE_M, (BESIDE_M + FOOT_WIDTH_M) / 2 + 0.01)  # across, tried in turn
# a turned rear foot beside the front one: centres this far apart across (housings 4.5-11 cm apart)
BESIDE_TURNED_DY_M = (0.25, 0.28, 0.31)
BESIDE_ALONG_M = (0.05, -0.05, 0.1, -0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4)  # ahead of the front


def _base_on_path(surfaces, ahead_m: tuple[float, float] = (0.1, 0.9), tol_m: float = 0.02):
    """The level surface through z = 0 with the most steel under the robot's path just ahead
    (a foot wide), or None."""
    strip = shapely.box(ahead_m[0], -FOOT_WIDTH_M / 2, ahead_m[1], FOOT_WIDTH_M / 2)
    best, best_area = None, 0.0
    for s in surfaces:
        if s.normal[2] < np.cos(np.radians(10)) or abs(s.origin[2]) >= tol_m:
            continue
        ring = np.asarray(s.outline.exterior.coords)
        u, v = plane_basis(s.normal)
        pts = s.origin + ring[:, :1] * u + ring[:, 1:2] * v
        area = shapely.Polygon(pts[:, :2]).buffer(0).intersection(strip).area
        if area > best_area:
            best, best_area = s, area
    return best


def _level(surface, tol_m: float = 0.02) -> bool:
    """A level surface through z = 0 (base frame), within a bar's thickness: the steel the
    robot stands on, or the ground beside a flat bar, never the next part across the splice
    (seed 2: a plane 6 mm down that held the ground beside the chord and what the camera saw of
    it through the 2 cm splice gap reached 5 mm nearer along the path than the next part, 7 cm
    up, and was taken as the target; no foot fitted on it along the path, the jump refused)."""
    return bool(surface.normal[2] >= np.cos(np.radians(10)) and abs(surface.origin[2]) < tol_m)


def _cut(surface, x_max: float):
    """The level `surface` without what lies beyond x = `x_max` (base frame)."""
    box = np.array([[-5.0, -5.0, 0.0], [x_max, -5.0, 0.0], [x_max, 5.0, 0.0], [-5.0, 5.0, 0.0]])
    keep = shapely.Polygon(to_plane_2d(box, surface.origin, surface.normal))
    outline = surface.outline.intersection(keep)
    if outline.geom_type != "Polygon":  # cut into pieces: the largest
        outline = max(getattr(outline, "geoms", []), key=lambda g: g.area, default=outline)
    return replace(surface, outline=outline)


class SpliceJump(JumpMission):
    """`JumpMission` for a splice between narrow members (see the module docstring).

    `base_end_m`, if given, is where the structure map says the steel the robot stands on
    ends along its heading (x in its base frame): the seen base is cut there (the depth frame
    put a splice's edge up to 3 cm too far, and a gathered foot stood on the bearing beyond).
    The mission's own `_plan` looks (its check of the frame, its perception, `plan_jump`);
    this one then puts the plan's landings onto the target as seen (`onto_seen`).
    """

    def __init__(self, *args, base_end_m: float | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self.base_end_m = base_end_m
        self._base_seen = False  # whether the last frame looked at held a base
        self._target = None  # the target picked in the last frame looked at

    def _pick(self, surfaces):
        """The base: the level surface with the most steel under the robot's path just ahead,
        cut at `base_end_m`; the target: the nearest candidate along a foot-wide path
        (`choose_target`) that is not level with the base (`_level`), a level one only where
        there is none. No base, no target: the mission then refuses."""
        base = _base_on_path(surfaces)
        self._base_seen = base is not None
        if base is None:
            self._target = None
            return None, None
        others = [s for s in surfaces if s is not base]
        if self.base_end_m is not None:
            base = _cut(base, self.base_end_m)
        across = [s for s in others if not _level(s)]  # a span with no step: the level ones
        self._target = choose_target(across, path_half_width_m=FOOT_WIDTH_M / 2) or choose_target(
            others, path_half_width_m=FOOT_WIDTH_M / 2
        )
        return base, self._target

    def update(self, obs: Observation) -> Command:
        """The mission's command, its joint targets inside the joint ranges."""
        return _within_range(super().update(obs), self.ik.kin.range)

    def _closer_look(self, target, plan: JumpPlan, camera_x: float) -> float:
        """Never: `base_end_m` is the steel's end as the structure map puts it from where the
        robot stands at the line-up; planned again after a drive toward the splice, the base
        would be cut that much too far."""
        return 0.0

    def _plan(self, obs: Observation) -> None:
        self._base_seen, self._target = True, None
        super()._plan(obs)
        if self.refusal is not None and not self._base_seen:
            self.refusal = Refusal("no steel seen ahead on the member the robot stands on")
        if self.plan is None:
            return
        result = onto_seen(self.plan, self._target, IKReach(self.ik, self.config.approach_m))
        if isinstance(result, Refusal):
            self.plan, self.refusal = None, result
        else:
            self.plan = result


def _within_range(cmd: Command, joint_range: np.ndarray) -> Command:
    """`cmd` with each joint target clipped into `joint_range` (6, 2) [rad]; `cmd` itself if
    every target is inside."""
    q = cmd.joint_target_rad
    if q is None:
        return cmd
    lo, hi = joint_range[:, 0], joint_range[:, 1]
    target = np.asarray(q, float)
    if np.all((target >= lo) & (target <= hi)):
        return cmd
    return replace(cmd, joint_target_rad=tuple(float(v) for v in np.clip(target, lo, hi)))


def onto_seen(plan: JumpPlan, seen, reach, cfg: StepConfig | None = None) -> JumpPlan | Refusal:
    """`plan` with every landing inside what the camera saw of the target (`seen`).

    A plan whose landings all lie inside it stands. Otherwise its steps before the front first
    lands on the target (the rear gathered up on the base) are kept and the rest is searched
    along the member, on the plan's own line and on the seen member's middle (a line-up a few
    centimetres off it leaves no room for a foot on the robot's own line): the front lands far
    enough in for the rear to follow in line behind it; failing that, the rear lands beside it
    (`BESIDE_M` apart: the planner's 1.5 cm between the housings is less than a landed foot's
    error, and a rear foot pressed against the front one does not seat), the front steps ahead
    and the rear in line behind it; then the front to the mobile spacing. Every landing is
    inside the seen target with the planner's landing margin, clear of the other foot and
    IK-checked.
    """
    cfg = cfg or StepConfig()

    def fits(step: Step) -> bool:
        return step.surface == 0 or seen.foot_fits(step.target, cfg.landing_margin_m)

    if all(fits(s) for s in plan.steps):
        return plan
    first = next(
        (i for i, s in enumerate(plan.steps) if s.swing == "front" and s.surface == 1), None
    )
    gathered = next(
        (s.target for s in reversed(plan.steps[: first or 0]) if s.swing == "rear"), None
    )
    if first is None or gathered is None:
        return Refusal("the planned landings lie beyond the target the camera saw")
    x0, y0 = (float(v) for v in plan.steps[first].target[:2, 3])
    for y in (y0, *_middles_across(seen, (x0 + 0.3, x0 + 0.5, x0 + 0.7), y0)[:1]):
        tail = _along(seen, gathered, x0, y, reach, cfg)
        if tail is not None:
            return replace(plan, steps=(*plan.steps[:first], *tail))
    return Refusal("target out of reach: no steps along the member get both feet on it")


def _along(seen, gathered, x0: float, y: float, reach, cfg: StepConfig) -> list[Step] | None:
    """Steps that put both feet on the line at `y` of the seen target in the mobile spacing,
    from the rear foot `gathered` (the front first lands at or beyond x0)."""
    line = _Line(seen, cfg, y)
    fronts = []
    for ahead in np.arange(0.0, 0.36, 0.05):
        f1 = line.pose(x0 + float(ahead))
        if f1 is not None and _clear(f1, gathered) and reach("front", gathered, f1):
            fronts.append(f1)
    for f1 in fronts:  # the rear in line behind the front
        tail = line.follow(f1, reach)
        if tail is not None:
            return [Step("front", f1, 1), *tail]
    for f1 in fronts:  # the rear beside it, the front ahead, the rear in line behind it
        for r1 in _beside(seen, cfg, f1, y, reach):
            for ahead in (0.3, 0.25, 0.35, 0.2, 0.4):
                f2 = line.pose(float(f1[0, 3]) + ahead)
                if f2 is None or not _clear(f2, r1) or not reach("front", r1, f2):
                    continue
                tail = line.follow(f2, reach)
                if tail is not None:
                    return [Step("front", f1, 1), Step("rear", r1, 1), Step("front", f2, 1), *tail]
    return None


def _beside(seen, cfg: StepConfig, front: np.ndarray, y: float, reach):
    """Rear landings beside `front` on the seen target, inside what was seen, clear of the
    front and in reach, in this order: turned a quarter to face the front foot, centred along
    x on the piece there, with the planner's landing margin; `BESIDE_M` (or a little less)
    across at the front's x with that margin; `BESIDE_M` across a little ahead or behind the
    front's x with it; else centred along x on the piece there with no margin.

    A splice's transverse member is 26 cm wide: a foot along the robot's heading (21 cm) with
    the walk gait's 3 cm landing margin needs 27, centred it has 2.5 cm either side whatever
    the seen edges' error, and the arm then leaves it sideways, over the array's 9 cm width
    (seed 0: the base foot peeled when the front lifted). Turned to face the front foot, its
    19 cm width lies across the member (3.5 cm either side) and the arm leaves it along its
    length, as in the mobile configuration. Where the line-up is at a corner a diagonal
    leaves, the member beside the front is cut by the notch between it and the diagonal
    (seeds 3 and 4 were refused): turned, the foot stands on the member clear of the notch.
    So the turned foot comes first: along the heading beside the front, with the landing
    margin and all, the base peeled again when the front lifted off the target beside it
    (seed 0, once its part's pivots at the splice end were moved back).
    """
    x = float(front[0, 3])
    offsets = [(side, dy) for side in (1.0, -1.0) for dy in BESIDE_DY_M]

    def ok(r1) -> bool:
        return r1 is not None and _clear(r1, front) and reach("rear", front, r1)

    for side in (1.0, -1.0):
        for dy in BESIDE_TURNED_DY_M:
            yb = y + side * dy
            for r1 in _turned(seen, cfg, x, yb):
                if ok(r1):
                    yield r1
    for side, dy in offsets:
        r1 = _Line(seen, cfg, y + side * dy).pose(x)
        if ok(r1):
            yield r1
    for ahead in BESIDE_ALONG_M:
        for side, dy in offsets:
            r1 = _Line(seen, cfg, y + side * dy).pose(x + ahead)
            if ok(r1):
                yield r1
    for side, dy in offsets:
        yb = y + side * dy
        mid = _nearest_middle(seen, 0, yb, x)
        r1 = None if mid is None else _Line(seen, cfg, yb, margin_m=0.0).pose(mid[0])
        if ok(r1):
            yield r1


def _turned(seen, cfg: StepConfig, x_near: float, y: float):
    """Feet at `y` on the seen target turned a quarter (x axis along -y, then +y: the IK
    reaches the first from a foot on the line beside it, not always the second), centred
    along x on the piece nearest `x_near` under the whole foot (the member's width, not the
    junction beside it), each if it fits there with the landing margin."""
    runs = []
    for dy in (-0.08, 0.0, 0.08):
        mid = _nearest_middle(seen, 0, y + dy, x_near)
        if mid is None:
            return
        runs.append((mid[0] - mid[1] / 2, mid[0] + mid[1] / 2))
    lo, hi = max(r[0] for r in runs), min(r[1] for r in runs)
    if hi <= lo:
        return
    s, n, x = seen, seen.normal, (lo + hi) / 2
    z = s.origin[2] - (n[0] * (x - s.origin[0]) + n[1] * (y - s.origin[1])) / n[2]
    for facing in (-1.0, 1.0):
        p = foot_pose(np.array([x, y, z]), np.array([0.0, facing, 0.0]), n)
        if s.foot_fits(p, cfg.landing_margin_m):
            yield p


def _runs_inside(seen, axis: int, at: float, near: float, half_m: float, step_m: float):
    """Where the base-frame line along x (`axis` 0, at y = `at`) or along y (`axis` 1, at
    x = `at`), lifted onto the seen target's plane, runs inside the target's outline, sampled
    every `step_m` within `half_m` of `near`: (lo, hi) pairs of the coordinate along the line."""
    ts = np.arange(near - half_m, near + half_m + 1e-9, step_m)
    xy = [ts, np.full(len(ts), at)] if axis == 0 else [np.full(len(ts), at), ts]
    o, n = seen.origin, seen.normal
    z = o[2] - (n[0] * (xy[0] - o[0]) + n[1] * (xy[1] - o[1])) / n[2]
    uv = to_plane_2d(np.c_[xy[0], xy[1], z], o, n)
    inside = np.r_[False, shapely.contains_xy(seen.outline, uv[:, 0], uv[:, 1]), False]
    edges = np.flatnonzero(np.diff(inside.astype(np.int8)))  # each run's first, one past last
    return [(float(ts[a]), float(ts[b - 1])) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def _nearest_middle(
    seen, axis: int, at: float, near: float, half_m: float = 0.3, step_m: float = 0.005
) -> tuple[float, float] | None:
    """The middle of the run inside the seen target nearest `near` along the line of
    `_runs_inside`, and that run's length; None if the line never enters the target."""
    runs = _runs_inside(seen, axis, at, near, half_m, step_m)
    if not runs:
        return None
    lo, hi = min(runs, key=lambda r: max(r[0] - near, near - r[1], 0.0))
    return (lo + hi) / 2, hi - lo


def _middles_across(seen, xs, y_near: float, half_m: float = 0.4) -> list[float]:
    """The middles across (y) of the seen target's piece nearest `y_near`, at each x of `xs`,
    narrowest piece first: the member's centre line where the robot does not stand on it (a
    line-up a few centimetres off), a section that meets a joining member being wider."""
    found = []
    for x in xs:
        mid = _nearest_middle(seen, 1, float(x), y_near, half_m)
        if mid is not None:
            found.append((mid[1], mid[0]))
    return [m for _, m in sorted(found)]


def _clear(a: np.ndarray, b: np.ndarray, gap_m: float = 0.01) -> bool:
    """Two feet at least `gap_m` apart: in x or in y for feet along the same heading, else the
    distance between their footprints (seen from above)."""
    if abs(float(a[0, 0] * b[1, 0] - a[1, 0] * b[0, 0])) < 1e-6 and float(a[0, 0] * b[0, 0]) > 0:
        d = np.abs(a[:3, 3] - b[:3, 3])
        return d[0] >= FOOT_LENGTH_M + gap_m or d[1] >= FOOT_WIDTH_M + gap_m
    return _footprint(a).distance(_footprint(b)) >= gap_m


def _footprint(pose: np.ndarray) -> shapely.Polygon:
    c, ex, ey = pose[:2, 3], pose[:2, 0], pose[:2, 1]
    hl, hw = FOOT_LENGTH_M / 2, FOOT_WIDTH_M / 2
    return shapely.Polygon([c + sx * hl * ex + sy * hw * ey for sx, sy in _CORNERS])


_CORNERS = ((1, 1), (-1, 1), (-1, -1), (1, -1))


class _Line:
    """Foot poses on the seen target along the robot's heading, on the line at `y`."""

    def __init__(self, seen, cfg: StepConfig, y: float, margin_m: float | None = None):
        self.seen, self.cfg, self.y = seen, cfg, float(y)
        self.margin_m = cfg.landing_margin_m if margin_m is None else margin_m

    def pose(self, x: float) -> np.ndarray | None:
        s, n = self.seen, self.seen.normal
        z = s.origin[2] - (n[0] * (x - s.origin[0]) + n[1] * (self.y - s.origin[1])) / n[2]
        p = foot_pose(np.array([x, self.y, z]), np.array([1.0, 0.0, 0.0]), n)
        return p if s.foot_fits(p, self.margin_m) else None

    def follow(self, front: np.ndarray, reach) -> list[Step] | None:
        """The rear in line behind `front`, then the front to the mobile spacing ahead of it."""
        xf = float(front[0, 3])
        for gap in np.arange(self.cfg.min_separation_m, SPACING_M + 1e-9, 0.05):
            rear = self.pose(xf - float(gap))
            if rear is None or not _clear(rear, front) or not reach("rear", front, rear):
                continue
            sp = SPACING_M * float(rear[0, 0])
            if abs(float(gap) - sp) < 1e-6:
                return [Step("rear", rear, 1)]
            ahead = self.pose(float(rear[0, 3]) + sp)
            if ahead is not None and reach("front", rear, ahead):
                return [Step("rear", rear, 1), Step("front", ahead, 1)]
        return None
