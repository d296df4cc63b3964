"""The descent line: every point's forward kinematics on the target's normal, joints continuous."""

import numpy as np
import pytest

from controllers.arm_ik import ArmIK, pose_error
from controllers.descent_line import LineConfig, descent_line
from controllers.kinematics import Foot, home_arm
from controllers.reach import IK_SEEDS

# jump-random seed 345999181, step 2: the front foot onto a plate tilted 13 deg with the rear
# foot (the base) beside its path; the touch-down pose in the rear foot's frame. Tracked from
# the transfer pose tick by tick, the IK stalled at a singular arm 2.8 cm above this face.
TILTED = np.array(
    [
        [0.97325, 0.0045, -0.2297, 0.37093],
        [-0.00699, 0.99993, -0.01, -0.19529],
        [0.22964, 0.01134, 0.97321, 0.00238],
        [0.0, 0.0, 0.0, 1.0],
    ]
)


@pytest.fixture(scope="module")
def ik():
    return ArmIK()


def _orthonormal(t: np.ndarray) -> np.ndarray:
    u, _, vt = np.linalg.svd(t[:3, :3])
    out = t.copy()
    out[:3, :3] = u @ vt
    return out


def _check_line(ik, base, target, line, top, bottom, cfg):
    heights = [p.height_m for p in line]
    assert heights == sorted(heights, reverse=True) and len(set(heights)) == len(heights)
    assert heights[0] <= top + 1e-9 and heights[-1] >= -bottom - 1e-9
    assert any(abs(h) < 1e-12 for h in heights)  # the touch-down pose itself
    n, o = target[:3, 2], target[:3, 3]
    for p in line:
        # forward kinematics of the point's joints: the foot on the normal at its height,
        # oriented as the target (the IK's own tolerances: 4 mm, 0.03 rad)
        pose = ik.kin.swing_in_base(p.q, base)
        goal = target.copy()
        goal[:3, 3] = o + p.height_m * n
        dp, dr = pose_error(pose, goal)
        assert dp < 0.004 and dr < 0.03, (p.height_m, dp, dr)
        assert ik.kin.within_limits(p.q)
    for a, b in zip(line[:-1], line[1:], strict=True):
        assert np.abs(b.q - a.q).max() <= cfg.max_joint_step_rad + 1e-12
        assert a.height_m - b.height_m <= cfg.step_m + 1e-9


@pytest.mark.parametrize("base", [Foot.FRONT, Foot.REAR])
def test_a_line_above_poses_of_random_joints_follows_the_normal(ik, base):
    rng = np.random.default_rng(5)
    cfg = LineConfig()
    for _ in range(4):
        q = home_arm() + IK_SEEDS[1] + rng.uniform(-0.4, 0.4, 6)
        target = ik.kin.swing_in_base(q, base)
        line = descent_line(ik, base, target, q, 0.07, 0.02, cfg)
        assert line, q
        _check_line(ik, base, target, line, 0.07, 0.02, cfg)


def test_the_tilted_landing_has_a_line_up_to_the_approach_height(ik):
    target = _orthonormal(TILTED)
    cfg = LineConfig()
    lines = []
    for seed in IK_SEEDS:
        land = ik.reach(home_arm() + seed, Foot.REAR, target)
        if land.reachable:
            line = descent_line(ik, Foot.REAR, target, land.q, 0.07, 0.02, cfg)
            _check_line(ik, Foot.REAR, target, line, 0.07, 0.02, cfg)
            lines.append(line)
    assert lines and max(line[0].height_m for line in lines) >= 0.05 - 1e-9


def test_joints_off_the_target_give_no_line(ik):
    target = ik.kin.swing_in_base(home_arm() + IK_SEEDS[1], Foot.FRONT)
    far = target.copy()
    far[:3, 3] += [2.0, 0.0, 0.0]  # beyond the arm's span: no joints land there
    assert descent_line(ik, Foot.FRONT, far, home_arm() + IK_SEEDS[1], 0.07, 0.02) == []
