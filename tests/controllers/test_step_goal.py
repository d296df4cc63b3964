"""A step's target fixed from where the other foot landed: checked by the arm's forward
kinematics and joint ranges, on exactly known plates."""

import numpy as np
import pytest

from controllers.arm_ik import ArmIK, pose_error
from controllers.inchworm import InchwormJump
from controllers.kinematics import Foot, home_arm, invert
from controllers.reach import IK_SEEDS
from tests.controllers.test_inchworm import _level_pose, _walk_plan


@pytest.fixture(scope="module")
def ik():
    return ArmIK()


def _solution(ik: ArmIK, base: Foot, target: np.ndarray):
    """Joints, within the joint ranges, whose forward kinematics put the swing foot on `target`
    (the swing foot's pose in the base foot's frame) within the reach tolerances; None if the
    IK finds none from any seed."""
    for seed in IK_SEEDS:
        q = ik.reach(home_arm() + seed, base, target).q
        dp, dr = pose_error(ik.kin.swing_in_base(q, base), target)
        if dp < 0.004 and dr < 0.03 and ik.kin.within_limits(q):
            return q
    return None


def test_a_beside_target_the_arm_cannot_fold_to_is_shifted_until_it_can(ik):
    # the rear lands beside the front, 0.205 m across as planned; the front stands 1.4 cm
    # toward it (jump-random seed 124039139) and the full side gap would overhang the plate
    # (0.316 m across): 0.191 m across is out of the IK's reach, both yaw joints within a
    # milliradian of their stops
    plan = _walk_plan([("rear", _level_pose(0.511, 0.205), 0)], base_half_width=0.316)
    jump = InchwormJump(plan, 0.02, ik)
    jump.pose[Foot.FRONT] = _level_pose(0.5, 0.014)
    target = plan.steps[0].target
    in_front = invert(jump.pose[Foot.FRONT])
    assert _solution(ik, Foot.FRONT, in_front @ target) is None
    stuck = ik.reach(home_arm() + IK_SEEDS[0], Foot.FRONT, in_front @ target).q
    yaw_stop = ik.kin.range[2:4, 1] - ik.config.limit_margin_rad
    assert np.abs(stuck[2:4]) == pytest.approx(yaw_stop, abs=1e-3)
    goal = jump.goal
    move = goal[:3, 3] - target[:3, 3]
    assert 0.0 < np.linalg.norm(move) <= jump.cfg.shift_m + 1e-9
    assert move[2] == pytest.approx(0.0, abs=1e-12)  # across the plate's face
    assert goal[:3, :3] == pytest.approx(target[:3, :3], abs=1e-12)
    front = jump.pose[Foot.FRONT][:3, 3]
    assert np.linalg.norm(goal[:3, 3] - front) >= np.linalg.norm(target[:3, 3] - front)
    assert plan.base.foot_fits(goal, jump.cfg.goal_margin_m)
    assert _solution(ik, Foot.FRONT, in_front @ goal) is not None


def test_a_target_far_out_of_reach_stands(ik):
    # 0.8 m ahead of the rear: neither 1.5 cm of pull nor 2 cm of shift brings it in
    plan = _walk_plan([("front", _level_pose(1.3, 0.0, 0.07), 1)])
    jump = InchwormJump(plan, 0.02, ik)
    jump.pose[Foot.REAR] = _level_pose(0.5, 0.0)
    assert jump.goal == pytest.approx(plan.steps[0].target, abs=1e-12)
