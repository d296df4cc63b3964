"""`jump-random`: a seeded random jump, scored against the scene's own feasibility label.

The world comes from `scenes.random_jump` (target angle 0-90 deg, height -0.15 to +0.15 m, gap
within and beyond the arm's reach, one target in four too small; start pose, depth noise, magnet
force +-20 % and friction 0.4-0.8 drawn per trial). The label there is computed from geometry
alone; the robot software never sees it. No draw is left where the geometry cannot tell (the
band between the label's pinned and honest reach envelopes is drawn again there), so every
trial is scored against a label its geometry proves.

Success: a feasible target is jumped (both feet on the target face, mobile mode, no fall, no
safety violation, no physics warning); an infeasible one is refused before any magnet changes
(every command of the run keeps both arrays untouched). Refusing a feasible target and
attempting an infeasible one are failures.

Friction is that of every contact with the steel (MuJoCo takes the larger of two geoms'
coefficients: the steel gets the drawn value and no robot geom keeps more).

Low-friction steel (mu near 0.4) is where the solver's line search most needs the room
`run_jump` gives it (see `ara_sim.scenarios.jumps`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ara_sim.scenarios import RunOptions, register
from ara_sim.scenarios.jumps import fault_config, run_jump
from scenes.catalog import build_scene


def _set_friction(backend, mu: float) -> None:
    """Every robot-steel contact at friction `mu`: MuJoCo takes the larger of the two geoms'
    coefficients, so steel gets `mu` and no robot geom keeps more than `mu`."""
    model = backend.twin.model
    world = model.geom_bodyid == 0
    model.geom_friction[world, 0] = mu
    model.geom_friction[~world, 0] = np.minimum(model.geom_friction[~world, 0], mu)


def run_random(options: RunOptions) -> dict:
    spec = build_scene("random-jump", options.seed)
    p = spec.truth.params
    config = fault_config(options)
    config = replace(
        config,
        sensor=replace(config.sensor, noise_scale=config.sensor.noise_scale * p["noise_scale"]),
        magnet_scale=tuple(
            a * b for a, b in zip(config.magnet_scale, p["magnet_scale"], strict=True)
        ),
    )
    result = run_jump(
        "random-jump",
        options,
        spec=spec,
        config=config,
        prepare=lambda backend: _set_friction(backend, float(p["friction"])),
        name="jump-random",
    )
    feasible = bool(spec.truth.extras["feasible"])
    clean = result["falls"] == 0 and result["safety_violations"] == 0
    if feasible:
        success = result["success"]
    else:
        success = (
            clean
            and result["outcome"] == "refused"
            and not result["magnets_changed"]
            and result["mujoco_warnings"] == 0
        )
    failure = None
    if not success:
        if feasible and result["outcome"] == "refused":
            failure = f"refused a feasible target: {result['reason']}"
        elif not feasible and result["magnets_changed"]:
            failure = f"attempted an infeasible target ({spec.truth.extras['label_reason']})"
        else:
            failure = result["reason"] or f"jump {result['outcome']}, not on the target"
    return {
        **result,
        "success": bool(success),
        "failure_reason": failure,
        "feasible": feasible,
        "label_reason": spec.truth.extras["label_reason"],
        "draw": {k: p[k] for k in ("angle_deg", "height_m", "gap_m", "length_m", "width_m")},
    }


@register(
    "jump-random",
    "a seeded random jump (angle 0-90 deg, height +-0.15 m, near or out of reach, small or not)",
)
def jump_random(options: RunOptions) -> dict:
    return run_random(options)
