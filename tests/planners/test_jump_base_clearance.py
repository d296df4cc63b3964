"""Cross-gait landings whose approach keeps the foot's housing out of the base slab.

A wall standing in a gap beyond the end of the floor, its bottom below the floor's level: a
foot landed low on it, approached along the wall's normal, sweeps its housing through the
floor's edge (jump-random seeds 473132618, 1431176195, 1600492236, 765910231: every carry to
such a landing was refused by the executor's path check, and the Cartesian one could not reach
the transfer pose). Checked on the exact planes with the housing's corners computed here.
"""

import numpy as np
import pytest

from controllers.arm_ik import ArmIK
from controllers.reach import IKReach
from planners.jump import JumpConfig, Refusal, plan_jump
from tests.planners.test_jump import plate

FLOOR_END_M, WALL_X_M, WALL_BOTTOM_M = 0.40, 0.6, -0.15
HOUSING_M = (0.21, 0.19, 0.112)  # the foot's housing: length, width, height above the sole


def _floor():
    e = FLOOR_END_M
    return plate(
        [0, 0, 1], [0, 0, 0], [[-0.7, -0.33, 0], [e, -0.33, 0], [e, 0.33, 0], [-0.7, 0.33, 0]]
    )


def _wall():
    x, z0 = WALL_X_M, WALL_BOTTOM_M
    return plate(
        [-1, 0, 0], [x, 0, 0.5], [[x, -0.4, z0], [x, 0.4, z0], [x, 0.4, 1.0], [x, -0.4, 1.0]]
    )


def _corners(pose: np.ndarray) -> np.ndarray:
    length, width, height = HOUSING_M
    c = [
        [sx * length / 2, sy * width / 2, h, 1.0]
        for sx in (-1, 1)
        for sy in (-1, 1)
        for h in (0.0, height)
    ]
    return (pose @ np.array(c).T).T[:, :3]


def _lowest_over_floor(pose: np.ndarray, approach_m: float, grow_m: float) -> float:
    """The lowest height above the floor plane of the housing's corners, along the approach
    (the pose moved out along its normal, 0 to `approach_m`), where over the floor's outline
    grown by `grow_m` (a rectangle grown: the corners' rounding only widens it here); +inf if
    no corner is over it."""
    low = np.inf
    for h in np.linspace(0.0, approach_m, 15):
        pts = _corners(pose) + h * pose[:3, 2]
        over = (pts[:, 0] <= FLOOR_END_M + grow_m) & (np.abs(pts[:, 1]) <= 0.33 + grow_m)
        if over.any():
            low = min(low, float(pts[over, 2].min()))
    return low


@pytest.fixture(scope="module")
def reach():
    return IKReach(ArmIK())


def test_landings_on_a_wall_below_the_floor_keep_the_approach_above_the_floor(reach):
    cfg = JumpConfig()
    unchecked = plan_jump(_floor(), _wall(), reach, JumpConfig(base_clear_m=-10.0))
    plan = plan_jump(_floor(), _wall(), reach, cfg)
    assert not isinstance(unchecked, Refusal) and not isinstance(plan, Refusal)
    on_wall = [s for s in plan.steps if s.surface == 1]
    assert plan.gait == "cross" and len(on_wall) >= 2

    def worst(p):
        return min(
            _lowest_over_floor(s.target, cfg.approach_clear_m, cfg.base_grow_m)
            for s in p.steps
            if s.surface == 1
        )

    # without the check the rear lands low enough that its approach dips into the floor
    assert worst(unchecked) < 0.0
    assert worst(plan) >= cfg.base_clear_m - 1e-9
    for s in on_wall:  # still on the wall, sole against it
        assert s.target[0, 3] == pytest.approx(WALL_X_M)
        assert s.target[:3, 2] == pytest.approx([-1, 0, 0], abs=1e-9)


def test_a_wall_rising_from_the_floor_is_planned_as_before(reach):
    # the floor reaches the wall: every landing's housing is above the floor anyway, so the
    # check changes nothing
    floor = plate(
        [0, 0, 1], [0, 0, 0], [[-1, -0.4, 0], [0.55, -0.4, 0], [0.55, 0.4, 0], [-1, 0.4, 0]]
    )
    wall = plate(
        [-1, 0, 0],
        [0.55, 0, 0.3],
        [[0.55, -0.4, 0], [0.55, 0.4, 0], [0.55, 0.4, 0.9], [0.55, -0.4, 0.9]],
    )
    plan = plan_jump(floor, wall, reach)
    unchecked = plan_jump(floor, wall, reach, JumpConfig(base_clear_m=-10.0))
    assert not isinstance(plan, Refusal)
    assert [s.swing for s in plan.steps] == [s.swing for s in unchecked.steps]
    for a, b in zip(plan.steps, unchecked.steps, strict=True):
        assert a.target == pytest.approx(b.target, abs=1e-12)
