"""`ara-sim bench physics`: our physics loop against raw `mj_step` on the same model, same run.

The robot stands on a K scene in mobile mode and drives slowly (wheels and magnets busy). We
time (a) raw `mujoco.mj_step` on the compiled model and (b) the twin's loop (magnet law every
step, low-level set-points every control period), alternating the two in several rounds so load
on the machine hits both alike; figures are medians over rounds. Also: one 640 x 480 depth frame
rendered and turned into a cloud, against its 15 ms budget. Everything runs on one core.
"""

from __future__ import annotations

import os
import statistics
import time

import mujoco
import numpy as np

from ara_sim.camera import DepthCamera
from ara_sim.twin import Twin
from scenes.catalog import build_scene

TARGET_RTF = 100.0
FRAME_BUDGET_MS = 15.0


def _time_raw(model: mujoco.MjModel, data: mujoco.MjData, steps: int) -> float:
    t = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, data)
    return time.perf_counter() - t


def _time_twin(twin: Twin, steps: int, per_tick: int) -> float:
    t = time.perf_counter()
    for _ in range(steps // per_tick):
        twin.step(per_tick)
    return time.perf_counter() - t


def run(quick: bool = False) -> dict:
    twin = Twin(build_scene("k", 1))
    twin.set_wheel_speeds(np.full(4, 1.0))
    per_tick = 5
    steps = 2000 if quick else 10000
    rounds = 3 if quick else 7
    raw_data = mujoco.MjData(twin.model)
    mujoco.mj_copyData(raw_data, twin.model, twin.data)
    raw_times, our_times = [], []
    for _ in range(rounds):
        raw_times.append(_time_raw(twin.model, raw_data, steps))
        our_times.append(_time_twin(twin, steps, per_tick))
    dt = twin.model.opt.timestep
    raw_s = statistics.median(raw_times)
    ours_s = statistics.median(our_times)
    rtf = steps * dt / ours_s

    camera = DepthCamera(twin)
    camera.render()  # warm-up
    frames = []
    for _ in range(5 if quick else 20):
        t = time.perf_counter()
        camera.render()
        frames.append((time.perf_counter() - t) * 1000.0)
    camera.close()
    frame_ms = statistics.median(frames)
    return {
        "scene": "k",
        "timestep_s": dt,
        "control_period_s": dt * per_tick,
        "raw_mj_step_per_s": steps / raw_s,
        "steps_per_s": steps / ours_s,
        "overhead_ratio": ours_s / raw_s,
        "realtime_factor": rtf,
        "realtime_factor_target": TARGET_RTF,
        "realtime_factor_vs_target": rtf / TARGET_RTF,
        "depth_frame_ms_median": frame_ms,
        "depth_frame_budget_ms": FRAME_BUDGET_MS,
        "depth_frame_vs_budget": frame_ms / FRAME_BUDGET_MS,
        "gl_backend": os.environ.get("MUJOCO_GL"),
    }
