"""Magnetic adhesion in the physics: what holds, what slides, what falls.

Truth here is the physics itself (body positions in the world), compared with what the magnet
law and the robot's weight must give: held within a millimetre, or gone.
"""

import dataclasses

import numpy as np
import pytest

from ara_sim.magnets import MagnetLaw
from ara_sim.twin import Twin
from controllers.hardware import MagnetMode
from scenes.fixtures import build_fixture
from scenes.truth import SceneTruth, SteelSurface
from scenes.world import SceneSpec, StaticPiece, frame_quat

TICK = 5  # physics steps per 20 ms control period


def run_for(twin: Twin, seconds: float) -> None:
    for _ in range(int(round(seconds / (TICK * twin.model.opt.timestep)))):
        twin.step(TICK)


def robot_displacement_mm(twin: Twin, start: tuple[np.ndarray, np.ndarray]) -> float:
    now = (twin.foot_pose(0)[0], twin.foot_pose(1)[0])
    return 1000.0 * max(np.linalg.norm(a - b) for a, b in zip(now, start, strict=True))


def feet(twin: Twin) -> tuple[np.ndarray, np.ndarray]:
    return twin.foot_pose(0)[0], twin.foot_pose(1)[0]


def test_law_is_monotone_and_calibrated():
    law = MagnetLaw()
    gaps = np.linspace(0, law.reach_m, 50)
    forces = [law.force(g) for g in gaps]
    assert all(a > b for a, b in zip(forces[:-1], forces[1:], strict=True))
    assert law.force(0.0) == pytest.approx(law.holding_force_n)
    assert law.force(0.001) == pytest.approx(0.35 * law.holding_force_n, rel=0.01)
    assert law.force(law.reach_m + 1e-6) == 0.0
    assert law.force(float("nan")) == 0.0


@pytest.mark.parametrize("fixture", ["wall", "ceiling"])
def test_untouched_holds_with_wheels_stopped(fixture):
    twin = Twin(build_fixture(fixture))
    run_for(twin, 1.0)
    start = feet(twin)
    run_for(twin, 10.0)
    assert robot_displacement_mm(twin, start) < 1.0
    # and the arrays really hover: about 1 mm, not touching
    assert all(0.3e-3 < g < 1.5e-3 for g in twin.magnets.gap_m)


def test_untouched_lets_it_drive_up_the_wall():
    twin = Twin(build_fixture("wall"))
    run_for(twin, 0.5)
    z0 = twin.foot_pose(0)[0][2]
    speed = 3.0  # rad/s, 9 cm/s with 3 cm wheels
    twin.set_wheel_speeds(np.full(4, speed))
    run_for(twin, 3.0)
    twin.set_wheel_speeds(np.zeros(4))
    run_for(twin, 0.5)
    climbed = twin.foot_pose(0)[0][2] - z0
    expected = speed * 0.03 * 3.0
    assert climbed == pytest.approx(expected, rel=0.1)


def test_all_released_on_a_wall_falls_within_one_second():
    twin = Twin(build_fixture("wall"))
    run_for(twin, 0.5)
    z0 = twin.foot_pose(0)[0][2]
    twin.set_magnet_modes((MagnetMode.RELEASED, MagnetMode.RELEASED))
    run_for(twin, 1.0)
    assert z0 - twin.foot_pose(0)[0][2] > 0.1  # it slid or dropped more than 10 cm


def stretch_from_wall(twin: Twin) -> None:
    """Rear array touched, front released, arm straight out from the wall (horizontal)."""
    twin.set_magnet_modes((MagnetMode.UNTOUCHED, MagnetMode.TOUCHED))
    run_for(twin, 1.0)
    twin.set_magnet_modes((MagnetMode.RELEASED, MagnetMode.TOUCHED))
    run_for(twin, 0.5)
    target = np.zeros(6)
    target[4] = np.pi / 2  # joint5 folds the span out along the rear pillar
    target[1] = np.pi / 2  # joint2 brings the front pillar in line with it
    twin.set_joint_targets(target)
    run_for(twin, 5.0)  # 0.5 rad/s: about 3.2 s to get there, then settle


