"""Inspection scenarios in the physics loop, judged on the scene's ground truth.

Truth: the bars' true centre lines (coverage), the twin's safety monitor (falls, wheels off the
steel), the robot software's own guard (interventions), MuJoCo's warnings.
"""

import math

import numpy as np
import pytest
import shapely

from ara_sim.camera import structure_cloud
from ara_sim.scenarios import RunOptions, all_scenarios
from ara_sim.scenarios.inspect import CoverageTracker, plan_from_map
from ara_sim.sim_backend import SimBackend, SimConfig
from planners.inspection import Drive
from scenes.catalog import build_scene
from scenes.flat_bars import layout
from tests.planners.feet_replay import pivot_feet

# (shape, seed) runs that must inspect their whole layout; see the closing note for the sweep.
# inspect-i seed 2 fell off a flange before the magnets levelled on the step's own contacts;
# inspect-k seed 2 had a spurious end inside its junction and no plan; inspect-k seed 7 pivots
# short of a node where a diagonal ends square; inspect-l seed 0 drives into both ends rear-first;
# inspect-cross seed 2 and inspect-t seed 4 have an arm too short to land on (now reached along
# its bar from the arm across the junction)
INSPECT = [
    ("k", 3),
    ("cross", 0),
    ("t", 0),
    ("i", 2),
    ("k", 2),
    ("k", 7),
    ("l", 0),
    ("cross", 2),
    ("t", 4),
]
SPAN_M = 0.5


def test_every_flat_shape_has_an_inspection_scenario():
    names = set(all_scenarios())
    assert {f"inspect-{s}" for s in ("cross", "k", "l", "i", "t")} <= names


@pytest.mark.slow
@pytest.mark.parametrize(("shape", "seed"), INSPECT)
def test_inspection_covers_the_bars_without_leaving_the_steel(shape, seed):
    out = all_scenarios()[f"inspect-{shape}"].run(RunOptions(seed=seed))
    assert out["outcome"] == "completed", out["reason"]
    assert out["coverage"] >= 0.99
    assert out["falls"] == 0
    assert out["safety_violations"] == 0, out["violations"]  # wheel_off_steel among them
    assert out["guard_interventions"] == {}
    assert out["mujoco_warnings"] == 0
    assert out["success"] is True
    assert out["pivots_done"] == out["pivots_planned"]
    assert out["switching_checks"] > 0


def test_coverage_of_a_robot_standing_still_is_what_lies_under_it():
    """Independent truth: the true centre lines clipped by the robot's body rectangle."""
    spec = build_scene("cross", 0)
    backend = SimBackend(spec, SimConfig(seed=0))
    backend.configure()
    backend.activate()
    tracker = CoverageTracker(backend, spec)
    tracker.update(backend.read())
    f, _ = backend.twin.foot_pose(0)
    r, _ = backend.twin.foot_pose(1)
    axis = (f[:2] - r[:2]) / np.linalg.norm(f[:2] - r[:2])
    side = np.array([-axis[1], axis[0]])
    a, b = r[:2] - 0.105 * axis, f[:2] + 0.105 * axis
    body = shapely.Polygon([a - 0.095 * side, b - 0.095 * side, b + 0.095 * side, a + 0.095 * side])
    lines = [shapely.LineString([bar.p0, bar.p1]) for bar in spec.truth.bars]
    total = sum(line.length for line in lines)
    under = sum(line.intersection(body).length for line in lines)
    assert math.isclose(tracker.fraction(tracker.driven), under / total, abs_tol=0.01)
    assert not tracker.seen.any()  # no frame yet


def _to_map(spec):
    """World -> map frame (the robot's base frame at spawn: front foot at the origin)."""
    yaw = spec.truth.spawn["yaw"]
    p0 = np.asarray(spec.truth.spawn["pos"][:2], float)
    c, s = math.cos(yaw), math.sin(yaw)
    return lambda xy: (np.asarray(xy, float) - p0) @ np.array([[c, s], [-s, c]]).T


def _box(centre, axis, half_l, half_w):
    side = np.array([-axis[1], axis[0]])
    a, b = centre - half_l * axis, centre + half_l * axis
    return shapely.Polygon(
        [a - half_w * side, b - half_w * side, b + half_w * side, a + half_w * side]
    )


def _replayed_poses(plan, step_m=0.01):
    """(front, rear) after every action and every centimetre of every drive, from the actions
    alone: a drive moves its lead foot along its line, the other foot half a metre behind; a
    pivot turns the free foot about the base foot."""
    feet = {"front": np.array([0.0, 0.0]), "rear": np.array([-SPAN_M, 0.0])}
    poses = [(feet["front"].copy(), feet["rear"].copy())]
    for a in plan.actions:
        if isinstance(a, Drive):
            other = "rear" if a.lead == "front" else "front"
            start = float((feet[a.lead] - a.origin) @ a.direction)
            for t in np.append(np.arange(start, a.stop_at, step_m), a.stop_at):
                feet[a.lead] = a.origin + t * a.direction
                feet[other] = feet[a.lead] - SPAN_M * a.direction
                poses.append((feet["front"].copy(), feet["rear"].copy()))
        else:
            pivot_feet(feet, a)
            poses.append((feet["front"].copy(), feet["rear"].copy()))
    return poses


@pytest.mark.parametrize(("shape", "seed"), [("cross", 2), ("t", 4)])
def test_a_plan_from_the_map_drives_over_every_true_bar_with_the_arrays_on_the_steel(shape, seed):
    """Independent truth: the scene's physical bar rectangles and true centre lines (shapely),
    the plan's poses replayed from its actions. Short arms (cross seed 2, t seed 4) were left
    to a camera that never faced them."""
    spec = build_scene(shape, seed)
    to_map = _to_map(spec)
    rects, _ = layout(shape, seed)
    steel = shapely.union_all(
        [shapely.Polygon(to_map(np.asarray(r.polygon().exterior.coords))) for r in rects]
    )
    plan = plan_from_map(structure_cloud(spec, seed=seed), seed)["plan"]
    assert not plan.skipped
    bodies = []
    for f, r in _replayed_poses(plan):
        axis = (f - r) / np.linalg.norm(f - r)
        for foot in (f, r):  # the magnet array (0.18 x 0.09 m) and both wheels over steel
            assert steel.contains(_box(foot, axis, 0.09, 0.045))
            side = np.array([-axis[1], axis[0]])
            for wheel in (foot + 0.08 * side, foot - 0.08 * side):
                assert steel.contains(shapely.Point(*wheel))
        bodies.append(_box((f + r) / 2, axis, SPAN_M / 2 + 0.105, 0.095))
    driven = shapely.union_all(bodies)
    lines = [shapely.LineString([to_map(bar.p0), to_map(bar.p1)]) for bar in spec.truth.bars]
    under = [line.intersection(driven).length for line in lines]
    for bar, line, length in zip(spec.truth.bars, lines, under, strict=True):
        assert length >= 0.95 * line.length, bar.id  # no arm left out
    assert sum(under) >= 0.99 * sum(line.length for line in lines)
