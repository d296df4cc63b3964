"""From an inspection route to the robot's manoeuvres: straight drives and pivot steps.

The route (Algorithm 5, over the structure graph of Algorithm 4) is a walk through graph nodes;
each piece between two nodes is a *leg*, a straight run along one member's centre line. The
robot drives each leg with one foot leading (`controllers.steer.LineDrive`), and changes legs:

- straight on (the next leg within 12 deg): the lead foot drives to the node and on;

- at a dead end (the next leg comes straight back): it drives as far as its footprint stays on
  the steel, then drives back the other way, the other foot leading;
- at a turn: by a pivot step (`controllers.pivot.PivotStep`) about the foot it stops on the node:
  the other foot swings round to the next leg, either ahead (the robot keeps its leading foot) or
  behind. Which foot, and which side, is the first candidate whose stop pose and final pose both
  keep the whole footprint on the steel (`planners.free_space.FreeSpace`) and whose swing is
  within the yaw joints' range; candidates that leave the camera (front) foot leading come first.
  The base may stop up to `EARLY_M` short of the node where the steel ends at it, or pivot where
  it stands a little past it; the swing is aimed (`aim_landing`) so the foot lands on the next
  member's centre line from where the base stands, and the executor aims it again from where the
  base really is. A base stopped short that way stands off the next member's line (at a truss
  corner, 13 cm short, it stood 9.6 cm off the diagonal beyond and the drive along it was stopped
  at the edge): more than `SEAT_M` off, it is set onto the line too by a second pivot about the
  foot that just landed (`_seat`). Where no pivot lands on a dead end that is one bar with the
  member straight across the junction (an arm of a cross's or a T's through bar, an I's flange or
  a K's main bar too short to land on), the turn is onto that bar's line through the two members'
  far ends (a short member's own graph nodes gave its direction to 15 degrees), the swing landing
  on the member across and the base foot then leading into the dead end; that bar's legs are moved
  onto the line. Where no pivot reaches the next member even so (a stub shorter than the robot,
  with no member across or one too short as well), the robot leaves it to the camera and goes on
  where the route comes back to that node, turning where that member's line crosses its own; the
  plan lists such legs as `skipped` (also a stub no pivot reaches at the route's end, which then
  ends before it).

Frame: the map frame the route is given in (metres, radians). The robot starts with its front
foot at `front` and its rear foot at `rear`, and first moves along its own axis onto the route's
start (a route begins at a bar's end, usually behind the robot: it backs up to cover it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planners.errors import MotionPlanError
from planners.free_space import FreeSpace

SPACING_M = 0.5
MAX_SWING_RAD = 2.85
MERGE_DEG = 12.0
REVERSE_DEG = 168.0
JUNCTION_M = 0.3  # the route is back at a junction when a leg starts this close to it
PAST_NODE_M = 0.15  # a foot already this far past a turn's node pivots where it stands
EARLY_M = 0.15  # a base foot may stop this far short of a turn's node (1 cm steps)
STUB_M = 0.8  # a route that ends in a stub no pivot reaches, this short, ends before it
# a pivot's base foot this far off the next member's centre line is set onto it by a second
# pivot (`_seat`): 0.18 m of wheels and array on a 0.26 m member have 4 cm either side; the
# default spans' pivots stood 1.2-3.9 cm off and the trailing foot drove onto the line, seed
# 8's base stopped 13 cm short of a truss corner stood 9.6 cm off the diagonal beyond it
SEAT_M = 0.05


@dataclass(frozen=True)
class Drive:
    lead: str  # "front" or "rear": the foot ahead in the direction of motion
    origin: np.ndarray  # (2,) a point of the line
    direction: np.ndarray  # (2,) unit, the direction of motion
    stop_at: float  # where the lead foot stops, metres along `direction` from `origin`

    @property
    def goal(self) -> np.ndarray:
        return self.origin + self.stop_at * self.direction


@dataclass(frozen=True)
class Pivot:
    base: str  # the foot that stays clamped
    angle_rad: float  # counter-clockwise swing of the other foot about it
    at: np.ndarray  # (2,) the base foot's position
    # the next leg's centre line (a point, a unit direction): where the swinging foot should
    # land, so the executor can aim the swing from where the base foot really is
    line_origin: np.ndarray | None = None
    line_direction: np.ndarray | None = None


@dataclass(frozen=True)
class InspectionPlan:
    legs: tuple[tuple[np.ndarray, np.ndarray], ...]
    actions: tuple[Drive | Pivot, ...]
    length_m: float  # the route's length (legs), metres
    skipped: tuple[int, ...] = ()  # legs no pivot could reach: seen from the node only

    @property
    def pivots(self) -> int:
        return sum(isinstance(a, Pivot) for a in self.actions)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    """Counter-clockwise angle from direction a to direction b, in (-pi, pi]."""
    return math.atan2(a[0] * b[1] - a[1] * b[0], float(a @ b))


def aim_landing(
    base: np.ndarray,
    line_origin: np.ndarray,
    line_direction: np.ndarray,
    planned: np.ndarray,
    span_m: float = SPACING_M,
) -> np.ndarray | None:
    """The unit direction from the base foot `base` (2,) that lands the swinging foot, `span_m`
    away, on the line (`line_origin`, `line_direction`): of the two, the one nearer the unit
    direction `planned`; None if the line is out of reach.

    The landing B + r (cos t, sin t) is on the line where n . (B + r u(t) - p) = 0, n the line's
    normal: cos(t - phi_n) = n . (p - B) / r.
    """
    u = np.asarray(line_direction, float)
    u = u / np.linalg.norm(u)
    n = np.array([-u[1], u[0]])
    c = float(n @ (np.asarray(line_origin, float) - np.asarray(base, float))) / span_m
    if abs(c) >= 1.0:
        return None
    phi_n = math.atan2(n[1], n[0])
    options = [phi_n + s * math.acos(c) for s in (1.0, -1.0)]
    t = max(options, key=lambda t: math.cos(t) * planned[0] + math.sin(t) * planned[1])
    return np.array([math.cos(t), math.sin(t)])


def _intersection(a1, b1, a2, b2) -> np.ndarray | None:
    d1, d2 = b1 - a1, b2 - a2
    den = d1[0] * d2[1] - d1[1] * d2[0]
    if abs(den) < 1e-9:
        return None
    t = ((a2[0] - a1[0]) * d2[1] - (a2[1] - a1[1]) * d2[0]) / den
    return a1 + t * d1


def legs_from_route(
    points: np.ndarray, kinds: list[str] | None = None, max_shift_m: float = 0.6
) -> list[tuple[np.ndarray, np.ndarray]]:
    """A route's node positions (k, 2) as straight legs (start, end).

    With the node `kinds` ("junction" for a cross area's centre node), a passage through a cross
    area (border -> junction -> border) turns where the two members' centre lines meet, not at
    the area's centroid (off both lines on a K); where they meet too far from the area (over
    `max_shift_m` from its borders), it turns at the centroid. Straight on or straight back
    through an area, the legs join the two border nodes. Without kinds, each piece is a leg.
    """
    pts = [np.asarray(p, float) for p in points]
    kinds = list(kinds) if kinds is not None else ["end"] * len(pts)
    bars: list[tuple[np.ndarray, np.ndarray, np.ndarray | None]] = []  # (a, b, junction before)
    via = None
    for i in range(len(pts) - 1):
        if kinds[i + 1] == "junction":
            via = pts[i + 1]
        if "junction" in (kinds[i], kinds[i + 1]) or np.linalg.norm(pts[i + 1] - pts[i]) < 1e-6:
            continue
        bars.append((pts[i], pts[i + 1], via))
        via = None
    if not bars:
        bars = [
            (p, q, None)
            for p, q in zip(pts[:-1], pts[1:], strict=True)
            if np.linalg.norm(q - p) > 1e-6
        ]
    if not bars:
        raise MotionPlanError("the route has no length")
    legs = [[bars[0][0], bars[0][1]]]
    for a2, b2, junction in bars[1:]:
        a1, b1 = legs[-1]
        if np.linalg.norm(b1 - a2) < 1e-6:
            legs.append([a2, b2])
            continue
        turn = abs(math.degrees(_angle(b1 - a1, b2 - a2)))
        if not MERGE_DEG <= turn <= REVERSE_DEG:
            legs.append([b1, a2])
            legs.append([a2, b2])
            continue
        x = _intersection(a1, b1, a2, b2)
        if x is None or max(np.linalg.norm(x - b1), np.linalg.norm(x - a2)) > max_shift_m:
            x = junction if junction is not None else (b1 + a2) / 2
        legs[-1][1] = x
        legs.append([x, b2])
    return [(a, b) for a, b in legs if np.linalg.norm(b - a) > 1e-6]


def centred_legs(
    legs: list[tuple[np.ndarray, np.ndarray]],
    steel,
    max_shift_m: float = 0.08,
    width_ratio: float = 1.2,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Each leg moved across itself onto the middle of the steel it runs along, consecutive
    legs joined again where their moved lines meet.

    A graph node is a cluster's centroid or a border's middle: where a member's cluster holds
    a little of the member beside it (a diagonal's wedge), the node sits centimetres off the
    member's centre line, which on a 26 cm member leaves a 18 cm footprint no room. The
    middle is that of the narrowest of the cross-sections at 20, 35, 50, 65 and 80 % of the leg
    through the steel piece under it (a section that meets a joining member is wider, never
    narrower), if it is no wider than `width_ratio` times the median of the legs' narrowest
    sections (a leg inside a junction has no member's width anywhere); a leg without one, or
    whose shift would exceed `max_shift_m`, stays where it is. The leg is shifted, not turned:
    a direction fitted through middles a few decimetres apart, on an outline traced at 1 cm,
    was off by as much as the graph's.
    """
    import shapely  # noqa: PLC0415 (only this step needs it)

    narrowest = []  # per leg: (width, offset) or None
    for a, b in legs:
        d = _unit(b - a)
        n = np.array([-d[1], d[0]])
        sections = []
        for f in (0.2, 0.35, 0.5, 0.65, 0.8):
            p = a + f * (b - a)
            cut = steel.intersection(shapely.LineString([p - 0.5 * n, p + 0.5 * n]))
            for piece in getattr(cut, "geoms", [cut]):
                if piece.is_empty or piece.distance(shapely.Point(*p)) > 1e-6:
                    continue
                ends = np.asarray(piece.coords)
                sections.append((piece.length, float(((ends[0] + ends[-1]) / 2 - p) @ n)))
        narrowest.append(min(sections) if sections else None)
    widths = [w[0] for w in narrowest if w is not None]
    limit = width_ratio * float(np.median(widths)) if widths else 0.0
    moved = []
    for (a, b), section in zip(legs, narrowest, strict=True):
        d = _unit(b - a)
        n = np.array([-d[1], d[0]])
        off = section[1] if section is not None and section[0] <= limit else 0.0
        if abs(off) > max_shift_m:
            off = 0.0
        moved.append([a + off * n, b + off * n])
    for k in range(len(legs) - 1):
        if np.linalg.norm(legs[k][1] - legs[k + 1][0]) > 1e-6:
            continue  # not joined (a skipped stub's return)
        a1, b1 = moved[k]
        a2, b2 = moved[k + 1]
        turn = abs(math.degrees(_angle(b1 - a1, b2 - a2)))
        x = _intersection(a1, b1, a2, b2) if MERGE_DEG <= turn <= REVERSE_DEG else None
        if x is None or np.linalg.norm(x - legs[k][1]) > 2 * max_shift_m:
            x = (b1 + a2) / 2
        moved[k][1] = x
        moved[k + 1][0] = x.copy()
    return [(a, b) for a, b in moved if np.linalg.norm(b - a) > 1e-6]


