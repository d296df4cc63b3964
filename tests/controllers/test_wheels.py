"""Path following in the physics: it follows, and its guard stops it before the steel ends."""

import numpy as np
import pytest

from ara_sim.runner import run_loop
from ara_sim.sim_backend import SimBackend, SimConfig
from controllers.wheels import Odometry, PathFollower
from planners.footprint import Footprint
from planners.free_space import FreeSpace
from scenes.catalog import build_scene

ROBOT = Footprint(wheel_dx_m=0.0, wheel_dy_m=0.08)  # models/ara.xml: wheels mid-foot


def flange_space(truth) -> FreeSpace:
    """The girder's top flange in the robot's start frame (front foot at the origin)."""
    top = truth.steel_surfaces[0]
    sx, sy = truth.spawn["pos"][:2]
    outline = np.array([[p[0] - sx, p[1] - sy] for p in top.outline])
    return FreeSpace(outline)


def ok_for(space: FreeSpace):
    def ok(x: float, y: float, yaw: float) -> bool:
        cx, cy = x - ROBOT.foot_offset_m * np.cos(yaw), y - ROBOT.foot_offset_m * np.sin(yaw)
        return bool(space.valid_pose(cx, cy, yaw))

    return ok


@pytest.mark.parametrize("seed", [0, 1])
def test_guard_stops_before_the_end_of_the_flange(seed):
    spec = build_scene("girder", seed)
    space = flange_space(spec.truth)
    backend = SimBackend(spec, SimConfig(seed=seed))
    backend.configure()
    backend.activate()
    path = np.array([[x, 0.0] for x in np.arange(0.0, 6.0, 0.05)])  # far past the end
    follower = PathFollower(path, ok_for(space), control_period_s=backend.control_period_s)
    run_loop(backend, follower, max_time_s=60.0)
    assert follower.blocked and not follower.done
    safety = backend.safety
    assert safety.falls == 0 and safety.violations["wheel_off_steel"] == 0
    # independent truth: where the footprint would first leave the flange
    length = spec.truth.params["length_m"]
    start_x = spec.truth.spawn["pos"][0]
    limit = length / 2 - start_x - ROBOT.foot_length_m / 2  # front foot centre at the edge
    front = backend.twin.foot_pose(0)[0][0] - start_x
    assert limit - 0.08 < front <= limit


def test_follows_a_path_up_a_wall_to_its_end():
    # Straight paths only: pressed on by 1 kN of magnets, the 0.71 m long robot cannot skid
    # its wheels sideways to turn (models/README.md).
    spec = build_scene("wall", 0)
    backend = SimBackend(spec, SimConfig())
    backend.configure()
    backend.activate()
    path = np.array([[x, 0.0] for x in np.linspace(0.0, 0.4, 30)])
    follower = PathFollower(path, lambda x, y, yaw: True, control_period_s=backend.control_period_s)
    start = backend.twin.foot_pose(0)[0]
    run_loop(backend, follower, max_time_s=30.0)
    assert follower.done and not follower.blocked
    climbed = backend.twin.foot_pose(0)[0][2] - start[2]  # robot x is world z on the wall
    assert climbed == pytest.approx(0.4, abs=0.03)
    assert backend.safety.falls == 0 and backend.safety.total_violations == 0


def test_odometry_integrates_a_turn_in_place():
    from controllers.hardware import FootState, MagnetMode, Observation

    def obs(angles):
        feet = tuple(
            FootState(
                MagnetMode.UNTOUCHED,
                0.001,
                0.0,
                (a[0], a[1]),
                (0.0, 0.0),
                (1, 0, 0, 0),
                (0, 0, 0),
                (0, 0, 0),
            )
            for a in (angles[:2], angles[2:])
        )
        return Observation(0.0, (0.0,) * 6, (0.0,) * 6, feet)

    odo = Odometry(track_m=0.16)
    odo.update(obs([0, 0, 0, 0]))
    turn = np.pi / 2 * 0.08 / 0.03  # wheel angle for a quarter turn about the centre
    pose = odo.update(obs([-turn, turn, -turn, turn]))
    assert pose[2] == pytest.approx(np.pi / 2) and np.hypot(*pose[:2]) < 1e-9
