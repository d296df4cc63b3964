"""The descent line: joints that move the swinging foot straight along its target's normal.

The approach and the descent of a jump (thesis 3.2) follow the target's normal, from a pose
above the target down to a little below its face (contact stops the foot on the way). Tracked
with differential IK one tick at a time, the arm can drift onto another branch of its inverse
kinematics on the way down: onto a target tilted 11-23 deg with the other foot beside it, the
IK from the transfer pose met a singular configuration (both pitch joints near zero, every yaw
axis parallel: the foot cannot move along the normal) about 3 cm above the face and stalled
there. The line is found instead before the foot moves: starting from joints that land the foot
on the target, the IK is solved for the foot a few millimetres higher at a time, each from the
joints below it (a continuation on one branch), and the same downward to below the face. A step
that the IK cannot take within `max_joint_step_rad` of the previous joints (a branch change or a
near-singular stretch) is halved down to `min_step_m`; where even that fails, the line ends.
Between two points of the line the arm moves straight in joint space.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.arm_ik import ArmIK
from controllers.kinematics import Foot


@dataclass(frozen=True)
class LinePoint:
    height_m: float  # the foot's sole above the target's face, along its normal
    q: np.ndarray  # (6,) the arm's joints with the foot there


@dataclass(frozen=True)
class LineConfig:
    step_m: float = 0.005  # the line's spacing along the normal where the joints move little
    min_step_m: float = 0.001  # a step is halved down to this before the line ends
    max_joint_step_rad: float = 0.12  # no joint moves more than this between two points


def _above(target: np.ndarray, height_m: float) -> np.ndarray:
    out = target.copy()
    out[:3, 3] = target[:3, 3] + height_m * target[:3, 2]
    return out


def _extend(
    ik: ArmIK, base: Foot, target: np.ndarray, start: LinePoint, end_m: float, cfg: LineConfig
) -> list[LinePoint]:
    """Points from `start` (excluded) toward `end_m`, as far as the continuation gets."""
    out: list[LinePoint] = []
    h, q = start.height_m, start.q
    sign = 1.0 if end_m > h else -1.0
    step = cfg.step_m
    while sign * (end_m - h) > 1e-9:
        # the next point: `step` on, but no farther than the next multiple of `step_m` (a
        # halved step comes back onto the grid, so heights such as the approach's are points)
        grid = (np.floor(sign * h / cfg.step_m + 1e-9) + 1) * cfg.step_m
        nxt = sign * min(sign * h + step, grid, sign * end_m)
        hit = ik.reach(q, base, _above(target, nxt))
        if hit.reachable and float(np.abs(hit.q - q).max()) <= cfg.max_joint_step_rad:
            h, q = nxt, hit.q
            out.append(LinePoint(h, q))
            step = min(cfg.step_m, 2 * step)
            continue
        if step <= cfg.min_step_m + 1e-12:
            break
        step = max(cfg.min_step_m, step / 2)
    return out


def descent_line(
    ik: ArmIK,
    base: Foot,
    target: np.ndarray,
    q_land: np.ndarray,
    top_m: float,
    bottom_m: float,
    config: LineConfig | None = None,
) -> list[LinePoint]:
    """The line above `target` (4, 4; the swing foot's touch-down pose in the base foot's frame)
    on the branch of `q_land` (joints that put the foot on the target): points from the
    highest the continuation reaches (at most `top_m` [m] above the face) down to the lowest
    (at most `bottom_m` [m] below it), highest first. [] if `q_land` is not on the target."""
    cfg = config or LineConfig()
    land = ik.reach(q_land, base, target)
    if not land.reachable:
        return []
    start = LinePoint(0.0, land.q)
    up = _extend(ik, base, target, start, top_m, cfg)
    down = _extend(ik, base, target, start, -bottom_m, cfg)
    return [*reversed(up), start, *down]