class _Robot:
    """The planner's idea of where the feet are (front, rear)."""

    def __init__(self, front: np.ndarray, rear: np.ndarray):
        self.feet = {"front": np.asarray(front, float), "rear": np.asarray(rear, float)}

    def other(self, foot: str) -> str:
        return "rear" if foot == "front" else "front"


def plan_inspection(
    route_points: np.ndarray,
    free_space: FreeSpace,
    kinds: list[str] | None = None,
    front: np.ndarray = (0.0, 0.0),
    rear: np.ndarray = (-SPACING_M, 0.0),
    step_m: float = 0.005,
    end_lead: str | None = None,
    centre_legs: bool = False,
    end_past_m: float = 0.3,
    lead_in_first: bool = False,
) -> InspectionPlan:
    """The manoeuvres that walk `route_points` (k, 2) with the feet starting at front / rear.

    `end_lead` ("front" or "rear"), if given, is the foot that must lead on the route's last
    leg (a robot that must end facing a given way: the front foot, with the camera, toward a
    jump ahead); a turn onto the last leg then takes only pivots that leave that foot leading,
    and a route that would still end with the other one leading raises MotionPlanError.
    With `centre_legs`, every leg is moved onto the middle of the steel it runs along
    (`centred_legs`) before anything is planned on it. At the route's end the lead foot drives
    on up to `end_past_m` past the last point where the steel allows (the graph's end node sits
    a little inside a bar's end); 0 stops it there (a route that ends at a pose). With
    `lead_in_first`, a route that starts at a cross area the robot stands in (a truss's
    corner) has the way there along the robot's axis as its first piece, so the turn onto the
    first member is where the centre lines meet.
    """
    points = np.asarray(route_points, float)
    kinds = list(kinds) if kinds is not None else None
    if lead_in_first and kinds and kinds[0] == "junction":
        # a route that starts at a cross area the robot stands in (a truss's corner): the way
        # there along the robot's own axis is the first piece, so that the turn onto the first
        # member is where the two centre lines meet (`legs_from_route`), not at a border node
        f0, r0 = np.asarray(front, float), np.asarray(rear, float)
        axis = _unit(f0 - r0)
        onto = f0 + float((points[0] - f0) @ axis) * axis
        points = np.vstack([f0, onto, points])
        kinds = ["end", "end", *kinds]
    legs = legs_from_route(points, kinds)
    if centre_legs:
        legs = centred_legs(legs, free_space.polygon)
    fs = free_space

    def valid(mid: np.ndarray, direction: np.ndarray) -> bool:
        yaw = math.atan2(direction[1], direction[0])
        return fs.valid_pose(float(mid[0]), float(mid[1]), yaw)

    def farthest(lead_from: np.ndarray, d: np.ndarray, limit: float) -> float:
        """How far the lead foot can go along d (<= limit) with the footprint on steel, one step
        short of the last valid pose (so the drive's own guard never meets the edge exactly)."""
        reach, t = 0.0, 0.0
        while t <= limit + 1e-9:
            mid = lead_from + t * d - 0.5 * SPACING_M * d
            if not valid(mid, d):
                break
            reach = t
            t += step_m
        return max(0.0, reach - step_m) if t <= limit + 1e-9 else reach

    robot = _Robot(np.asarray(front, float), np.asarray(rear, float))
    actions: list[Drive | Pivot] = []

    def drive(lead: str, direction: np.ndarray, distance: float, line: np.ndarray) -> None:
        """The lead foot `distance` further along the line through `line`: the robot steers
        onto that line (a leg's centre line), so lateral offsets do not build up."""
        if distance <= 1e-3:
            return
        stop = float((robot.feet[lead] - line) @ direction) + distance
        actions.append(Drive(lead, np.asarray(line, float).copy(), direction, stop))
        robot.feet[lead] = line + stop * direction
        robot.feet[robot.other(lead)] = robot.feet[lead] - SPACING_M * direction

    def lead_for(d: np.ndarray) -> str:
        f, r = robot.feet["front"], robot.feet["rear"]
        return "front" if (f - r) @ d > 0 else "rear"

    # first onto the route's start: along the robot's own axis to where the start node projects
    # on it (usually behind the robot, at the end of the bar it stands on); a dead end there
    # makes the robot back up as far as the steel allows, a member there makes it turn
    f0, r0 = robot.feet["front"], robot.feet["rear"]
    axis = _unit(f0 - r0)
    start = legs[0][0]
    along = float((start - f0) @ axis)
    if abs(along) > 0.05:
        legs.insert(0, (f0.copy(), f0 + along * axis))
        lead_in = 1
    else:
        lead_in = 0

    skipped: list[int] = []
    i = 0
    while i < len(legs):
        a, b = legs[i]
        d = _unit(b - a)
        lead = lead_for(d)
        to_node = float((b - robot.feet[lead]) @ d)
        j = i + 1
        while True:
            nxt = legs[j] if j < len(legs) else None
            if nxt is None or abs(math.degrees(_angle(d, nxt[1] - nxt[0]))) >= REVERSE_DEG:
                # the route's end or a dead end: as far as the steel allows (past the node if
                # it does: the graph's end node sits a little inside the steel's end). Within
                # MERGE_DEG of the robot's own axis it drives straight on along that axis: the
                # last piece of a bar (centre to end node) is a few degrees off the piece before
                # it, and turning the whole robot onto it swung the trailing foot sideways,
                # which at a junction's edge left no room to drive at all
                axis = _unit(robot.feet[lead] - robot.feet[robot.other(lead)])
                if abs(math.degrees(_angle(d, axis))) < MERGE_DEG:
                    line, d = robot.feet[lead].copy(), axis
                    to_node = float((b - robot.feet[lead]) @ d)
                else:
                    line = a
                past = end_past_m if nxt is None else 0.3
                drive(lead, d, farthest(robot.feet[lead], d, to_node + past), line)
                break
            d_next = _unit(nxt[1] - nxt[0])
            if abs(math.degrees(_angle(d, d_next))) < MERGE_DEG:  # straight on: to the node
                drive(lead, d, to_node, a)
                break
            need = end_lead if j == len(legs) - 1 else None
            choice = _turn(robot, lead, robot.other(lead), b, d, d_next, valid, need)
            if choice is None:
                # a stub too short to land on: land on its line across the node instead (on
                # the member it continues), the base foot then leading into the stub
                through = _through_line(legs, i, j)
                x = None if through is None else _intersection(a, b, *through)
                if x is not None and np.linalg.norm(x - b) <= JUNCTION_M:
                    u = _unit(through[1] - through[0])
                    choice = _turn(robot, lead, robot.other(lead), x, d, u, valid, need)
                    if choice is not None:
                        _onto_line(legs, *through)
                        a, b, d_next = legs[i][0], legs[i][1], u
            if choice is not None:
                base_dist, base, angle, new_pos = choice
                drive(lead, d, base_dist, a)
                actions.append(Pivot(base, angle, robot.feet[base].copy(), b.copy(), d_next.copy()))
                robot.feet[robot.other(base)] = new_pos
                seat = _seat(robot, base, b, d_next, valid)
                if seat is not None:  # the base foot stopped short: set onto the line too
                    actions.append(seat[0])
                    robot.feet[base] = seat[1]
                break
            # no pivot reaches the next member (a stub shorter than the robot, say): leave it
            # to the camera and go on with the route where it comes back to this node
            back = next(
                (k for k in range(j + 1, len(legs)) if np.linalg.norm(legs[k][0] - b) < JUNCTION_M),
                None,
            )
            if back is None:
                rest = sum(float(np.linalg.norm(q - p)) for p, q in legs[j:])
                if rest > STUB_M:
                    raise MotionPlanError(
                        f"no pivot turns the robot from leg {i} to leg {j} at "
                        f"({b[0]:.2f}, {b[1]:.2f}) with the footprint on the steel"
                    )
                # the route ends in a stub no pivot reaches: the robot drives up to the node
                # and leaves the rest to the camera
                drive(lead, d, farthest(robot.feet[lead], d, to_node), a)
                skipped.extend(range(j, len(legs)))
                j = len(legs)
                break
            skipped.extend(range(j, back))
            j = back
            # it resumes on the member the route comes back along, turning where that member's
            # line crosses this leg's (near this node), else at this node
            p, q = legs[j]
            x = _intersection(a, b, p, q)
            if x is not None and np.linalg.norm(x - b) <= JUNCTION_M:
                b = x
                legs[i] = (a, b)
                to_node = float((b - robot.feet[lead]) @ d)
            legs[j] = (b.copy(), q)
        i = j
    last = next((a for a in reversed(actions) if isinstance(a, Drive)), None)
    if end_lead is not None and last is not None and last.lead != end_lead:
        raise MotionPlanError(
            f"the route ends with the {last.lead} foot leading, not the {end_lead} foot"
        )
    route_legs = legs[lead_in:]
    length = float(sum(np.linalg.norm(e - s) for s, e in route_legs))
    return InspectionPlan(
        tuple(route_legs),
        tuple(actions),
        length,
        tuple(k - lead_in for k in skipped if k >= lead_in),
    )


