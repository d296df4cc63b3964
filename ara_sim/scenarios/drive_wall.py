"""`drive-wall`: mobile mode on a vertical steel wall: drive 0.5 m straight up, stop, hold 10 s.

Success: the robot drove 0.5 m +- 2 cm (ground truth), crept less than 1 mm during the hold,
never fell, broke no safety invariant, and MuJoCo raised no warning.
"""

from __future__ import annotations

import numpy as np

from ara_sim.backends import make_backend
from ara_sim.runner import run_loop
from ara_sim.scenarios import RunOptions, no_mission, register, session
from ara_sim.sim_backend import SimConfig
from controllers.drive import DriveConfig, DriveStraight
from scenes.fixtures import build_fixture

DISTANCE_M = 0.5
HOLD_S = 10.0


@register(
    "drive-wall", "mobile mode up a vertical steel wall: drive 0.5 m, stop, hold 10 s", faults=()
)
def run(options: RunOptions) -> dict:
    spec = build_fixture("wall", options.seed)
    # the drive needs no camera; a recording shows its view twice a second
    config = SimConfig(seed=options.seed, camera=options.record is not None, camera_rate_hz=2.0)
    backend = make_backend(options.backend, spec, config)
    twin = backend.twin
    controller = DriveStraight(DriveConfig(distance_m=DISTANCE_M, hold_s=HOLD_S))
    up = np.array([0.0, 0.0, 1.0])
    with session(backend, options, "drive-wall") as recorder:
        start = twin.foot_pose(0)[0]
        drive = run_loop(backend, _UntilHold(controller), max_time_s=30.0, recorder=recorder)
        hold_start = twin.foot_pose(0)[0]
        hold = run_loop(backend, controller, max_time_s=HOLD_S + 1.0, recorder=recorder)
        end = twin.foot_pose(0)[0]
    distance = float((hold_start - start) @ up)
    creep_mm = float(np.linalg.norm(end - hold_start) * 1000.0)
    safety = backend.safety
    warnings = backend.warnings()
    success = (
        abs(distance - DISTANCE_M) <= 0.02
        and creep_mm < 1.0
        and safety.falls == 0
        and safety.total_violations == 0
        and warnings == 0
        and not drive.timed_out
        and not hold.timed_out
    )
    return {
        "scenario": "drive-wall",
        "seed": options.seed,
        "success": bool(success),
        "falls": safety.falls,
        "safety_violations": safety.total_violations,
        "violations": dict(safety.violations),
        "distance_m": distance,
        "odometry_m": controller.driven_m,
        "creep_mm": creep_mm,
        "mujoco_warnings": warnings,
        **no_mission(),
        "sim_time_s": drive.sim_time_s + hold.sim_time_s,
        "wall_time_s": drive.wall_time_s + hold.wall_time_s,
        "record": options.record,
    }


class _UntilHold:
    """Run the drive controller only until it starts holding."""

    def __init__(self, controller: DriveStraight):
        self.controller = controller

    def update(self, obs):
        return self.controller.update(obs)

    @property
    def done(self) -> bool:
        return self.controller.phase.value != "drive"
