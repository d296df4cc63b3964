"""`controllers.jump_look`: the region a plan assumes beyond view, and a plan moved by a drive.

Truths: rectangles on a wall worked out by hand (a foot's sole is 0.21 x 0.19 m, grown by the
1 cm landing margin), and the plan's poses against the surfaces before and after the move.
"""

import numpy as np
import pytest
from shapely.geometry import Polygon

from controllers.jump_look import LookConfig, _moved_plan, assumed_region
from perception.boundary import to_plane_2d
from planners.jump import JumpPlan, Step
from planners.surfaces import Surface, extended, foot_pose

X_WALL = 0.55


def wall_piece(z_top: float) -> Surface:
    n, o = np.array([-1.0, 0.0, 0.0]), np.array([X_WALL, 0.0, 0.1])
    corners = np.array(
        [[X_WALL, y, z] for y, z in ((-0.4, 0), (0.4, 0), (0.4, z_top), (-0.4, z_top))]
    )
    return Surface(n, o, Polygon(to_plane_2d(corners, o, n)), 1000)


def on_wall(z: float, y: float = 0.0) -> np.ndarray:
    return foot_pose(np.array([X_WALL, y, z]), np.array([0.0, 0.0, 1.0]), np.array([-1.0, 0, 0]))


def plan_on(target: Surface, zs) -> JumpPlan:
    steps = tuple(Step("front" if k % 2 == 0 else "rear", on_wall(z), 1) for k, z in enumerate(zs))
    floor = Surface(
        np.array([0.0, 0, 1]), np.zeros(3), Polygon([(-1, -1), (0.5, -1), (0.5, 1), (-1, 1)])
    )
    return JumpPlan("cross", 0.3, steps, target, floor)


def test_the_assumed_region_is_the_landing_above_the_part_seen():
    seen = wall_piece(0.2)
    up = np.array([0.0, 0.0, 1.0])
    plan = plan_on(extended(seen, up, 0.8), [0.3])
    cfg = LookConfig()
    region = assumed_region(plan, seen, cfg)
    # the sole with its margin spans z 0.3 -+ 0.115 and y -+ 0.105; seen steel (and the
    # clearance beyond it) ends at z 0.205
    half_w = 0.19 / 2 + cfg.footprint_margin_m
    top = 0.3 + 0.21 / 2 + cfg.footprint_margin_m
    expected = (top - (0.2 + cfg.seen_clearance_m)) * 2 * half_w
    assert region.area == pytest.approx(expected, rel=0.01)


def test_between_two_landings_the_steel_they_assume_counts_too():
    seen = wall_piece(0.2)
    plan = plan_on(extended(seen, np.array([0.0, 0, 1]), 0.8), [0.3, 0.7])
    cfg = LookConfig()
    one = assumed_region(plan_on(plan.target, [0.3]), seen, cfg).area
    both = assumed_region(plan, seen, cfg).area
    # two soles 0.4 m apart along the wall, the same width: the hull is one strip from the
    # lower's assumed part to the top of the upper
    half_w = 0.19 / 2 + cfg.footprint_margin_m
    assert both == pytest.approx(one + 0.4 * 2 * half_w, rel=0.01)


def test_a_plan_on_steel_seen_assumes_nothing():
    seen = wall_piece(0.9)
    assert assumed_region(plan_on(seen, [0.3, 0.7]), seen, LookConfig()).is_empty
    # extended, but every landing on the part seen
    ext = extended(wall_piece(0.9), np.array([0.0, 0, 1]), 0.8)
    assert assumed_region(plan_on(ext, [0.3, 0.7]), seen, LookConfig()).is_empty


def test_a_plan_moved_by_a_drive_keeps_its_poses_on_its_surfaces():
    seen = wall_piece(0.2)
    plan = plan_on(extended(seen, np.array([0.0, 0, 1]), 0.8), [0.3, 0.7])
    moved = _moved_plan(plan, 0.12)
    assert moved.drive_m == pytest.approx(0.18)
    for a, b in zip(plan.steps, moved.steps, strict=True):
        assert b.target[0, 3] == pytest.approx(a.target[0, 3] - 0.12)
        assert np.array_equal(b.target[:3, :3], a.target[:3, :3])
        assert moved.target.uv(b.target[:3, 3]) == pytest.approx(plan.target.uv(a.target[:3, 3]))
        assert moved.target.foot_fits(b.target) == plan.target.foot_fits(a.target)
    # the wall is 0.12 m nearer the moved robot, and the base has moved with it
    assert moved.target.project(np.zeros(3))[0] == pytest.approx(X_WALL - 0.12)

    def on_floor(x: float) -> np.ndarray:
        return foot_pose(np.array([x, 0.0, 0.0]), np.array([1.0, 0, 0]), np.array([0.0, 0, 1]))

    # the floor ends at x = 0.5: a sole and its 1 cm margin fit up to a centre at 0.385
    assert plan.base.foot_fits(on_floor(0.38)) and not plan.base.foot_fits(on_floor(0.39))
    assert moved.base.foot_fits(on_floor(0.26)) and not moved.base.foot_fits(on_floor(0.27))
    # a drive longer than the plan's leaves none
    assert _moved_plan(plan, 0.5).drive_m == 0.0
