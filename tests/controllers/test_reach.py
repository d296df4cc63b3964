"""The planner's reach test: answers for poses of known joints, beyond the span, repeated."""

import numpy as np
import pytest

from controllers.arm_ik import ArmIK
from controllers.kinematics import Foot, home_arm
from controllers.reach import IK_SEEDS, IKReach


@pytest.fixture(scope="module")
def ik() -> ArmIK:
    return ArmIK()


def _rigid(rng) -> np.ndarray:
    t = np.eye(4)
    rot = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    t[:3, :3] = rot if np.linalg.det(rot) > 0 else -rot
    t[:3, 3] = rng.uniform(-2.0, 2.0, 3)
    return t


def test_a_pose_of_known_joints_is_reachable_in_any_perception_frame(ik):
    """Swing poses by forward kinematics of joints between the mobile pose and the folded
    seed (the feet closer than the span, so their approach 5 cm up is within reach too): true,
    whatever frame both poses are given in."""
    rng = np.random.default_rng(0)
    reach = IKReach(ik)
    for k in range(8):
        swing, base = ("front", Foot.REAR) if k % 2 else ("rear", Foot.FRONT)
        q = home_arm() + IK_SEEDS[1] * rng.uniform(0.3, 1.0) + rng.uniform(-0.2, 0.2, 6)
        frame = _rigid(rng)
        assert reach(swing, frame, frame @ ik.kin.swing_in_base(q, base))


def test_poses_beyond_the_span_are_refused_without_the_ik(ik, monkeypatch):
    reach = IKReach(ik)
    calls = []
    monkeypatch.setattr(ik, "reach", lambda *a, **k: calls.append(a))
    rng = np.random.default_rng(1)
    for _ in range(10):
        target = np.eye(4)
        d = rng.normal(size=3)
        target[:3, 3] = d / np.linalg.norm(d) * 1.12  # 0.295 + 0.5 + 0.295 m apart at most
        assert not reach("front", np.eye(4), target)
    assert calls == []


def test_a_repeated_question_is_answered_without_the_ik_again(ik, monkeypatch):
    reach = IKReach(ik)
    pose = ik.kin.swing_in_base(home_arm() + 0.2, Foot.REAR)
    counted = []
    original = ik.reach

    def counting(*args, **kwargs):
        counted.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(ik, "reach", counting)
    first = reach("front", np.eye(4), pose)
    n = len(counted)
    moved = _rigid(np.random.default_rng(2))
    assert reach("front", moved, moved @ pose) == first  # the same relative pose
    assert len(counted) == n and n > 0
    assert reach("rear", np.eye(4), pose) is not None and len(counted) > n  # another base foot
