"""Scenario `bridge-span`: inspect a bridge span part by part, jumping where the parts meet.

The span (`scenes.bridge`) is a truss of flat bars in parts; the next part lies `step_m` higher
(or lower) across a splice. The robot software knows the span's axis (it faces along it at the
start) and how many parts there are, and on arriving on each part it gets that part's structure
map from a mapping front end (top-down Xtion scans over the part, `ara_sim.camera.
structure_cloud`, in its base frame where it stands; what the scans see of the next part lies
at another height and the segmentation keeps to the plane the robot stands on). Then, as in
the inspect scenarios (`ara_sim.scenarios.inspect`): segmentation, graph, a covering route
(Algorithm 5) from where it stands to a fixed end, an RRT check, drives and pivots.

The route of every part but the last ends at the splice: its fixed end is the graph node at
the part's far end (along the span's axis) whose route plans shortest, and it goes on to the
*line-up*: out to the steel's end along the member through that node, then back, the rear foot
leading, to where the front foot (and its camera) stands `STANDOFF_M` short of the end, facing
the next part (a robot that would get there facing away turns round at the panel point behind:
two quarter pivots about the front foot, the rear onto the transverse member and on round,
then front first to the line-up). There a jump mission (`SpliceJump`, a thin layer over
`controllers.jump_mission.JumpMission`) looks at the splice with the depth camera, plans the
walk-gait steps (`planners.jump`) and jumps, or refuses before any magnet changes. On the next
part the robot is mapped again where it stands, and its route starts at the node nearest the
front foot (the rear one stands at the part's very edge); the last part's route ends at its
farthest node (as in inspect). Travel is up the step (part 0 to the higher part 1): that is the span
the scene builds and the robot starts on.

`SpliceJump` departs from the plain mission in what it picks from the depth frame: the base is
the level surface through z = 0 with the most steel just ahead under the robot's path (the
ground beside a narrow member is level with it within a bar thickness), cut where the part's
structure map says the steel ends (the frame put the splice's edge up to 3 cm too far, and a
gathered foot stood on the bearing beyond); the target is the nearest surface ahead across a
path as wide as a foot (the plain mission's 0.6 m path takes the ground or a bearing between
the members). A plan with a landing beyond what the camera saw of the target (`planners.jump`
takes a target that runs out of view to continue as wide as it was, a splice's transverse
member included) gets steps along the member the front foot landed on instead: front ahead,
rear in line behind it, front to the mobile spacing, each inside the seen target and
IK-checked; a rear foot landing beside the front one on the target keeps 4.5 cm between the
housings, not 1.5. The routes' legs are centred on the steel
(`planners.inspection.centred_legs`), and a drive the edge guard stops within
`BLOCKED_TOLERANCE_M` of its goal counts as arrived.

Coverage is tracked on the truth over the whole run, as in inspect (per bar at its own height;
driven over only on the steel the feet stand on). Success: every part's route completed and
every jump landed (both feet on the next part's steel, ground truth), coverage >= 0.99, no
fall, no safety violation, no guard intervention, no MuJoCo warning. A failed step ends the run
in the state the failing layer leaves (a safe hold or a refused jump): the robot never goes on.

Where it still stops (issue 5's notes), always in a safe hold or before any magnet changes:
a pivot that cannot land back (the pivot executor holds both feet); the edge guard stopping a
drive more than `BLOCKED_TOLERANCE_M` short; a splice whose rear foot has no room beside the
front one on the next part's 26 cm transverse member (the walk gait's 3 cm landing margin
needs 27 cm; a frame that sees the member wider lets the planner place it) is refused.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import shapely

from ara_sim.backends import make_backend
from ara_sim.camera import structure_cloud
from ara_sim.scenarios import RunOptions, outcome_header, register, session
from ara_sim.scenarios.inspect import (
    CAMERA_HZ,
    CoverageTracker,
    _record_plan,
    map_structure,
    plan_route,
)
from ara_sim.scenarios.jumps import LINE_SEARCH_ITERATIONS, extrinsics_error, fault_config
from controllers.hardware import Command, MagnetMode, Observation
from controllers.inspection import InspectionRun
from controllers.jump_mission import JumpMission
from controllers.kinematics import Foot
from controllers.reach import IKReach
from controllers.safety import Guarded, SafetyGuard
from controllers.steer import RobotPose
from perception.boundary import plane_basis, to_plane_2d
from perception.errors import AraError
from planners.errors import MotionPlanError
from planners.inspection import Drive, Pivot
from planners.jump import JumpConfig as StepConfig
from planners.jump import JumpPlan, Refusal, Step, plan_jump
from planners.rrt import RRTParams, plan_member
from planners.surfaces import (
    FOOT_LENGTH_M,
    FOOT_WIDTH_M,
    choose_target,
    foot_pose,
)
from scenes.bridge import BridgeParams, build_bridge

MAX_TIME_S = 2400.0
STANDOFF_M = 0.8  # the front foot's centre this far short of the splice: the camera sees it
SETTLE_S = 1.0  # still in mobile mode before the jump mission looks
# a drive the steel-edge guard stops this close to its goal counts as arrived: backing onto a
# part's start corner right after a jump, the guard stopped the rear foot 7 cm short of the
# corner's centre (the estimate's few centimetres of error near the steel's end)
BLOCKED_TOLERANCE_M = 0.08
SPACING_M = 0.5
BESIDE_M = 0.235  # a rear foot beside the front one on the target: centres this far apart
HOLD = Command(magnet_modes=(MagnetMode.UNTOUCHED, MagnetMode.UNTOUCHED))


# --- robot software: the jump across a splice ------------------------------------------------


def _base_on_path(surfaces, ahead_m: tuple[float, float] = (0.1, 0.9), tol_m: float = 0.02):
    """The level surface through z = 0 with the most steel under the robot's path just ahead
    (a foot wide), or None."""
    strip = shapely.box(ahead_m[0], -FOOT_WIDTH_M / 2, ahead_m[1], FOOT_WIDTH_M / 2)
    best, best_area = None, 0.0
    for s in surfaces:
        if s.normal[2] < np.cos(np.radians(10)) or abs(s.origin[2]) >= tol_m:
            continue
        ring = np.asarray(s.outline.exterior.coords)
        u, v = _basis(s)
        pts = s.origin + ring[:, :1] * u + ring[:, 1:2] * v
        area = shapely.Polygon(pts[:, :2]).buffer(0).intersection(strip).area
        if area > best_area:
            best, best_area = s, area
    return best


def _cut(surface, x_max: float):
    """The level `surface` without what lies beyond x = `x_max` (base frame)."""
    box = np.array([[-5.0, -5.0, 0.0], [x_max, -5.0, 0.0], [x_max, 5.0, 0.0], [-5.0, 5.0, 0.0]])
    keep = shapely.Polygon(to_plane_2d(box, surface.origin, surface.normal))
    outline = surface.outline.intersection(keep)
    if outline.geom_type != "Polygon":  # cut into pieces: the largest
        outline = max(getattr(outline, "geoms", []), key=lambda g: g.area, default=outline)
    return replace(surface, outline=outline)


def _basis(surface):
    return plane_basis(surface.normal)


class SpliceJump(JumpMission):
    """`JumpMission` for a splice between narrow members (see the module docstring).

    `base_end_m`, if given, is where the structure map says the steel the robot stands on
    ends along its heading (x in its base frame): the seen base is cut there (the depth frame
    put a splice's edge up to 3 cm too far, and a gathered foot stood on the bearing beyond).
    """

    def __init__(self, *args, base_end_m: float | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self.base_end_m = base_end_m

    def _pick(self, surfaces):
        """The base: the level surface with the most steel under the robot's path just ahead;
        the target: the nearest candidate along a foot-wide path (`choose_target`)."""
        base = _base_on_path(surfaces)
        others = [s for s in surfaces if s is not base]
        return base, choose_target(others, path_half_width_m=FOOT_WIDTH_M / 2)

    def _plan(self, obs: Observation) -> None:
        frame = obs.depth
        if len(frame.points_camera_m) < 100:
            self.refusal = Refusal("the depth frame holds almost no points")
            return
        base, target = self._perceive(frame)
        if base is None:
            self.refusal = Refusal("no steel seen ahead on the member the robot stands on")
            return
        if self.base_end_m is not None:
            base = _cut(base, self.base_end_m)
        if target is None:
            self.refusal = Refusal("no steel surface ahead within reach height")
            return
        reach = IKReach(self.ik, self.config.approach_m)
        result = plan_jump(base, target, reach)
        if isinstance(result, Refusal):
            self.refusal = result
            return
        result = onto_seen(result, target, reach)
        if isinstance(result, Refusal):
            self.refusal = result
        else:
            self.plan = result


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
    for y in (y0, *_middles(seen, (x0 + 0.3, x0 + 0.5, x0 + 0.7), y0)[:1]):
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
    """Rear landings beside `front` on the seen target, `BESIDE_M` (or a little less) across:
    at the front's x, or else centred along x on the piece there, inside what was seen (a
    splice's transverse member is 26 cm wide, a foot with the walk gait's landing margin needs
    27; centred, the 21 cm foot has 2.5 cm either side whatever the seen edges' error)."""
    x = float(front[0, 3])
    for side in (1.0, -1.0):
        for dy in (BESIDE_M, (BESIDE_M + FOOT_WIDTH_M) / 2 + 0.01):
            yb = y + side * dy
            r1 = _Line(seen, cfg, yb).pose(x)
            if r1 is None:
                mids = _middles_along(seen, yb, x)
                r1 = _Line(seen, cfg, yb, margin_m=0.0).pose(mids[0]) if mids else None
            if r1 is not None and _clear(r1, front) and reach("rear", front, r1):
                yield r1


def _middles_along(seen, y: float, x_near: float, half_m: float = 0.3, step_m: float = 0.005):
    """The middle along x of the seen target's piece at `y` nearest `x_near` (a list of one,
    or empty)."""
    xs = np.arange(x_near - half_m, x_near + half_m + 1e-9, step_m)
    n = seen.normal
    zs = seen.origin[2] - (n[0] * (xs - seen.origin[0]) + n[1] * (y - seen.origin[1])) / n[2]
    uv = to_plane_2d(np.c_[xs, np.full(len(xs), y), zs], seen.origin, seen.normal)
    inside = shapely.contains_xy(seen.outline, uv[:, 0], uv[:, 1])
    runs, start = [], None
    for k, flag in enumerate([*inside, False]):
        if flag and start is None:
            start = k
        elif not flag and start is not None:
            runs.append((float(xs[start]), float(xs[k - 1])))
            start = None
    if not runs:
        return []
    lo, hi = min(runs, key=lambda r: max(r[0] - x_near, x_near - r[1], 0.0))
    return [(lo + hi) / 2]


def _middles(seen, xs, y_near: float, half_m: float = 0.4, step_m: float = 0.005) -> list[float]:
    """The middles across (y) of the seen target's piece nearest `y_near`, at each x of `xs`,
    narrowest piece first: the member's centre line where the robot does not stand on it (a
    line-up a few centimetres off), a section that meets a joining member being wider."""
    found = []
    for x in xs:
        ys = np.arange(y_near - half_m, y_near + half_m + 1e-9, step_m)
        n = seen.normal
        zs = seen.origin[2] - (n[0] * (x - seen.origin[0]) + n[1] * (ys - seen.origin[1])) / n[2]
        uv = to_plane_2d(np.c_[np.full(len(ys), x), ys, zs], seen.origin, seen.normal)
        inside = shapely.contains_xy(seen.outline, uv[:, 0], uv[:, 1])
        runs, start = [], None
        for k, flag in enumerate([*inside, False]):
            if flag and start is None:
                start = k
            elif not flag and start is not None:
                runs.append((float(ys[start]), float(ys[k - 1])))
                start = None
        if runs:
            lo, hi = min(runs, key=lambda r: max(r[0] - y_near, y_near - r[1], 0.0))
            found.append((hi - lo, (lo + hi) / 2))
    return [m for _, m in sorted(found)]


def _clear(a: np.ndarray, b: np.ndarray) -> bool:
    d = np.abs(a[:3, 3] - b[:3, 3])
    return d[0] >= FOOT_LENGTH_M + 0.01 or d[1] >= FOOT_WIDTH_M + 0.01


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


# --- robot software: a span, part after part --------------------------------------------------


def plan_part(points: np.ndarray, seed: int, start_xy, last: bool) -> dict:
    """A part's plan from its structure map (base frame where the robot stands: the span's
    axis is +x): the route from the node nearest `start_xy` to the farthest node (the last
    part) or to the splice and on to the line-up (see the module docstring)."""
    world = map_structure(points, seed)
    graph = world["graph"]
    start = graph.nearest_node(np.asarray(start_xy, float))
    if last:
        end = graph.farthest_node(graph.positions()[start])
        planned = plan_route(world, start, end, seed, centre_legs=True, lead_in_first=True)
        return {**world, **planned, "line_up": None}
    pos = graph.positions()
    far = max(float(p[0]) for p in pos.values())
    options = []
    for node, p in pos.items():
        if p[0] < far - 0.3:
            continue
        tail = _line_up(world["steel"], world["free_space"], np.asarray(p, float))
        if tail is not None:
            options.append((node, tail))
    best, reasons = None, []
    for node, tail in options:
        front = tail[-1] + np.array([SPACING_M, 0.0])
        try:
            planned = plan_route(
                world,
                start,
                node,
                seed,
                tail=tail,
                end_lead="rear",
                centre_legs=True,
                lead_in_first=True,
                end_past_m=0.0,
            )
        except MotionPlanError as exc:
            # the robot gets there facing away from the splice: it turns round at the panel
            # point behind the line-up
            planned = _turned_round(world, start, node, seed, tail[0], front)
            if planned is None:
                reasons.append(str(exc))
                continue
        if best is None or planned["plan"].length_m < best["plan"].length_m:
            best = {**planned, "line_up": front}
    if best is None:
        why = "; ".join(reasons) or "no member along the span's axis reaches the splice"
        raise AraError(f"no route to the splice: {why}")
    return {**world, **best}


def _line_up(steel, free, node: np.ndarray, step_m: float = 0.01):
    """The tail of a route ending at `node`: the steel's end along the span's axis (+x) on the
    member through the node, then the rear foot's stop that leaves the front foot `STANDOFF_M`
    short of that end; None if no member along the axis runs through the node."""

    def end_from(p: np.ndarray) -> float | None:
        if not steel.covers(shapely.Point(*p)):
            return None
        s = 0.0
        while steel.covers(shapely.Point(p[0] + s + step_m, p[1])):
            s += step_m
        return s

    s_end = end_from(node)
    if s_end is None:
        return None
    # the member's centre line across the axis, halfway along the robot at the line-up
    mid = node + np.array([s_end - STANDOFF_M - SPACING_M / 2, 0.0])
    across = shapely.LineString([(mid[0], mid[1] - 0.5), (mid[0], mid[1] + 0.5)])
    cut = steel.intersection(across)
    pieces = [g for g in getattr(cut, "geoms", [cut]) if g.length > 0]
    piece = min(pieces, key=lambda g: g.distance(shapely.Point(*mid)), default=None)
    if piece is None or piece.distance(shapely.Point(*mid)) > 0.05:
        return None
    ys = np.asarray(piece.coords)[:, 1]
    line_y = float(ys.mean())
    if abs(line_y - node[1]) > 0.1:
        return None
    s_end = end_from(np.array([node[0], line_y]))
    if s_end is None:
        return None
    end = np.array([node[0] + s_end, line_y])
    rear = end - np.array([STANDOFF_M + SPACING_M, 0.0])
    if not free.valid_pose(float(rear[0] + SPACING_M / 2), float(rear[1]), 0.0):
        return None
    return [end, rear]


def _turned_round(world, start, node, seed: int, end: np.ndarray, front: np.ndarray):
    """A route to `node` and out to the steel's `end` that ends facing away from it, driven on
    back to the panel point behind the line-up, turned round there by two pivots about the
    front foot (the rear onto the transverse member, then onto the member behind), and driven
    front first to the line-up (`front`: where the front foot stops); None if there is none."""
    steel, free = world["steel"], world["free_space"]
    y = float(front[1])
    turn = _panel_point(steel, front - np.array([SPACING_M, 0.0]), y)
    if turn is None:
        return None
    m, side = turn
    try:
        planned = plan_route(
            world,
            start,
            node,
            seed,
            tail=[end, m],
            centre_legs=True,
            lead_in_first=True,
            end_past_m=0.0,
        )
    except MotionPlanError:
        return None
    plan = planned["plan"]
    last = next((a for a in reversed(plan.actions) if isinstance(a, Drive)), None)
    if last is None or last.lead != "front" or float(last.direction[0]) > -0.9:
        return None
    across = np.array([0.0, side])
    poses = [  # (mid, yaw) after each manoeuvre
        (m + 0.25 * across, -side * np.pi / 2),
        (m - np.array([SPACING_M / 2, 0.0]), 0.0),
        (front - np.array([SPACING_M / 2, 0.0]), 0.0),
    ]
    if not all(free.valid_pose(float(p[0]), float(p[1]), yaw) for p, yaw in poses):
        return None
    quarter = side * np.pi / 2  # rear from ahead of the front foot (+x) to across, then behind
    extra = (
        Pivot("front", quarter, m.copy(), m.copy(), across),
        Pivot("front", quarter, m.copy(), m.copy(), np.array([1.0, 0.0])),
        Drive("front", m.copy(), np.array([1.0, 0.0]), float(front[0] - m[0])),
    )
    legs = (*plan.legs, (m.copy(), front.copy()))
    length = plan.length_m + float(front[0] - m[0])
    plan = replace(plan, legs=legs, actions=(*plan.actions, *extra), length_m=length)
    rrt = [*planned["rrt"], plan_member(free, m, front, RRTParams(seed=seed))]
    return {**planned, "plan": plan, "rrt": rrt}


def _panel_point(steel, behind: np.ndarray, y: float, reach_m: float = 0.6, step_m: float = 0.01):
    """The nearest point on the line at `y`, at or behind `behind`, where a member leaves it
    across (steel `reach_m` to one side): the middle of that member and the side (+1 / -1)."""
    x = float(behind[0])
    stop = float(steel.bounds[0])
    while x > stop:
        for side in (1.0, -1.0):
            if steel.covers(shapely.LineString([(x, y), (x, y + side * reach_m)])):
                lo = hi = x
                while steel.covers(
                    shapely.LineString([(lo - step_m, y), (lo - step_m, y + side * reach_m)])
                ):
                    lo -= step_m
                while steel.covers(
                    shapely.LineString([(hi + step_m, y), (hi + step_m, y + side * reach_m)])
                ):
                    hi += step_m
                return np.array([(lo + hi) / 2, y]), side
        x -= step_m
    return None


class SpanRun:
    """The robot software across a span of `parts` parts: map, inspect, jump, map, inspect...

    `mapper()` is the mapping front end: the structure map (N, 3) of the part the robot stands
    on, in its base frame there. Commands go through `guard` (a controllers.safety.SafetyGuard)
    by the caller; the inspection runs watch it as in inspect.
    """

    def __init__(self, parts: int, mapper, control_period_s: float, seed: int = 0, guard=None):
        self.parts = parts
        self.mapper = mapper
        self.dt = control_period_s
        self.seed = seed
        self.guard = guard
        self.part = 0
        self.stage = "map"
        self.plans: list[dict] = []  # one per part planned: the planning and its map points
        self.runs: list = []  # the InspectionRun of each part
        self.missions: list[SpliceJump] = []
        self.parts_completed = 0
        self.failed = False
        self.reason = ""
        self.events: list[tuple[float, str]] = []
        self._since = 0.0
        self._hold = HOLD

    @property
    def done(self) -> bool:
        return self.failed or self.stage == "done"

    @property
    def succeeded(self) -> bool:
        return self.stage == "done" and not self.failed

    @property
    def wants_depth(self) -> bool:
        if self.stage == "jump":
            return self.missions[-1].wants_depth
        return True

    @property
    def pending(self):
        return self.runs[-1].pending if self.stage == "inspect" else None

    @pending.setter
    def pending(self, value) -> None:
        if self.runs:
            self.runs[-1].pending = value

    def _fail(self, obs: Observation, reason: str) -> None:
        self.failed = True
        self.reason = reason
        self.events.append((obs.time_s, f"stopped: {reason}"))

    def update(self, obs: Observation) -> Command:
        if self.done:
            return self._hold
        if self.stage == "map":
            return self._map(obs)
        if self.stage == "inspect":
            return self._inspect(obs)
        if self.stage == "settle":
            if obs.time_s - self._since >= SETTLE_S:
                # the map's steel end, 1 cm nearer for the line-up's pose error
                end = STANDOFF_M - 0.01
                mission = SpliceJump(self.dt, seed=self.seed + 1000 * self.part, base_end_m=end)
                self.missions.append(mission)
                self.stage = "jump"
                self.events.append((obs.time_s, f"part {self.part}: jump mission"))
            return self._hold
        return self._jump(obs)

    def _map(self, obs: Observation) -> Command:
        points = self.mapper()
        last = self.part == self.parts - 1
        # where the rear foot is: from the arm's kinematics, the front foot at the origin
        pose = RobotPose()
        pose.update(obs)
        rear = pose.foot(Foot.REAR)[:2]
        # after a jump the rear foot stands at the part's very edge: the route starts at the
        # node nearest the front foot (a pivot about a foot at the edge straight after landing
        # did not land the other foot on the member)
        start_xy = rear if self.part == 0 else pose.foot(Foot.FRONT)[:2]
        try:
            planning = plan_part(points, self.seed + 1000 * self.part, start_xy, last)
        except AraError as exc:
            self._fail(obs, f"part {self.part}: {exc}")
            return self._hold
        self.plans.append({**planning, "points": points})
        run = InspectionRun(
            planning["plan"],
            planning["feet_ok"],
            self.dt,
            guard=self.guard,
            blocked_tolerance_m=BLOCKED_TOLERANCE_M,
            reseat=True,
        )
        self.runs.append(run)
        self.stage = "inspect"
        self.events.append((obs.time_s, f"part {self.part}: mapped and planned"))
        return self._hold

    def _inspect(self, obs: Observation) -> Command:
        run = self.runs[-1]
        cmd = run.update(obs)
        if not run.done:
            return cmd
        self._hold = run._hold or HOLD
        if run.failed:
            self._fail(obs, f"part {self.part}: {run.reason}")
            return cmd
        self.parts_completed += 1
        self.events.append((obs.time_s, f"part {self.part}: route completed"))
        if self.part == self.parts - 1:
            self.stage = "done"
        else:
            self.stage = "settle"
            self._since = obs.time_s
        return cmd

    def _jump(self, obs: Observation) -> Command:
        mission = self.missions[-1]
        cmd = mission.update(obs)
        if not mission.done:
            return cmd
        self._hold = cmd
        if mission.outcome != "succeeded":
            why = mission.refusal.reason if mission.refusal else mission.jump.abort_reason
            self._fail(obs, f"jump from part {self.part} {mission.outcome}: {why}")
            return cmd
        self.events.append((obs.time_s, f"part {self.part}: jumped"))
        self.part += 1
        self.stage = "map"
        return cmd


# --- the twin side: the mapping front end, coverage, the verdict ------------------------------


def _part_view(spec, k: int, pos: np.ndarray, yaw: float):
    """The scene with part k's bars as the scan's extent and the robot's pose as the frame."""
    truth = spec.truth
    part = truth.extras["parts"][k]
    bars = [b for b in truth.bars if b.id in set(part["bars"])]
    surfaces = [
        s for s in truth.steel_surfaces if abs(float(s.offset) - float(part["z_top"])) < 1e-6
    ]
    spawn = {"pos": [float(pos[0]), float(pos[1]), float(part["z_top"])], "yaw": float(yaw)}
    return replace(spec, truth=replace(truth, bars=bars, steel_surfaces=surfaces, spawn=spawn))


def _part_under(spec, twin) -> int:
    """The part whose steel the front foot stands on (nearest in height)."""
    z = float(twin.foot_pose(0)[0][2])
    parts = spec.truth.extras["parts"]
    return min(range(len(parts)), key=lambda k: abs(float(parts[k]["z_top"]) - z))


def _on_part(spec, twin, k: int, foot: int, tol_m: float = 0.01) -> bool:
    """Foot `foot` flat on part k's steel (ground truth)."""
    z_top = float(spec.truth.extras["parts"][k]["z_top"])
    pos, rot = twin.foot_pose(foot)
    if rot[2, 2] < np.cos(np.radians(10)):
        return False
    return any(
        s.contains(pos, tol_m)
        for s in spec.truth.steel_surfaces
        if abs(float(s.offset) - z_top) < 1e-6
    )


def run_bridge_span(options: RunOptions, params: BridgeParams | None = None) -> dict:
    spec = build_bridge(options.seed, params)
    parts = spec.truth.extras["parts"]
    config = replace(fault_config(options), camera_rate_hz=CAMERA_HZ)
    backend = make_backend(options.backend, spec, config)
    twin = backend.twin
    twin.model.opt.ls_iterations = max(int(twin.model.opt.ls_iterations), LINE_SEARCH_ITERATIONS)
    if "extrinsics-off" in options.faults:
        backend.camera.extrinsics_error = extrinsics_error(2.0, 0.01)
    wall0 = time.perf_counter()
    scans = []

    def mapper() -> np.ndarray:
        k = _part_under(spec, twin)
        pos, rot = twin.foot_pose(0)
        yaw = float(np.arctan2(rot[1, 0], rot[0, 0]))
        view = _part_view(spec, k, pos, yaw)
        scans.append(k)
        return structure_cloud(view, seed=options.seed * 16 + len(scans))

    guard = SafetyGuard()
    run = SpanRun(len(parts), mapper, backend.control_period_s, options.seed, guard=guard)
    guarded = Guarded(run, guard)
    tracker = CoverageTracker(backend, spec)
    with session(backend, options, "bridge-span") as recorder:
        from ara_sim.runner import run_loop  # noqa: PLC0415

        stats = run_loop(
            backend, _SpanTracked(guarded, tracker, run, recorder), MAX_TIME_S, recorder
        )
        if recorder is not None:
            for t, text in run.events:
                recorder.log_transition(t, "bridge-span", text)
    safety = backend.safety
    warnings = backend.warnings()
    covered = tracker.seen | tracker.driven
    coverage = tracker.fraction(covered)
    landed = [
        all(_on_part(spec, twin, k + 1, f) for f in (0, 1)) if k + 1 == run.part else True
        for k in range(len(run.missions))
    ]
    jumps_ok = sum(m.outcome == "succeeded" for m in run.missions) if all(landed) else 0
    success = (
        run.succeeded
        and run.parts_completed == len(parts)
        and coverage >= 0.99
        and safety.falls == 0
        and safety.total_violations == 0
        and guard.total == 0
        and warnings == 0
        and not stats.timed_out
    )
    part_bars = [set(p["bars"]) for p in parts]
    return {
        **outcome_header("bridge-span", options, success, safety, guard),
        "jumps_attempted": sum(m.jump is not None for m in run.missions),
        "jumps_succeeded": jumps_ok,
        "refused": sum(m.outcome == "refused" for m in run.missions),
        "coverage": coverage,
        "coverage_seen": tracker.fraction(tracker.seen),
        "coverage_driven": tracker.fraction(tracker.driven),
        "coverage_per_part": [tracker.fraction(covered, bars) for bars in part_bars],
        "parts": len(parts),
        "parts_completed": run.parts_completed,
        "route_length_m": float(sum(p["route"].length for p in run.plans)),
        "plan_length_m": float(sum(p["plan"].length_m for p in run.plans)),
        "legs": sum(len(p["plan"].legs) for p in run.plans),
        "pivots_planned": sum(p["plan"].pivots for p in run.plans),
        "pivots_done": sum(r.pivots_done for r in run.runs),
        "reseats": sum(r.reseats for r in run.runs),
        "driven_m": float(sum(r.driven_m for r in run.runs)),
        "jump_outcomes": [m.outcome for m in run.missions],
        "jump_steps": [len(m.plan.steps) if m.plan else 0 for m in run.missions],
        "outcome": "completed" if run.succeeded else ("stopped" if run.failed else "running"),
        "reason": run.reason,
        "mujoco_warnings": warnings,
        "sim_time_s": stats.sim_time_s,
        "wall_time_s": time.perf_counter() - wall0,
        "timed_out": stats.timed_out,
    }


class _SpanTracked:
    """The guarded span run with the coverage tracker watching each tick; each part's plan and
    the switching decisions handed to the recorder."""

    def __init__(self, controller, tracker: CoverageTracker, run: SpanRun, recorder=None):
        self.controller = controller
        self.tracker = tracker
        self.run = run
        self.recorder = recorder
        self._logged = 0

    @property
    def done(self) -> bool:
        return self.controller.done

    @property
    def wants_depth(self) -> bool:
        return self.run.wants_depth

    def update(self, obs):
        self.tracker.update(obs)
        command = self.controller.update(obs)
        if self.recorder is not None:
            while self._logged < len(self.run.plans):
                planning = self.run.plans[self._logged]
                _record_plan(self.recorder, planning["points"], planning)
                self._logged += 1
            pending = self.run.pending
            if pending is not None:
                self.run.pending = None
                self.recorder.log_perception(pending[0], frame=pending[1])
        return command


@register(
    "bridge-span",
    "inspect a two-part truss span: map each part on arrival, drive its bars, jump the 7 cm splice",
    backends=("sim",),
)
def bridge_span(options: RunOptions) -> dict:
    return run_bridge_span(options)
