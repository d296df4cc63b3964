"""The controllers' kinematic copy and mink IK against the full MuJoCo model."""

import mujoco
import numpy as np
import pytest

from controllers.arm_ik import ArmIK, pose_error
from controllers.kinematics import JOINTS, ArmKinematics, Foot, home_arm, invert
from scenes.world import MODEL_PATH


@pytest.fixture(scope="module")
def ik() -> ArmIK:
    return ArmIK()


def full_model_front_to_rear(q: np.ndarray) -> np.ndarray:
    """T_front,rear from the complete robot model (free joint, wheels and lifts included)."""
    model = mujoco.MjModel.from_xml_path(str(MODEL_PATH))
    data = mujoco.MjData(model)
    for name, value in zip(JOINTS, q, strict=True):
        data.qpos[model.jnt_qposadr[model.joint(name).id]] = value
    mujoco.mj_kinematics(model, data)
    t = {}
    for body in ("front_foot", "rear_foot"):
        b = model.body(body).id
        m = np.eye(4)
        m[:3, :3] = data.xmat[b].reshape(3, 3)
        m[:3, 3] = data.xpos[b]
        t[body] = m
    return invert(t["front_foot"]) @ t["rear_foot"]


def test_kinematic_copy_matches_the_full_model():
    kin = ArmKinematics()
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(kin.range[:, 0], kin.range[:, 1])
        dp, dr = pose_error(kin.front_to_rear(q), full_model_front_to_rear(q))
        assert dp < 1e-9 and dr < 1e-7
    assert np.allclose(kin.front_to_rear(home_arm())[:3, 3], [-0.5, 0.0, 0.0])


@pytest.mark.parametrize("base", [Foot.FRONT, Foot.REAR])
def test_reach_recovers_poses_of_random_configurations(ik, base):
    rng = np.random.default_rng(1 + int(base))
    found = 0
    trials = 25
    for _ in range(trials):
        q_true = home_arm() + rng.uniform(-0.6, 0.6, 6)
        target = ik.kin.swing_in_base(q_true, base)
        result = ik.reach(home_arm(), base, target)
        if result.reachable:
            found += 1
            # the claim is checked independently, on the full model
            t = full_model_front_to_rear(result.q)
            achieved = t if base is Foot.FRONT else invert(t)
            dp, dr = pose_error(achieved, target)
            assert dp < 0.004 and dr < 0.03
    assert found >= 0.8 * trials


def test_far_targets_are_unreachable(ik):
    target = np.eye(4)
    target[:3, 3] = [1.3, 0.0, 0.0]  # beyond the 0.83 m arm plus both pillars
    assert not ik.reach(home_arm(), Foot.REAR, target).reachable


def test_one_tick_respects_the_joint_speed_limit(ik):
    target = ik.kin.swing_in_base(
        home_arm() + np.array([0.8, -0.5, 0.6, -0.6, 0.5, -0.8]), Foot.REAR
    )
    dt = 0.02
    q = home_arm()
    for _ in range(20):
        q_next = ik.step(q, Foot.REAR, target, dt)
        assert np.all(np.abs(q_next - q) <= ik.config.max_speed_rad_s * dt + 1e-6)
        assert ik.kin.within_limits(q_next)
        q = q_next


def test_an_infeasible_qp_holds_the_arm_still(monkeypatch):
    import mink

    ik = ArmIK()
    q = home_arm() + 0.1
    target = ik.kin.swing_in_base(home_arm(), Foot.REAR)

    def no_solution(*args, **kwargs):
        raise mink.NoSolutionFound("daqp")

    monkeypatch.setattr(mink, "solve_ik", no_solution)
    out = ik.step(q, Foot.REAR, target, 0.02)
    assert np.array_equal(out, q) and ik.failures == 1
