"""`link-loss`: mid-drive up a steel wall the serial link drops for 500 ms, then comes back.

Always runs over the serial twin (the scenario is about the wire). The robot drives 0.5 m up
the wall; 2.0 s in, the wire between host and firmware carries nothing for 0.5 s. The firmware
watchdog must stop the wheels within 100 ms of the last valid host frame and keep both arrays
attached; the host must see the link lost, hold, and resume when it returns. Success: the drive
still ends 0.5 m +- 2 cm up, the robot never fell or broke an invariant, the watchdog stopped
the wheels within 100 ms (sim time), the host detected the loss within 200 ms and reconnected.
"""

from __future__ import annotations

import numpy as np

from ara_sim.firmware_twin import WireFaults
from ara_sim.runner import run_loop
from ara_sim.scenarios import RunOptions, no_mission, register
from ara_sim.serial_backend import SerialTwinBackend
from ara_sim.sim_backend import SimConfig
from controllers.drive import DriveConfig, DriveStraight
from scenes.fixtures import build_fixture

DISTANCE_M = 0.5
HOLD_S = 2.0
DROP_AT_S = 2.0
DROP_FOR_S = 0.5
WATCHDOG_LIMIT_MS = 100.0
DETECT_LIMIT_MS = 200.0


@register(
    "link-loss",
    "serial twin: the link drops for 500 ms mid-drive up a wall, then returns",
    faults=(),
    backends=("serial",),
    records=False,
)
def run(options: RunOptions) -> dict:
    spec = build_fixture("wall", options.seed)
    faults = WireFaults(down=((DROP_AT_S, DROP_AT_S + DROP_FOR_S),), seed=options.seed)
    backend = SerialTwinBackend(spec, SimConfig(seed=options.seed), faults=faults)
    backend.configure()
    try:
        backend.activate()
        twin = backend.twin
        start = twin.foot_pose(0)[0]
        controller = DriveStraight(DriveConfig(distance_m=DISTANCE_M, hold_s=HOLD_S))
        stats = run_loop(backend, controller, max_time_s=30.0)
        end = twin.foot_pose(0)[0]
        link = backend.link_figures()
        backend.deactivate()
    finally:
        backend.close()
    distance = float((end - start) @ np.array([0.0, 0.0, 1.0]))
    safety = backend.safety
    stop_ms, detect_ms = link["watchdog_stop_ms"], link["link_loss_detect_ms"]
    success = (
        abs(distance - DISTANCE_M) <= 0.02
        and safety.falls == 0
        and safety.total_violations == 0
        and backend.warnings() == 0
        and stop_ms is not None
        and stop_ms <= WATCHDOG_LIMIT_MS
        and detect_ms is not None
        and detect_ms <= DETECT_LIMIT_MS
        and link["reconnects"] >= 1
        and not stats.timed_out
    )
    return {
        "scenario": "link-loss",
        "seed": options.seed,
        "backend": "serial",
        "success": bool(success),
        "falls": safety.falls,
        "safety_violations": safety.total_violations,
        "violations": dict(safety.violations),
        "distance_m": distance,
        "watchdog_stop_ms": stop_ms,
        "watchdog_limit_ms": WATCHDOG_LIMIT_MS,
        "link_loss_detect_ms": detect_ms,
        "link_loss_detect_limit_ms": DETECT_LIMIT_MS,
        "bad_frames": link["bad_frames"],
        "reconnects": link["reconnects"],
        "drop_s": [DROP_AT_S, DROP_AT_S + DROP_FOR_S],
        "mujoco_warnings": backend.warnings(),
        **no_mission(),
        "sim_time_s": stats.sim_time_s,
        "wall_time_s": stats.wall_time_s,
    }
