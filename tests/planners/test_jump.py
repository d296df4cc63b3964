"""Jump planning on exactly known surfaces: the plan's poses against the geometry."""

import numpy as np
import pytest
from shapely.geometry import box

from controllers.arm_ik import ArmIK
from controllers.reach import IKReach
from perception.boundary import to_plane_2d
from planners.jump import Refusal, plan_jump
from planners.surfaces import Surface


def plate(normal, origin, corners3d) -> Surface:
    n = np.asarray(normal, float)
    o = np.asarray(origin, float)
    from shapely.geometry import Polygon

    return Surface(n, o, Polygon(to_plane_2d(np.asarray(corners3d, float), o, n)), 1000)


def floor(x_end: float) -> Surface:
    return plate(
        [0, 0, 1], [0, 0, 0], [[-1, -0.4, 0], [x_end, -0.4, 0], [x_end, 0.4, 0], [-1, 0.4, 0]]
    )


def wall(x: float, height: float = 0.9, half_width: float = 0.4) -> Surface:
    return plate(
        [-1, 0, 0],
        [x, 0, 0.3],
        [
            [x, -half_width, 0],
            [x, half_width, 0],
            [x, half_width, height],
            [x, -half_width, height],
        ],
    )


@pytest.fixture(scope="module")
def reach():
    return IKReach(ArmIK())


def test_wall_plan_lands_every_foot_on_the_wall(reach):
    target = wall(0.55)
    plan = plan_jump(floor(0.55), target, reach)
    assert not isinstance(plan, Refusal), plan
    assert plan.gait == "cross"
    for step in plan.steps:
        p, rot = step.target[:3, 3], step.target[:3, :3]
        assert p[0] == pytest.approx(0.55)  # on the wall's plane
        assert rot[:, 2] == pytest.approx([-1, 0, 0], abs=1e-9)  # sole against the wall
        assert target.foot_fits(step.target)
    last_front = [s for s in plan.steps if s.swing == "front"][-1].target
    last_rear = [s for s in plan.steps if s.swing == "rear"][-1].target
    assert np.linalg.norm(last_front[:3, 3] - last_rear[:3, 3]) == pytest.approx(0.5)  # mobile


def test_a_target_too_small_is_refused(reach):
    small = plate(
        [-1, 0, 0],
        [0.55, 0, 0.2],
        [[0.55, -0.07, 0.15], [0.55, 0.07, 0.15], [0.55, 0.07, 0.3], [0.55, -0.07, 0.3]],
    )
    result = plan_jump(floor(0.55), small, reach)
    assert isinstance(result, Refusal) and "small" in result.reason


def test_a_wall_out_of_reach_is_refused(reach):
    # the floor ends 0.6 m short of the wall: nowhere to stand close enough
    result = plan_jump(floor(0.2), wall(1.4), reach)
    assert isinstance(result, Refusal) and "reach" in result.reason


def test_foot_fits_is_exact_containment():
    s = plate([0, 0, 1], [0, 0, 0], [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    inside = np.eye(4)
    inside[:3, 3] = [0.5, 0.5, 0]
    assert s.foot_fits(inside)
    edge = inside.copy()
    edge[0, 3] = 1.0 - 0.105 - 0.005  # 5 mm from the edge: inside the steel, not the margin
    assert not s.foot_fits(edge, margin_m=0.01) and s.foot_fits(edge, margin_m=0.0)
    assert box(0, 0, 1, 1).equals(s.outline.envelope) or s.outline.area == pytest.approx(1.0)


PILLAR_M = 0.112 + 0.02 + 0.163  # sole to joint 1 / joint 6 (models/README.md)


def _pillar_top(pose: np.ndarray) -> np.ndarray:
    return pose[:3, 3] + PILLAR_M * pose[:3, 2]


def test_the_drive_stops_short_of_the_wall(reach):
    # the floor runs right up to the wall: the front foot's nose must stay 3 cm clear of it
    plan = plan_jump(floor(0.55), wall(0.55), reach)
    assert not isinstance(plan, Refusal), plan
    assert plan.drive_m + 0.105 <= 0.55 - 0.03 + 1e-9


def test_a_far_wall_is_reached_from_a_gathered_rear_foot(reach):
    # the floor ends 0.3 m before the wall, which starts 0.1 m up: from the mobile pose at the
    # floor's edge the rear foot's pillar is farther from any landing than the arm's 0.5 m
    # span, so the rear foot must first come up to (or beside) the front foot
    base = floor(0.2)
    target = plate(
        [-1, 0, 0],
        [0.5, 0, 0.5],
        [[0.5, -0.4, 0.1], [0.5, 0.4, 0.1], [0.5, 0.4, 1.0], [0.5, -0.4, 1.0]],
    )
    plan = plan_jump(base, target, reach)
    assert not isinstance(plan, Refusal), plan
    first, second = plan.steps[0], plan.steps[1]
    assert first.swing == "rear" and first.surface == 0  # the gather, on the floor
    assert base.foot_fits(first.target)
    mobile_rear = np.eye(4)
    mobile_rear[0, 3] = plan.drive_m - 0.5
    assert np.linalg.norm(_pillar_top(second.target) - _pillar_top(mobile_rear)) > 0.5
    assert np.linalg.norm(_pillar_top(second.target) - _pillar_top(first.target)) <= 0.5
    for step in plan.steps[1:]:
        assert target.foot_fits(step.target)
