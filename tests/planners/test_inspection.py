"""Inspection manoeuvres on the true graphs: every pose on the true steel, every member walked.

The truth: each flat-bar scene's exact steel polygon (shapely, not the planner's FreeSpace) and
its true structure graph; the route over it is Algorithm 5's. The plan is replayed foot by foot
here, independently of the planner's own bookkeeping.
"""

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from planners.footprint import Footprint
from planners.free_space import FreeSpace
from planners.inspection import Drive, aim_landing, legs_from_route, plan_inspection
from planners.route import inspection_route
from scenes.catalog import build_scene
from scenes.flat_bars import layout
from tests.planners.feet_replay import pivot_feet

FOOT_L, FOOT_W, SPAN = 0.21, 0.19, 0.5


def _map_frame(spec):
    """World -> map (the robot's base frame at spawn: front foot at the origin, x forward)."""
    yaw = spec.truth.spawn["yaw"]
    p0 = np.asarray(spec.truth.spawn["pos"][:2], float)
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, s], [-s, c]])
    return lambda xy: (np.asarray(xy, float) - p0) @ rot.T


def _truth(shape, seed):
    spec = build_scene(shape, seed)
    to_map = _map_frame(spec)
    rects, _ = layout(shape, seed)  # the physical bars the scene is built from
    steel = shapely.union_all(
        [Polygon(to_map(np.asarray(r.polygon().exterior.coords, float))) for r in rects]
    )
    assert steel.geom_type == "Polygon"
    pos = {n.id: to_map(n.pos) for n in spec.truth.nodes}
    kinds = {n.id: ("junction" if n.kind == "cross" else "end") for n in spec.truth.nodes}
    edges = [(e.u, e.v, e.length) for e in spec.truth.edges]
    members = [(pos[e.u], pos[e.v]) for e in spec.truth.edges]
    start = min(pos, key=lambda n: np.linalg.norm(pos[n] - np.array([-SPAN, 0.0])))
    end = max(pos, key=lambda n: np.linalg.norm(pos[n] - pos[start]))
    route = inspection_route(edges, start, end)
    return steel, pos, kinds, route, members


def _foot(centre, heading):
    c, s = math.cos(heading), math.sin(heading)
    hx, hy = FOOT_L / 2, FOOT_W / 2
    corners = [(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)]
    return Polygon([(centre[0] + c * x - s * y, centre[1] + s * x + c * y) for x, y in corners])


def _replay(plan, front=(0.0, 0.0), rear=(-SPAN, 0.0)):
    """Both feet after every action, from the actions alone: [(front, rear), ...]."""
    feet = {"front": np.asarray(front, float), "rear": np.asarray(rear, float)}
    states = [dict(feet)]
    for a in plan.actions:
        if isinstance(a, Drive):
            # the lead foot starts on (or near) the line it drives along, and moves forward
            rel = feet[a.lead] - a.origin
            assert abs(rel[0] * a.direction[1] - rel[1] * a.direction[0]) < 0.1
            assert rel @ a.direction <= a.stop_at + 1e-9
            other = "rear" if a.lead == "front" else "front"
            feet[a.lead] = a.origin + a.stop_at * a.direction
            feet[other] = feet[a.lead] - SPAN * a.direction
        else:
            pivot_feet(feet, a)
            assert abs(a.angle_rad) <= 2.85
        states.append(dict(feet))
    return states


CASES = [(s, seed) for s in ("cross", "k", "l", "i", "t") for seed in (0, 1, 2)] + [
    ("k", seed) for seed in range(3, 9)
]


@pytest.mark.parametrize(("shape", "seed"), CASES)
def test_plan_on_the_true_graph_keeps_both_feet_on_steel_and_walks_every_member(shape, seed):
    steel, pos, kinds, route, members = _truth(shape, seed)
    points = np.array([pos[n] for n in route.order])
    plan = plan_inspection(points, FreeSpace(steel), [kinds[n] for n in route.order])
    states = _replay(plan)
    for k, feet in enumerate(states):
        f, r = feet["front"], feet["rear"]
        assert abs(np.linalg.norm(f - r) - SPAN) < 1e-6, f"span after action {k}"
        heading = math.atan2(f[1] - r[1], f[0] - r[0])
        for name in ("front", "rear"):
            foot = _foot(feet[name], heading)
            assert steel.buffer(1e-6).contains(foot), f"{name} foot off the steel after action {k}"
    # every true member is walked by a leg of the plan (unless the plan says it skipped it)
    walked = [(a, b) for i, (a, b) in enumerate(plan.legs) if i not in set(plan.skipped)]
    for p, q in members:
        line = shapely.LineString([p, q])
        covered = shapely.union_all([shapely.LineString([a, b]).buffer(0.01) for a, b in walked])
        assert line.intersection(covered).length >= 0.95 * line.length - 1e-9
    assert not plan.skipped  # on the true graph every member is long enough to walk


