"""The control loop of one run: read, update the controller, write, check, record.

`run_loop()` drives any controller with an `update(obs) -> Command` method and a `done` flag
against any `Backend`, until the controller is done or `max_time_s` of robot time has passed.
A controller with a `wants_depth` flag tells the backend before each read whether it will look
at a depth frame (`Backend.want_depth`); the recorder logs the frames the controller received,
so a recorded run is the same run as an unrecorded one.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from controllers.hardware import Backend


@dataclass(frozen=True)
class LoopStats:
    ticks: int
    sim_time_s: float
    wall_time_s: float
    timed_out: bool


def run_loop(backend: Backend, controller, max_time_s: float, recorder=None) -> LoopStats:
    start_wall = time.perf_counter()
    obs = backend.read()
    t0 = obs.time_s
    ticks = 0
    timed_out = False
    want_depth = getattr(backend, "want_depth", None)
    while not controller.done:
        if obs.time_s - t0 >= max_time_s:
            timed_out = True
            break
        command = controller.update(obs)
        if recorder is not None:  # before the write steps the twin: the state `obs` was read at
            recorder.log_tick(obs, command)
            if obs.depth is not None:
                recorder.log_frame(obs.depth)
        backend.write(command)
        ticks += 1
        if want_depth is not None:
            want_depth(getattr(controller, "wants_depth", True))
        obs = backend.read()
    return LoopStats(ticks, obs.time_s - t0, time.perf_counter() - start_wall, timed_out)