def _run_end(legs, k: int, step: int = 1) -> int:
    """The last leg of the straight run starting at leg `k` (each leg within MERGE_DEG of the
    one before), walking forward (`step` 1) or backward (-1) through `legs`."""
    while 0 <= k + step < len(legs):
        a, b = legs[k] if step > 0 else legs[k][::-1]
        p, q = legs[k + step] if step > 0 else legs[k + step][::-1]
        if np.linalg.norm(p - b) > 1e-6 or abs(math.degrees(_angle(b - a, q - p))) >= MERGE_DEG:
            break
        k += step
    return k


def _through_line(legs, i: int, j: int):
    """For a turn from leg `i` onto leg `j` at a junction: if leg `j` starts a dead end (a
    straight run out to a free end and back, or to the route's end) and another member of the
    route leaves the same junction straight the other way (within 2 MERGE_DEG), their common
    centre line: (its far end on that other member, its end in the dead end); None otherwise.

    The two are one physical bar through the junction (a cross's, a T's or a K's through bar,
    an I's flange). Its line is taken through the two members' far ends, a metre or more apart:
    a short member's own graph nodes (a centroid and a border middle a few decimetres apart)
    gave its direction to 15 degrees, which put a landing on the far member 20 cm off its
    middle. Both ends are graph end nodes, which lie on the bars' centre lines.
    """
    node = legs[j][0]
    q = _run_end(legs, j)
    if q + 1 < len(legs):
        back = abs(math.degrees(_angle(legs[q][1] - legs[q][0], legs[q + 1][1] - legs[q + 1][0])))
        if back < REVERSE_DEG:
            return None
    end = legs[q][1]
    out = _unit(end - node)
    far = None
    for k in range(len(legs)):
        if k in (i, *range(j, q + 1)):
            continue
        for step, (p0, p1) in ((1, legs[k]), (-1, legs[k][::-1])):
            if np.linalg.norm(p0 - node) > JUNCTION_M or np.linalg.norm(p1 - p0) < 1e-6:
                continue
            if abs(math.degrees(_angle(-out, p1 - p0))) > 2 * MERGE_DEG:
                continue
            last = _run_end(legs, k, step)
            tip = legs[last][1] if step > 0 else legs[last][0]
            if far is None or np.linalg.norm(tip - node) > np.linalg.norm(far - node):
                far = tip
    if far is None:
        return None
    return far, end


