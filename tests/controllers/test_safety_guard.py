"""The robot's safety guard on random commands: its joint-limit verdict and clipping against
numpy's, and a safe command passed through unchanged."""

import numpy as np

from controllers.hardware import Command, FootState, MagnetMode, Observation
from controllers.safety import GuardConfig, SafetyGuard

U = MagnetMode.UNTOUCHED


def _obs() -> Observation:
    foot = FootState(U, 0.001, 0.0, (0, 0), (0, 0), (1, 0, 0, 0), (0, 0, 0), (0, 0, 0))
    return Observation(0.0, (0.0,) * 6, (0.0,) * 6, (foot, foot))


def test_joint_limits_match_numpy_on_random_targets():
    cfg = GuardConfig()
    lo = np.array([r[0] for r in cfg.joint_range])
    hi = np.array([r[1] for r in cfg.joint_range])
    guard = SafetyGuard(cfg)
    obs = _obs()
    rng = np.random.default_rng(3)
    flagged = 0
    for i in range(3000):
        q = rng.uniform(lo - 0.05, hi + 0.05)
        if i % 4 == 0:  # exactly at a bound, or one ulp beyond it
            k = int(rng.integers(0, 6))
            bound = (lo if rng.random() < 0.5 else hi)[k]
            q[k] = np.nextafter(bound, rng.choice([-np.inf, np.inf])) if i % 8 else bound
        expected = bool(np.any(q < lo) or np.any(q > hi))
        before = guard.violations["joint_limits"]
        out = guard.filter(obs, Command(joint_target_rad=tuple(q)))
        assert (guard.violations["joint_limits"] > before) == expected
        assert out.joint_target_rad == tuple(float(v) for v in np.clip(q, lo, hi))
        flagged += expected
    assert 0 < flagged < 3000


def test_a_safe_command_passes_as_it_is_and_an_unsafe_one_does_not():
    guard = SafetyGuard()
    obs = _obs()
    safe = Command(wheel_speed_rad_s=(1.0, 1.0, 1.0, 1.0), joint_target_rad=(0.1,) * 6)
    assert guard.filter(obs, safe) is safe and guard.total == 0
    unsafe = Command(wheel_speed_rad_s=(1.0, 1.0, 1.0, 1.0), magnet_modes=(MagnetMode.TOUCHED, U))
    out = guard.filter(obs, unsafe)
    assert out.wheel_speed_rad_s == (0.0, 0.0, 0.0, 0.0) and out.magnet_modes == unsafe.magnet_modes
    assert guard.violations["wheels_outside_mobile"] == 1


def test_a_new_config_brings_its_own_limits():
    guard = SafetyGuard()
    obs = _obs()
    target = (2.0,) * 6  # inside the default ranges
    assert guard.filter(obs, Command(joint_target_rad=target)).joint_target_rad == target
    guard.config = GuardConfig(joint_range=((-1.0, 1.0),) * 6)
    assert guard.filter(obs, Command(joint_target_rad=target)).joint_target_rad == (1.0,) * 6
    assert guard.violations["joint_limits"] == 1


def test_a_range_given_as_lists_cannot_change_under_the_guard():
    ranges = [[-2.97, 2.97] for _ in range(6)]
    guard = SafetyGuard(GuardConfig(joint_range=ranges))
    ranges[0][1] = 1.0  # the caller's list, changed after the fact: the config is its own
    sent = guard.filter(_obs(), Command(joint_target_rad=(2.0, 0, 0, 0, 0, 0)))
    assert sent.joint_target_rad[0] == 2.0 and guard.violations["joint_limits"] == 0
    assert guard.config.joint_range[0] == (-2.97, 2.97)
