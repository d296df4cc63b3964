"""Articulated steering and pivot steps in the physics loop, checked on the twin's ground truth.

Truth: the feet's poses in the MuJoCo world (not the controller's estimate), the safety monitor's
counts, and the guard in strict mode (any unsafe command raises).
"""

import math

import numpy as np
import pytest

from ara_sim.sim_backend import SimBackend, SimConfig
from controllers.kinematics import Foot
from controllers.pivot import PivotStep
from controllers.safety import Guarded, SafetyGuard
from controllers.steer import FootSpin, LineDrive, RobotPose
from scenes.catalog import build_scene
from scenes.flat_bars import FlatBarParams


def _backend(width=0.9, seed=0):
    spec = build_scene("cross", seed, flat=FlatBarParams(width_m=width, length_m=(2.4, 2.5)))
    backend = SimBackend(spec, SimConfig(seed=seed))
    backend.configure()
    backend.activate()
    spawn = spec.truth.spawn
    yaw, p0 = spawn["yaw"], np.asarray(spawn["pos"][:2], float)
    c, s = math.cos(yaw), math.sin(yaw)

    def truth(k):
        """Foot k's (x, y, yaw) in the map frame (the base frame at spawn)."""
        pos, rot = backend.twin.foot_pose(k)
        d = pos[:2] - p0
        heading = math.atan2(rot[1, 0], rot[0, 0]) - yaw
        return np.array(
            [c * d[0] + s * d[1], -s * d[0] + c * d[1], math.remainder(heading, 2 * math.pi)]
        )

    def to_map(xy):
        d = np.asarray(xy, float) - p0
        return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])

    return backend, truth, to_map


def _run(backend, controller, max_ticks=3000):
    guarded = Guarded(controller, SafetyGuard(strict=True))
    obs = backend.read()
    for _ in range(max_ticks):
        if controller.done:
            break
        backend.write(guarded.update(obs))
        obs = backend.read()
    assert controller.done, "controller did not finish"
    return obs


def _clean(backend):
    assert backend.safety.falls == 0
    assert backend.safety.total_violations == 0, dict(backend.safety.violations)
    assert backend.warnings() == 0


def test_line_drive_follows_a_line_and_stops_where_told():
    backend, truth, _ = _backend()
    pose = RobotPose()
    # the line is 4 cm to the left of the robot: it has to steer onto it
    drive = LineDrive(
        pose, Foot.FRONT, np.array([0.0, 0.04]), np.array([1.0, 0.0]), 0.6, lambda *p: True
    )
    _run(backend, drive)
    front, rear = truth(0), truth(1)
    assert abs(front[0] - 0.6) < 0.01
    assert abs(front[1] - 0.04) < 0.01 and abs(rear[1] - 0.04) < 0.02
    assert np.linalg.norm(pose.front[:2] - front[:2]) < 0.01  # odometry against truth
    _clean(backend)


def test_rear_leading_drive_backs_up_straight():
    backend, truth, _ = _backend()
    pose = RobotPose()
    drive = LineDrive(
        pose, Foot.REAR, np.array([-0.5, 0.0]), np.array([-1.0, 0.0]), 0.1, lambda *p: True
    )
    _run(backend, drive)
    assert abs(truth(1)[0] + 0.6) < 0.01 and abs(truth(1)[1]) < 0.005
    _clean(backend)


def test_foot_spin_turns_one_foot_in_place_under_the_still_arm():
    backend, truth, _ = _backend()
    pose = RobotPose()
    f0, r0 = truth(0), truth(1)
    # turn the front foot 60 deg counter-clockwise: joint1 goes to -60 deg
    _run(backend, FootSpin(pose, Foot.FRONT, goal_rad=-math.radians(60)))
    f1, r1 = truth(0), truth(1)
    assert abs(math.degrees(f1[2] - f0[2]) - 60.0) < 1.5
    assert np.linalg.norm(f1[:2] - f0[:2]) < 0.004 and np.linalg.norm(r1[:2] - r0[:2]) < 0.004
    assert abs(math.degrees(pose.front[2]) - 60.0) < 2.0  # the estimate started at yaw 0
    _clean(backend)


@pytest.mark.parametrize("base", [Foot.FRONT, Foot.REAR])
def test_pivot_step_lands_the_swinging_foot_where_the_geometry_says(base):
    backend, truth, to_map = _backend(width=0.6)
    spec = backend.spec
    pose = RobotPose()
    # drive the base foot onto the junction, then swing the other foot onto the crossing bar
    junction = to_map(np.zeros(2))
    ahead = 0.0 if base is Foot.FRONT else 0.5
    _run(
        backend,
        LineDrive(
            pose,
            Foot.FRONT,
            np.zeros(2),
            np.array([1.0, 0.0]),
            junction[0] + ahead,
            lambda *p: True,
        ),
    )
    dirs = []
    for bar in spec.truth.bars:
        d = to_map(np.asarray(bar.p1)) - to_map(np.asarray(bar.p0))
        dirs.append(d / np.linalg.norm(d))
    other = max(dirs, key=lambda d: abs(d[1]))  # the crossing bar: most across the robot's x
    k_base, k_swing = int(base), 1 - int(base)
    b0, s0 = truth(k_base), truth(k_swing)
    rel = s0[:2] - b0[:2]
    a = min((math.atan2(rel[0] * t[1] - rel[1] * t[0], rel @ t) for t in (other, -other)), key=abs)
    expected = b0[:2] + 0.5 * np.array(
        [math.cos(a) * rel[0] - math.sin(a) * rel[1], math.sin(a) * rel[0] + math.cos(a) * rel[1]]
    ) / np.linalg.norm(rel)
    step = PivotStep(pose, base, a)
    obs = _run(backend, step)
    assert not step.failed, step.events[-1]
    b1, s1 = truth(k_base), truth(k_swing)
    assert np.linalg.norm(b1[:2] - b0[:2]) < 0.005  # the base foot never moved
    assert np.linalg.norm(s1[:2] - expected) < 0.015
    # straight again along the new heading, in mobile mode, the estimate agreeing with truth
    assert abs(obs.joint_pos_rad[0]) < 0.02 and abs(obs.joint_pos_rad[5]) < 0.02
    assert all(f.magnet_mode.value == "untouched" for f in obs.feet)
    assert np.linalg.norm(pose.foot(Foot.FRONT)[:2] - truth(0)[:2]) < 0.01
    assert np.linalg.norm(pose.foot(Foot.REAR)[:2] - truth(1)[:2]) < 0.01
    _clean(backend)


def test_pivot_onto_bare_ground_comes_back_without_releasing_anything():
    backend, truth, _ = _backend(width=0.3)
    pose = RobotPose()
    r0 = truth(1)
    step = PivotStep(pose, Foot.FRONT, math.radians(90))  # the rear foot would land off the bar
    obs = _run(backend, step, max_ticks=5000)
    assert step.failed
    assert np.linalg.norm(truth(1)[:2] - r0[:2]) < 0.03  # back where it lifted off
    assert obs.feet[1].gap_m < 0.003  # on the steel again
    _clean(backend)