def _onto_line(legs, far: np.ndarray, end: np.ndarray, tol_m: float = 0.12) -> None:
    """Every leg along the bar from `far` to `end` (both its ends within `tol_m` of that line
    and between its ends, its direction within 2 MERGE_DEG of the line's) moved onto the line:
    its end points projected onto it. Where such a leg joins one that leaves the bar, both
    meet where the other leg's line crosses the bar's (a junction's turning point)."""
    u = _unit(end - far)
    n = np.array([-u[1], u[0]])
    length = float(np.linalg.norm(end - far))

    def along(leg) -> bool:
        a, b = leg
        if np.linalg.norm(b - a) < 1e-6:
            return False
        if abs(math.degrees(_angle(u, b - a))) % 180.0 > 2 * MERGE_DEG and (
            180.0 - abs(math.degrees(_angle(u, b - a))) > 2 * MERGE_DEG
        ):
            return False
        return all(
            abs(float((p - far) @ n)) <= tol_m and -0.05 <= float((p - far) @ u) <= length + 0.05
            for p in (a, b)
        )

    def on(p: np.ndarray) -> np.ndarray:
        return far + float((p - far) @ u) * u

    moved = [along(leg) for leg in legs]
    new = [
        [on(a), on(b)] if m else [a.copy(), b.copy()] for (a, b), m in zip(legs, moved, strict=True)
    ]
    for k in range(len(legs) - 1):
        if moved[k] == moved[k + 1] or np.linalg.norm(legs[k][1] - legs[k + 1][0]) > 1e-6:
            continue
        p, q = legs[k + 1] if moved[k] else legs[k]
        x = _intersection(p, q, far, end)
        if x is not None and np.linalg.norm(x - legs[k][1]) <= JUNCTION_M:
            new[k][1] = x
            new[k + 1][0] = x.copy()
    legs[:] = [(a, b) for a, b in new]


