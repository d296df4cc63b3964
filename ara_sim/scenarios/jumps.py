"""Jump scenarios (thesis 5.2.2): perceive the surface ahead, plan, inch-worm onto it.

The robot runs `controllers.jump_look.LookingJumpMission`: `JumpMission` with the steel its plan
assumes beyond the image's edge checked (and looked at from along the plan's drive) before any
magnet changes; a trial reports `look_verdict`, `look_m` (the look's drive) and `look_ms`.

`jump-perpendicular`: from a floor slab onto a perpendicular wall slab. Success: both feet end
on the target face (ground truth: on its plane and inside its outline, soles facing out), in
mobile mode, with no fall, no safety violation and no physics warning; a refusal of a feasible
target is a failure. `jump-step-up`, `jump-step-down` and `jump-gap` are the walk-gait fixtures
(feet side by side across the edge), scored the same way. `run_jump` also runs `jump-random`'s
worlds (`ara_sim.scenarios.jump_random`).

A jump world's solver gets `LINE_SEARCH_ITERATIONS` for its Newton line search (the twin's
default is 10): when a touched array presses its foot off the wheels (a stiff lift equality
against the array's contacts, friction at the cone's edge, worst on low-friction steel) or a
foot lands on an edge, the search ran out, the step taken was wrong and the array was flung out
of its lift with the robot, sometimes without a QACC warning. A solve that converged within 10
iterations is unchanged.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ara_sim.backends import make_backend
from ara_sim.runner import run_loop
from ara_sim.scenarios import RunOptions, outcome_header, register, session
from ara_sim.sim_backend import SimConfig
from ara_sim.xtion import XtionModel
from controllers.hardware import MagnetMode
from controllers.jump_look import LookingJumpMission
from controllers.jump_mission import JumpMission
from controllers.safety import Guarded
from scenes.catalog import build_scene

MAX_TIME_S = 90.0
LINE_SEARCH_ITERATIONS = 50


def fault_config(options: RunOptions) -> SimConfig:
    """The twin's configuration with the requested faults injected."""
    sensor = XtionModel()
    if "depth-noise-x3" in options.faults:
        sensor = replace(sensor, noise_scale=3.0)
    if "missing-pixels-20" in options.faults:
        sensor = replace(sensor, dropout=0.2)
    scale = (1.0, 0.5) if "weak-magnet" in options.faults else (1.0, 1.0)
    return SimConfig(
        seed=options.seed,
        camera=True,
        camera_rate_hz=2.0,
        sensor=sensor,
        magnet_scale=scale,
        corrupt_frame_every=4 if "corrupt-frames" in options.faults else 0,
    )


def extrinsics_error(angle_deg: float, offset_m: float) -> np.ndarray:
    """A calibration error: rotation about the camera's lateral axis plus a shift."""
    a = np.radians(angle_deg)
    t = np.eye(4)
    t[:3, :3] = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    t[:3, 3] = [offset_m, 0.0, 0.0]
    return t


def _on_face(twin, surface, k: int, tol_m: float = 0.006) -> bool:
    pos, rot = twin.foot_pose(k)
    facing = float(rot[:, 2] @ np.asarray(surface.normal)) > np.cos(np.radians(10))
    return facing and surface.contains(pos, tol_m)


class _MagnetWatch:
    """Passes a controller through and notes whether any command changed a magnet mode."""

    def __init__(self, controller):
        self.controller = controller
        self.changed = False

    @property
    def done(self) -> bool:
        return self.controller.done

    @property
    def wants_depth(self) -> bool:
        return getattr(self.controller, "wants_depth", True)

    def update(self, obs):
        command = self.controller.update(obs)
        self.changed |= any(m is not MagnetMode.UNTOUCHED for m in command.magnet_modes)
        return command


