"""The controllers' kinematic copy and mink IK against the full MuJoCo model."""

import mujoco
import numpy as np
import pytest

from controllers.arm_ik import ArmIK, IKConfig, box_qp, pose_error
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


def test_pose_error_is_the_distance_and_the_rotation_angle():
    """Against poses built with a known offset and a known rotation (Rodrigues' formula)."""
    rng = np.random.default_rng(11)
    for _ in range(50):
        a = np.eye(4)
        a[:3, :3] = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        a[:3, :3] *= np.sign(np.linalg.det(a[:3, :3]))  # a rotation, not a reflection
        a[:3, 3] = rng.normal(size=3)
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = rng.uniform(0.0, np.pi)
        k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        turn = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
        offset = rng.normal(size=3)
        b = np.eye(4)
        b[:3, :3] = a[:3, :3] @ turn
        b[:3, 3] = a[:3, 3] + offset
        dp, dr = pose_error(a, b)
        assert abs(dp - np.sqrt(np.sum(offset**2))) < 1e-12
        assert abs(dr - angle) < 1e-6


def brute_force_box_qp(H, c, lower, upper):
    """The box QP's minimum by enumeration: every coordinate at its lower bound, its upper
    bound or free (stationary in the free ones), the best feasible candidate."""
    import itertools

    n = len(c)
    best, best_x = np.inf, None
    for sides in itertools.product((-1, 0, 1), repeat=n):
        x = np.where(np.array(sides) < 0, lower, upper).astype(float)
        free = np.array(sides) == 0
        if free.any():
            held = ~free
            rhs = -c[free] - H[np.ix_(free, held)] @ x[held]
            x[free] = np.linalg.solve(H[np.ix_(free, free)], rhs)
        if np.all(x >= lower - 1e-12) and np.all(x <= upper + 1e-12):
            value = 0.5 * x @ H @ x + c @ x
            if value < best:
                best, best_x = value, x
    return best_x


def test_box_qp_finds_the_enumerated_minimum():
    rng = np.random.default_rng(3)
    for _ in range(200):
        n = 4
        a = rng.normal(size=(n, n))
        H = a @ a.T + 1e-3 * np.eye(n)
        c = rng.normal(size=n) * 3
        lower = -rng.uniform(0.0, 1.0, n)
        upper = rng.uniform(0.0, 1.0, n)
        x = box_qp(H, c, lower, upper)
        ref = brute_force_box_qp(H, c, lower, upper)
        assert np.all(x >= lower) and np.all(x <= upper)
        assert 0.5 * x @ H @ x + c @ x <= 0.5 * ref @ H @ ref + c @ ref + 1e-10
        assert np.allclose(x, ref, atol=1e-7)


def test_box_qp_on_six_variables_as_reach_poses_them():
    """Six variables, ill-conditioned H (a Jacobian's normal matrix plus small damping), bounds
    tight enough that most problems hold several of them: the enumerated minimum each time."""
    rng = np.random.default_rng(7)
    held = 0
    for _ in range(150):
        j = rng.normal(size=(6, 6)) @ np.diag(10.0 ** rng.uniform(-3, 0, 6))
        H = j.T @ j + 1e-6 * np.eye(6)
        c = rng.normal(size=6)
        lower = -rng.uniform(0.0, 0.5, 6)
        upper = rng.uniform(0.0, 0.5, 6)
        if rng.random() < 0.2:
            lower[rng.integers(6)] = 0.0  # a joint on its margin: no room on one side
        x = box_qp(H, c, lower, upper)
        ref = brute_force_box_qp(H, c, lower, upper)
        assert np.all(x >= lower) and np.all(x <= upper)
        assert 0.5 * x @ H @ x + c @ x <= 0.5 * ref @ H @ ref + c @ ref + 1e-9
        held += int(np.sum((x == lower) | (x == upper)))
    assert held > 150  # the bounds were in play, not just the unconstrained minimum


def test_box_qp_clips_as_numpy_does():
    """The coordinate clip of box_qp against np.clip with array bounds, signed zeros and ties
    included (the result must be the one the numpy formulation gave, bit for bit)."""
    from controllers.arm_ik import _clip

    values = [-1.0, -0.0, 0.0, 0.5, 1.0, np.nan]
    for v in values:
        for lo in values[:-1]:
            for hi in values[:-1]:
                if lo > hi:
                    continue
                want = np.clip(np.full(6, v), np.full(6, lo), np.full(6, hi))[3]
                got = _clip(v, lo, hi)
                assert (np.isnan(want) and np.isnan(got)) or (
                    got == want and np.signbit(got) == np.signbit(want)
                )