def test_one_touched_array_holds_the_stretched_arm_with_safety_factor_two():
    # Safety factor 2 = the same load held with half the magnet force.
    law = dataclasses.replace(MagnetLaw(), holding_force_n=0.5 * MagnetLaw().holding_force_n)
    twin = Twin(build_fixture("wall"), magnet_law=law)
    stretch_from_wall(twin)
    rear, front = twin.foot_pose(1)[0], twin.foot_pose(0)[0]
    # the arm really is stretched horizontally out of the wall (wall face at x = 0, normal -x)
    assert front[0] < rear[0] - 0.8
    assert abs(front[2] - rear[2]) < 0.15
    start = feet(twin)
    run_for(twin, 3.0)
    assert robot_displacement_mm(twin, start) < 2.0
    assert twin.magnets.gap_m[1] < 2e-4  # the rear array is still on the steel


def test_stretched_arm_without_enough_force_does_not_hold():
    # The same pose with a tenth of the force must fail: the check above can tell.
    law = dataclasses.replace(MagnetLaw(), holding_force_n=0.1 * MagnetLaw().holding_force_n)
    twin = Twin(build_fixture("wall"), magnet_law=law)
    stretch_from_wall(twin)
    assert twin.foot_pose(1)[0][2] < 0.2  # the rear foot has come off and dropped


def non_steel_wall() -> SceneSpec:
    spec = build_fixture("wall")
    face = spec.truth.steel_surfaces[0]
    pieces = [dataclasses.replace(p, steel=False) for p in spec.pieces]
    truth = SceneTruth("wall-nonsteel", 0, {}, steel_surfaces=[], spawn=spec.truth.spawn)
    assert isinstance(face, SteelSurface) and isinstance(pieces[0], StaticPiece)
    return SceneSpec(pieces=pieces, truth=truth)


def test_nothing_sticks_to_non_steel():
    spec = non_steel_wall()
    twin = Twin(spec)
    start = np.asarray(spec.truth.spawn["pos"])  # where the front foot was placed
    twin.set_magnet_modes((MagnetMode.TOUCHED, MagnetMode.TOUCHED))
    run_for(twin, 1.0)
    assert twin.magnets.force_n == [0.0, 0.0]
    assert np.isinf(twin.magnets.gap_m).all()  # arrays never even see the plate
    assert start[2] - twin.foot_pose(0)[0][2] > 0.1  # it slid down: nothing held it


def test_frame_quat_is_a_rotation():
    q = np.asarray(frame_quat(np.array([0, 0, 1.0]), np.array([-1.0, 0, 0])))
    assert np.linalg.norm(q) == pytest.approx(1.0)


@pytest.mark.parametrize("seed", [1, 2])
def test_hovering_arrays_stay_clear_of_the_steel_across_a_junction(seed):
    """Driving over a bar junction (two steel boxes overlapping under the arrays), every foot
    stays level within a third of a degree and every array at least half a millimetre clear:
    truth from the physics (foot orientations, the range under the arrays)."""
    from ara_sim.sim_backend import SimBackend, SimConfig
    from controllers.kinematics import Foot
    from controllers.steer import LineDrive, RobotPose
    from scenes.catalog import build_scene

    spec = build_scene("cross", seed)
    backend = SimBackend(spec, SimConfig(seed=seed))
    backend.configure()
    backend.activate()
    twin = backend.twin
    spawn = spec.truth.spawn
    yaw, p0 = spawn["yaw"], np.asarray(spawn["pos"][:2], float)
    d = -p0 @ np.array([np.cos(yaw), np.sin(yaw)])  # the junction (world origin) straight ahead
    pose = RobotPose()
    drive = LineDrive(pose, Foot.FRONT, np.zeros(2), np.array([1.0, 0.0]), d + 0.5, lambda *p: True)
    obs = backend.read()
    worst_tilt, min_gap = 0.0, np.inf
    while not drive.done:
        backend.write(drive.update(obs))
        obs = backend.read()
        for k in (0, 1):
            z_axis = twin.foot_pose(k)[1][:, 2]
            worst_tilt = max(worst_tilt, float(np.degrees(np.arccos(min(1.0, z_axis[2])))))
            min_gap = min(min_gap, twin.measured_gap(k))
    assert worst_tilt < 0.33
    assert min_gap > 0.0005
    assert backend.safety.falls == 0 and backend.safety.total_violations == 0
