"""The inspection run's reaction to its safety guard, on hand-made observations.

Truth: the observations themselves (a foot whose gap sensor sees no steel is off the steel, so
the guard must hold the wheels) and the control period (how many ticks a second is).
"""

import numpy as np
import pytest

from controllers.hardware import Command, FootState, MagnetMode, Observation
from controllers.inspection import InspectionRun
from controllers.kinematics import home_arm
from controllers.safety import SafetyGuard
from planners.inspection import Drive, InspectionPlan

T, U = MagnetMode.TOUCHED, MagnetMode.UNTOUCHED
DT = 0.02


def _foot(gap_m: float) -> FootState:
    return FootState(
        magnet_mode=U,
        gap_m=gap_m,
        contact_force_n=0.0,
        wheel_angle_rad=(0.0, 0.0),  # the wheels never turn: the drive never gets anywhere
        wheel_speed_rad_s=(0.0, 0.0),
        imu_quat_wxyz=(1.0, 0.0, 0.0, 0.0),
        imu_gyro_rad_s=(0.0, 0.0, 0.0),
        imu_accel_m_s2=(0.0, 0.0, 9.81),
    )


def _obs(t: float, front_gap_m: float) -> Observation:
    return Observation(
        time_s=t,
        joint_pos_rad=tuple(home_arm()),
        joint_vel_rad_s=(0.0,) * 6,
        feet=(_foot(front_gap_m), _foot(0.001)),
    )


def _run() -> tuple[InspectionRun, SafetyGuard]:
    drive = Drive("front", np.zeros(2), np.array([1.0, 0.0]), 1.0)
    plan = InspectionPlan(legs=((np.zeros(2), np.array([1.0, 0.0])),), actions=(drive,), length_m=1)
    guard = SafetyGuard()
    return InspectionRun(plan, lambda f, r: True, DT, guard=guard, guard_stop_s=1.0), guard


def _tick(run: InspectionRun, guard: SafetyGuard, obs: Observation) -> Command:
    return guard.filter(obs, run.update(obs))


def test_a_guard_stop_that_persists_ends_the_run_in_a_safe_hold():
    run, guard = _run()
    ticks = 0
    while not run.done and ticks < 1000:
        cmd = _tick(run, guard, _obs(ticks * DT, float("inf")))  # the front foot sees no steel
        ticks += 1
    assert run.failed and not run.succeeded
    assert "off_steel" in run.reason
    # one second of refused commands (50 ticks of 20 ms), then the hold: the run noticed on
    # the tick after the 50th refusal
    assert guard.violations["off_steel"] == pytest.approx(1.0 / DT, abs=1)
    assert ticks == pytest.approx(1.0 / DT + 1, abs=1)
    hold = _tick(run, guard, _obs(ticks * DT, float("inf")))
    assert hold.wheel_speed_rad_s == (0.0, 0.0, 0.0, 0.0)
    assert hold.magnet_modes == (T, T)
    assert guard.violations["off_steel"] == pytest.approx(1.0 / DT, abs=1)  # nothing more
    assert cmd.wheel_speed_rad_s == (0.0, 0.0, 0.0, 0.0)


def test_a_short_guard_stop_does_not_end_the_run():
    run, guard = _run()
    t = 0.0
    for _ in range(int(0.5 / DT)):  # half a second off the steel, then back on it
        _tick(run, guard, _obs(t, float("inf")))
        t += DT
    for _ in range(int(2.0 / DT)):
        cmd = _tick(run, guard, _obs(t, 0.001))
        t += DT
    assert not run.failed
    assert any(abs(w) > 0 for w in cmd.wheel_speed_rad_s)  # driving on
    assert guard.violations["off_steel"] == int(0.5 / DT)
