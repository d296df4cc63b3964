"""RRT through OMPL: route members of twin scenes, every returned pose checked by shapely."""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import LineString, Point, Polygon, box

from planners.errors import MotionPlanError
from planners.footprint import Footprint
from planners.free_space import FreeSpace
from planners.rrt import RRTParams, member_poses, plan_member, plan_path
from scenes.flat_bars import SHAPES, layout
from tests.planners.clouds import exact_pose_valid


def outline_of(shape: str, seed: int) -> Polygon:
    _, truth = layout(shape, seed)
    return truth, Polygon(np.asarray(truth.steel_surfaces[0].outline)[:, :2])


@pytest.mark.slow
@pytest.mark.parametrize("shape", SHAPES)
def test_route_members_get_valid_paths(shape):
    fp = Footprint()
    found, total = 0, 0
    for seed in range(12):
        truth, outline = outline_of(shape, seed)
        fs = FreeSpace(outline, footprint=fp)
        for bar in truth.bars:
            total += 1
            # a roomy time limit: this checks that paths exist and are valid, not speed (the
            # bench measures that), and a loaded CI machine must not turn it into a coin toss
            path = plan_member(fs, bar.p0, bar.p1, params=RRTParams(time_limit_s=5.0))
            if path is None:
                continue
            found += 1
            assert all(exact_pose_valid(outline, fp, q) for q in path.poses)
            # the path runs along the member: it stays within half a width of its centre line
            centre = LineString([bar.p0, bar.p1])
            assert max(centre.distance(Point(q[:2])) for q in path.poses) <= bar.width / 2
    assert found / total >= 0.99


@pytest.mark.parametrize("planner", ["rrtconnect", "rrt"])
def test_plans_around_a_hole(planner):
    plate = box(0, 0, 3, 1.2).difference(box(1.3, 0.3, 1.7, 0.9))
    fs = FreeSpace(plate)
    straight = np.column_stack([np.linspace(0.5, 2.5, 50), np.full(50, 0.6), np.zeros(50)])
    assert not fs.valid_poses(straight).all()
    params = RRTParams(planner=planner, time_limit_s=5.0)
    path = plan_path(fs, (0.5, 0.6, 0.0), (2.5, 0.6, 0.0), params)
    assert path is not None and path.planner == planner
    assert np.allclose(path.poses[0], [0.5, 0.6, 0.0]) and np.allclose(
        path.poses[-1], [2.5, 0.6, 0.0]
    )
    fp = Footprint()
    assert all(exact_pose_valid(plate, fp, q) for q in path.poses)
    steps = np.linalg.norm(np.diff(path.poses[:, :2], axis=0), axis=1)
    assert steps.max() <= 0.05


def test_member_poses_keep_the_footprint_on_the_bar():
    bar = box(0, -0.15, 1.0, 0.15)
    start, goal = member_poses(FreeSpace(bar), (0.0, 0.0), (1.0, 0.0))
    assert start[0] == pytest.approx(0.355, abs=0.011) and goal[0] == pytest.approx(
        0.645, abs=0.011
    )
    short = box(0, -0.15, 0.72, 0.15)
    start, goal = member_poses(FreeSpace(short), (0.0, 0.0), (0.72, 0.0))
    assert plan_member(FreeSpace(short), (0.0, 0.0), (0.72, 0.0)) is not None
    assert member_poses(FreeSpace(box(0, -0.15, 0.5, 0.15)), (0, 0), (0.5, 0)) is None


def test_bad_requests():
    fs = FreeSpace(box(0, -0.15, 2.0, 0.15))
    assert plan_path(fs, (5.0, 5.0, 0.0), (1.0, 0.0, 0.0)) is None
    with pytest.raises(MotionPlanError):
        plan_path(fs, (np.nan, 0.0, 0.0), (1.0, 0.0, 0.0))
    with pytest.raises(MotionPlanError):
        plan_path(fs, (1.0, 0.0), (1.0, 0.0, 0.0))
    with pytest.raises(MotionPlanError):
        plan_path(fs, (0.5, 0.0, 0.0), (1.5, 0.0, 0.0), RRTParams(planner="prm"))
    with pytest.raises(MotionPlanError):
        member_poses(fs, (1.0, 0.0), (1.0, 0.0))


def test_path_length_is_the_xy_trace():
    fs = FreeSpace(box(0, -0.15, 2.0, 0.15))
    path = plan_member(fs, (0.0, 0.0), (2.0, 0.0))
    assert path is not None, "a straight 2 m bar must have a path"
    assert path.length_m == pytest.approx(2.0 - 2 * 0.355, abs=0.03)
    assert np.abs(path.poses[:, 1]).max() <= 0.15 - 0.095 + 1e-9