def _seat(robot, base: str, node: np.ndarray, d_next: np.ndarray, valid):
    """After a pivot about `base` that landed the other foot on the next member's centre line
    (through `node` along `d_next`): where the base foot stands more than `SEAT_M` off that
    line (it stopped short of the node), a second pivot about the landed foot that sets the
    base onto the line too, the robot then straight along the member: (that pivot, where the
    base foot lands); None where the base is near enough, the line is out of reach, or the
    seated pose leaves the steel."""
    landed = robot.feet[robot.other(base)]
    at = robot.feet[base]
    n = np.array([-d_next[1], d_next[0]])
    if abs(float((at - node) @ n)) <= SEAT_M:
        return None
    before = _unit(at - landed)
    to = aim_landing(landed, node, d_next, before)
    if to is None:
        return None
    angle = _angle(before, to)
    if abs(angle) > MAX_SWING_RAD or not valid(landed + 0.5 * SPACING_M * to, to):
        return None
    pivot = Pivot(robot.other(base), angle, landed.copy(), node.copy(), d_next.copy())
    return pivot, landed + SPACING_M * to


def _turn(robot, lead, trail, node, d, d_next, valid, need_lead=None):
    """The first workable pivot at `node`: (lead's drive, base foot, swing angle, its landing);
    with `need_lead`, only pivots after which that foot leads along `d_next`."""
    candidates = []
    # the lead foot stops on the node (its stop pose is on this leg), or the trailing foot does
    # (the lead then stands half a span past the node, which must be steel). Where the node is
    # at the very end of the steel (a K's diagonal ends square at the junction), the base may
    # stop up to EARLY_M short of it; a base foot a little past the node already (back from a
    # dead end shorter than the robot, which could not drive further) pivots where it stands.
    for base in (lead, trail):
        offset = 0.0 if base == lead else SPACING_M
        to_node = float((node - robot.feet[lead]) @ d) + offset
        if to_node < -PAST_NODE_M:
            continue
        if to_node < 0.0:
            stops = [(0.0, 0.0, robot.feet[base])]  # (short of the node, lead's drive, base)
        else:
            shorts = np.arange(0.0, min(EARLY_M, to_node) + 1e-9, 0.01)
            stops = [
                (float(s), to_node - float(s), node - s * d)
                for s in shorts
                if valid(node + (offset - s - 0.5 * SPACING_M) * d, d)
            ]
        for side in (1.0, -1.0):  # the swinging foot lands ahead of / behind the base
            for short, lead_stop, at in stops:
                # base -> swinging foot before the swing: along the leg after a drive, else
                # the robot's axis where it stands
                if lead_stop > 1e-3:
                    swing_from = d * (-1.0 if base == lead else 1.0)
                else:
                    swing_from = _unit(robot.feet[robot.other(base)] - robot.feet[base])
                # aimed onto the next member's centre line from where the base stands (the
                # executor aims the same way from where the base really is)
                swing_to = aim_landing(at, node, d_next, side * d_next)
                if swing_to is None:
                    continue
                angle = _angle(swing_from, swing_to)
                if abs(angle) > MAX_SWING_RAD:
                    continue
                if not valid(at + 0.5 * SPACING_M * swing_to, swing_to):
                    continue
                swinging = robot.other(base)
                front_leads = (swinging == "front") == (side > 0)
                if need_lead is not None and front_leads != (need_lead == "front"):
                    continue
                landing = at + SPACING_M * swing_to
                candidates.append(
                    (not front_leads, abs(angle), short, (lead_stop, base, angle, landing))
                )
                break
    if not candidates:
        return None
    candidates.sort(key=lambda c: c[:3])
    return candidates[0][3]