def test_legs_turn_where_the_member_lines_cross_not_at_the_area_centroid():
    # a K-like passage: bar along x, junction centroid off the line, second bar at 60 deg
    pts = np.array([[-1.0, 0.0], [-0.2, 0.0], [0.05, 0.1], [0.1, 0.17], [0.5, 0.866]])
    kinds = ["end", "border", "junction", "border", "end"]
    legs = legs_from_route(pts, kinds)
    corner = legs[0][1]
    # the two member lines (y = 0 and the line through the last two points) meet here
    d = pts[4] - pts[3]
    t = -pts[3][1] / d[1]
    expected = pts[3] + t * d
    assert np.allclose(corner, expected, atol=1e-9)
    assert np.allclose(legs[1][0], corner) and np.allclose(legs[-1][1], pts[4])


def test_a_route_with_no_length_is_refused():
    from planners.errors import MotionPlanError

    with pytest.raises(MotionPlanError):
        legs_from_route(np.array([[0.0, 0.0], [0.0, 0.0]]))


def test_aimed_landing_is_where_the_span_circle_meets_the_next_centre_line():
    # independent: shapely's intersection of the circle of the span about the base with the line
    base = np.array([0.31, 0.0])
    origin, direction = np.array([0.38, 0.0]), np.array([math.cos(2.5), math.sin(2.5)])
    line = shapely.LineString([origin - 3 * direction, origin + 3 * direction])
    circle = shapely.Point(base).buffer(SPAN, quad_segs=2048).boundary
    crossings = np.array([p.coords[0] for p in line.intersection(circle).geoms])
    for planned in (direction, -direction):
        u = aim_landing(base, origin, direction, planned, SPAN)
        assert np.isclose(np.linalg.norm(u), 1.0)
        landing = base + SPAN * u
        expected = crossings[np.argmin(np.linalg.norm(crossings - (base + SPAN * planned), axis=1))]
        assert np.linalg.norm(landing - expected) < 1e-4
    # a line farther than the span cannot be reached
    assert aim_landing(base, base + np.array([0.0, 0.6]), np.array([1.0, 0.0]), direction) is None


def test_a_base_foot_stopped_short_of_a_truss_corner_is_set_onto_the_diagonal_too():
    """A truss corner (bridge-span seed 8): down a 26 cm transverse member, rear foot leading,
    onto the 26 cm diagonal leaving the corner at 41.7 deg, the steel ending 12.5 cm beyond the
    member's centre line (a map's edge half a centimetre in). The base foot turning at the
    corner sweeps its corner past that end, so it stops short of the node, and the swing lands
    the other foot on the diagonal's line with the base 6-10 cm off it (seed 8: the drive along
    the diagonal was stopped at its edge). Truth: the exact polygons and the diagonal's true
    centre line; when the drive along it begins, both feet stand within 4 cm of that line (the
    wheels and array, 18 cm, on the 26 cm member) with their arrays and wheels on the steel."""
    x0, h, end = -0.65, 1.19, -0.775
    corner, far = np.array([x0, 0.0]), np.array([x0 + 1.337, h])
    diagonal = shapely.LineString([corner, far]).buffer(0.13, cap_style="flat")
    steel = shapely.union_all(
        [
            shapely.box(end, -0.15, 1.5, 0.15),  # the chord
            shapely.box(end, -0.15, x0 + 0.13, h + 0.15),  # the transverse member
            diagonal,
            shapely.box(far[0] - 0.13, -0.15, far[0] + 0.13, h + 0.15),
        ]
    ).intersection(shapely.box(end, -0.15, 2.0, h + 0.15))
    footprint = Footprint(0.16, 0.16, wheel_dx_m=0.0, wheel_dy_m=0.08, margin_m=0.01)
    start = (np.array([x0, 1.6]), np.array([x0, 1.1]))  # front, rear: the rear leads down
    points = np.array([start[1], corner, far])
    plan = plan_inspection(
        points, FreeSpace(steel, footprint=footprint), front=start[0], rear=start[1]
    )
    states = _replay(plan, *start)
    u = (far - corner) / np.linalg.norm(far - corner)
    along = next(
        k for k, a in enumerate(plan.actions) if isinstance(a, Drive) and a.direction @ u > 0.99
    )
    feet = states[along]  # before the drive along the diagonal
    for name in ("front", "rear"):
        rel = feet[name] - corner
        off = abs(float(u[0] * rel[1] - u[1] * rel[0]))
        assert off < 0.04, f"{name} foot {off:.3f} m off the diagonal's centre line"
        arm = feet["front"] - feet["rear"]  # each foot along the arm once it has aligned
        heading = math.atan2(arm[1], arm[0])
        c, s = math.cos(heading), math.sin(heading)
        ex, ey = np.array([c, s]), np.array([-s, c])
        p = feet[name]
        array = Polygon([p + a * 0.09 * ex + b * 0.045 * ey for a, b in _CORNERS])
        assert steel.contains(array)
        assert all(steel.contains(shapely.Point(*(p + w * 0.08 * ey))) for w in (1.0, -1.0))


_CORNERS = ((1, 1), (-1, 1), (-1, -1), (1, -1))