@pytest.mark.parametrize("base", [Foot.FRONT, Foot.REAR])
def test_an_offline_iteration_is_minks_qp_solved_by_daqp(base):
    """Without the step bound, one reach() iteration is the step mink's solve_ik takes with the
    joint ranges as its only limit (the same tasks, daqp as the solver)."""
    import mink

    ik = ArmIK(config=IKConfig(reach_step_rad=10.0))
    rng = np.random.default_rng(4 + int(base))
    lo, hi = ik.kin.range[:, 0] + 0.03, ik.kin.range[:, 1] - 0.03
    for n in range(40):
        q = rng.uniform(lo, hi)
        if n % 4 == 0:  # a joint on the margin: its bound is active
            j = rng.integers(6)
            q[j] = ik.kin.range[j, 1] - ik.config.limit_margin_rad
        target = ik.kin.swing_in_base(rng.uniform(lo, hi), base)
        if n % 3 == 0:
            target[:3, 3] *= 1.8  # out of reach: stretched, at the limits
        configuration = mink.Configuration(ik.kin.model)
        configuration.update(q)
        task = ik.tasks[base]
        task.set_target(mink.SE3.from_matrix(target))
        limit = mink.ConfigurationLimit(ik.kin.model, min_distance_from_limits=0.02)
        v = mink.solve_ik(configuration, [task, ik.posture], 0.1, "daqp", limits=[limit])
        ik.configuration.update(q)
        assert np.allclose(ik._offline_step(q, task), v * 0.1, atol=1e-8)


def mink_to_convergence(ik: ArmIK, q0, base, target, iterations=120):
    """The reach test as it was: mink's QP step (joint ranges only, daqp) repeated from q0
    until within a quarter of the tolerances; reachable if the last iterate is within them."""
    q = np.asarray(q0, float)
    for _ in range(iterations):
        q = ik.step(q, base, target, 0.1, limits=ik._offline_limits)
        dp, dr = pose_error(ik.kin.swing_in_base(q, base), target)
        if dp < 0.001 and dr < 0.0075:
            break
    dp, dr = pose_error(ik.kin.swing_in_base(q, base), target)
    return dp < 0.004 and dr < 0.03 and ik.kin.within_limits(q)


@pytest.mark.parametrize("base", [Foot.FRONT, Foot.REAR])
def test_reach_finds_poses_of_joints_anywhere_in_the_limits_as_often_as_mink(ik, base):
    """Poses by forward kinematics of joint vectors drawn over the whole ranges (so each has a
    solution), solved from the mobile pose: every claim holds on the full model, and at least
    as many are found as by mink's QP run to convergence."""
    rng = np.random.default_rng(10 + int(base))
    lo, hi = ik.kin.range[:, 0] + 0.05, ik.kin.range[:, 1] - 0.05
    found = found_mink = 0
    trials = 40
    for _ in range(trials):
        target = ik.kin.swing_in_base(rng.uniform(lo, hi), base)
        result = ik.reach(home_arm(), base, target)
        found_mink += mink_to_convergence(ik, home_arm(), base, target)
        if result.reachable:
            found += 1
            t = full_model_front_to_rear(result.q)
            dp, dr = pose_error(t if base is Foot.FRONT else invert(t), target)
            assert dp < 0.004 and dr < 0.03
            assert ik.kin.within_limits(result.q)
    # measured: 20 and 21 of 40 (mink to convergence: 17 and 18); one seed, from the mobile
    # pose, does not reach every branch of a joint vector drawn over the whole ranges
    assert found >= found_mink
    assert found >= 0.45 * trials


@pytest.mark.parametrize("base", [Foot.FRONT, Foot.REAR])
def test_poses_beyond_the_span_are_refused(ik, base):
    """Farther apart than both pillars and the arm's span (0.295 + 0.5 + 0.295 m between
    the foot frames), in any direction and orientation."""
    rng = np.random.default_rng(20 + int(base))
    for _ in range(20):
        d = rng.normal(size=3)
        target = np.eye(4)
        target[:3, :3] = np.linalg.qr(rng.normal(size=(3, 3)))[0] * [1, 1, 1]
        if np.linalg.det(target[:3, :3]) < 0:
            target[:3, 0] *= -1
        target[:3, 3] = d / np.linalg.norm(d) * rng.uniform(1.12, 1.6)
        result = ik.reach(home_arm(), base, target)
        assert not result.reachable
        assert result.position_error_m > 0.02


def test_reach_is_deterministic(ik):
    target = ik.kin.swing_in_base(
        home_arm() + np.array([0.9, -0.7, 0.5, -1.1, 0.6, 0.4]), Foot.REAR
    )
    a = ik.reach(home_arm(), Foot.REAR, target)
    b = ArmIK().reach(home_arm(), Foot.REAR, target)
    assert a.reachable == b.reachable and np.array_equal(a.q, b.q)