def _timings(mission: JumpMission) -> dict:
    """Per-trial figures for `ara-sim report`: perception and planning of the first frame, IK
    per control tick, the jump's duration in robot time (first to last phase change)."""
    ik = sorted(mission.ik.tick_ms)
    events = mission.jump.events if mission.jump is not None else []
    return {
        "perception_ms": mission.perception_wall_s * 1000.0,
        "planning_ms": (mission.plan_wall_s - mission.perception_wall_s) * 1000.0,
        "ik_median_ms": ik[len(ik) // 2] if ik else None,
        "jump_duration_s": events[-1][0] - events[0][0] if len(events) > 1 else None,
    }


def run_jump(
    fixture: str,
    options: RunOptions,
    spec=None,
    config: SimConfig | None = None,
    prepare=None,
    name: str | None = None,
) -> dict:
    """One jump trial scored on the truth; `spec`, `config` and `prepare(backend)` (called
    once the twin is built, before the run) override the fixture's world and twin settings."""
    spec = spec if spec is not None else build_scene(fixture, options.seed)
    backend = make_backend(options.backend, spec, config or fault_config(options))
    twin = backend.twin
    opt = twin.model.opt
    opt.ls_iterations = max(int(opt.ls_iterations), LINE_SEARCH_ITERATIONS)
    if prepare is not None:
        prepare(backend)
    name = name or f"jump-{fixture}"
    if "extrinsics-off" in options.faults:
        backend.camera.extrinsics_error = extrinsics_error(2.0, 0.01)
    mission = LookingJumpMission(backend.control_period_s, seed=options.seed)
    guarded = Guarded(mission)
    watch = _MagnetWatch(guarded)
    start = time.perf_counter()
    with session(backend, options, name) as recorder:
        stats = run_loop(backend, watch, MAX_TIME_S, recorder)
        if recorder is not None and mission.jump is not None:
            for t, text in mission.jump.events:
                recorder.log_transition(t, "jump", text)
    target = next(
        s for s in spec.truth.steel_surfaces if s.name == spec.truth.extras["target_surface"]
    )
    feet_on_target = [_on_face(twin, target, k) for k in (0, 1)]
    feet_on_steel = [any(_on_face(twin, s, k) for s in spec.truth.steel_surfaces) for k in (0, 1)]
    mobile = all(m is MagnetMode.UNTOUCHED for m in twin.modes)
    safety = backend.safety
    warnings = backend.warnings()
    outcome = mission.outcome
    guard = guarded.guard
    success = (
        guard.total == 0
        and outcome == "succeeded"
        and all(feet_on_target)
        and mobile
        and safety.falls == 0
        and safety.total_violations == 0
        and warnings == 0
    )
    jump = mission.jump
    return {
        **outcome_header(name, options, success, safety, guard),
        "jumps_attempted": int(jump is not None),
        "jumps_succeeded": int(outcome == "succeeded" and all(feet_on_target)),
        "refused": int(outcome == "refused"),
        "outcome": outcome,
        "reason": (
            mission.refusal.reason if mission.refusal else (jump.abort_reason if jump else "")
        ),
        "steps": len(mission.plan.steps) if mission.plan else 0,
        "feet_on_target": feet_on_target,
        "feet_on_steel": feet_on_steel,
        "modes": [m.value for m in twin.modes],
        "magnets_changed": watch.changed,
        "coverage": None,
        "route_length_m": None,
        "plan_wall_s": mission.plan_wall_s,
        "looked_closer_m": mission.looked_closer_m,
        "look_verdict": mission.look_verdict,
        "look_m": mission.look_m,
        "look_ms": mission.look_wall_s * 1000.0,
        "frames_rejected": mission.frames_rejected,
        **_timings(mission),
        "mujoco_warnings": warnings,
        "sim_time_s": stats.sim_time_s,
        "wall_time_s": time.perf_counter() - start,
        "timed_out": stats.timed_out,
    }


@register(
    "jump-perpendicular",
    "inch-worm from a floor slab onto a perpendicular wall slab (thesis 5.2.2)",
)
def jump_perpendicular(options: RunOptions) -> dict:
    return run_jump("perpendicular", options)


@register("jump-step-up", "inch-worm from a slab onto one 7 cm higher, across a gap of up to 2 cm")
def jump_step_up(options: RunOptions) -> dict:
    return run_jump("step-up", options)


@register("jump-step-down", "inch-worm from a slab onto one 7 cm lower, across a gap of up to 2 cm")
def jump_step_down(options: RunOptions) -> dict:
    return run_jump("step-down", options)


@register(
    "jump-gap", "inch-worm across a 12-20 cm gap between two flanges (feet side by side first)"
)
def jump_gap(options: RunOptions) -> dict:
    return run_jump("gap", options)
