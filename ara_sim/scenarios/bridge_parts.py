"""A bridge span part's plan: its route to the splice and the line-up facing the next part.

On arriving on a part the robot gets that part's structure map (`ara_sim.scenarios.bridge_span`)
and plans as in the inspect scenarios (`ara_sim.scenarios.inspect`): segmentation, graph, a
covering route (Algorithm 5) from where it stands to a fixed end, an RRT check, drives and
pivots; the routes' legs are centred on the steel (`planners.inspection.centred_legs`).

The route of every part but the last ends at the splice: its fixed end is the graph node at
the part's far end (along the span's axis) whose route plans shortest, and it goes on to the
*line-up*: out to the steel's end along the member through that node, then back, the rear foot
leading, to where the front foot (and its camera) stands `STANDOFF_M` short of the end, facing
the next part (a robot that would get there facing away turns round at the panel point behind:
two quarter pivots about the front foot, the rear onto the transverse member and on round,
then front first to the line-up). The last part's route ends at its farthest node (as in
inspect).

A foot turning in place sweeps a circle as wide as its housing's diagonal (`SWEEP_M`), wider
than the 26 cm transverse member at the splice is from its centre line to the steel's end: a
pivot there about a foot on the member's centre line turned that foot with its corners past
the end, against the side of the next part's member 2 cm beyond and 7 cm higher (seed 5: the
turn stalled, and the robot was pushed 4 cm and 6 deg off). So a pivot whose base foot's
sweep would pass the splice end is made that much further back (`_clear_of_splice`): the
drive into it stops short, or runs on a line moved back on the member, wherever the feet
still stand on the mapped steel before and after the swing.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import shapely

from ara_sim.scenarios.inspect import map_structure, plan_route
from perception.errors import AraError
from planners.errors import MotionPlanError
from planners.inspection import SPACING_M, Drive, Pivot
from planners.rrt import RRTParams, plan_member
from planners.surfaces import FOOT_LENGTH_M, FOOT_WIDTH_M

STANDOFF_M = 0.8  # the front foot's centre this far short of the splice: the camera sees it
MEMBER_MAX_M = 0.4  # a cut across a member no longer than this is the member's width
SWEEP_M = float(np.hypot(FOOT_LENGTH_M / 2, FOOT_WIDTH_M / 2))  # a foot turning in place
SWEEP_CLEAR_M = 0.02  # the sweep this far inside the mapped splice end (the map's few cm)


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
    x_end = float(best["line_up"][0]) + STANDOFF_M
    best["plan"] = _clear_of_splice(best["plan"], world["feet_ok"], x_end)
    return {**world, **best}


def _rotate(v: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def _clear_of_splice(plan, feet_ok, x_end: float):
    """`plan` with every pivot whose base foot, turning in place, would sweep past
    `x_end - SWEEP_CLEAR_M` (the splice end along +x) moved back by that much: the drive into
    it ends that much further back in x (its line moved, the stop kept), the pivot with it.
    A pivot stays where it is if the feet would not stand on the steel there (`feet_ok`,
    before and after the swing) or no drive leads into it."""
    actions = list(plan.actions)
    for i, pivot in enumerate(actions):
        if not isinstance(pivot, Pivot) or i == 0 or not isinstance(actions[i - 1], Drive):
            continue
        over = float(pivot.at[0]) + SWEEP_M + SWEEP_CLEAR_M - x_end
        if over <= 0.0:
            continue
        drive = actions[i - 1]
        shift = np.array([over, 0.0])
        lead = drive.goal - shift
        trail = lead - SPACING_M * drive.direction
        front, rear = (lead, trail) if drive.lead == "front" else (trail, lead)
        base, other = (front, rear) if pivot.base == "front" else (rear, front)
        if np.linalg.norm(base - (pivot.at - shift)) > 0.02:
            continue  # the pivot is not where the drive leaves the feet
        swung = base + _rotate(other - base, pivot.angle_rad)
        after = (base, swung) if pivot.base == "front" else (swung, base)
        if not (_feet_fit(feet_ok, front, rear) and _feet_fit(feet_ok, *after)):
            continue
        actions[i - 1] = replace(drive, origin=drive.origin - shift)
        actions[i] = replace(pivot, at=pivot.at - shift)
    return replace(plan, actions=tuple(actions))


def _feet_fit(feet_ok, front: np.ndarray, rear: np.ndarray) -> bool:
    """Both feet on the steel, each along the arm (the robot straight)."""
    yaw = float(np.arctan2(*(front - rear)[::-1]))
    return bool(feet_ok((*front, yaw), (*rear, yaw)))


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


def reseat_pivot(
    steel, feet_ok, front: np.ndarray, rear: np.ndarray, always: bool = False
) -> Pivot | None:
    """A pivot that sets a foot standing off the steel back onto its member, or None.

    `front`, `rear`: the feet's poses (x, y, yaw) in the map frame; `feet_ok(front, rear)` the
    route's footprint check (`map_structure`). A jump's steps are open loop: each landing is
    1-3 cm and a few degrees off, and after six of them a foot stood 8 cm off a chord's middle,
    its footprint over the edge, so that every drive's edge guard stopped at once (seed 2).
    The front foot if its footprint is off the steel, else the rear one, swings about the
    other onto the middle of the member across the robot's axis at it (the executor aims the
    landing onto that line from where the base foot really is; a base that does not adhere,
    or a landing that is not confirmed, ends the pivot before anything else is released);
    None if both stand on the steel (unless `always`: then the rear foot is set down again
    all the same, in line with the front one where it stands on a junction) or no member lies
    within 0.15 m of the foot across the axis.

    `always` is for the first look after a jump: the jump ends with the arm bent (joints 3
    and 4 at +-0.6 rad, the feet closer than the mobile spacing), and a drive straight away
    straightened it with both feet held down: the feet rose 3-4 mm off their wheels, which
    then spun in the air at the commanded speed while the robot stood still and odometry ran
    ahead by metres (seeds 0, 1 and 4: a drive stopped by the guard, or a pivot made where
    the robot was not). A pivot lifts the rear foot and sets it down in the mobile pose.
    """
    if feet_ok(front, rear) and not always:
        return None
    off, base = ("front", "rear") if not feet_ok(front, front) else ("rear", "front")
    feet = {"front": np.asarray(front[:2], float), "rear": np.asarray(rear[:2], float)}
    axis = feet["front"] - feet["rear"]
    axis = axis / np.linalg.norm(axis)
    across = np.array([-axis[1], axis[0]])
    p = feet[off]
    cut = steel.intersection(shapely.LineString([p - 0.5 * across, p + 0.5 * across]))
    pieces = [g for g in getattr(cut, "geoms", [cut]) if g.length > 0]
    piece = min(pieces, key=lambda g: g.distance(shapely.Point(*p)), default=None)
    if piece is not None and piece.length <= MEMBER_MAX_M:
        ends = np.asarray(piece.coords)
        middle = (ends[0] + ends[-1]) / 2
        if abs(float((middle - p) @ across)) <= 0.15:
            return Pivot(base, 0.0, feet[base].copy(), middle, axis)
    pose = [float(v) for v in (front if base == "front" else rear)]  # its real yaw
    if always and feet_ok(pose, pose):
        # on a junction (no member's width across the axis): in line with the other foot
        return Pivot(base, 0.0, feet[base].copy(), feet[base].copy(), axis)
    return None
