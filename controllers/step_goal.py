"""Where a jump step's swinging foot lands: the plan's target, as the other foot landed.

`controllers.inchworm` fixes each step's target when the step starts. The feet land a
centimetre or so off their targets (the stretched arm sags, and springs back at touch-down), so
the plan's target is adjusted to where the other foot actually landed:

1. beside the other foot (their lengths overlap), the gap across the other foot's heading is
   kept at least what the plan had between the two planned poses (`beside_goal`): a foot
   planned a centimetre or two beside the other one otherwise lands on the other's edge,
   tilted, and does not adhere;
2. out of the IK's reach from where the other foot stands, it is pulled in toward the other
   foot by up to `pull_in_m` along the target face (`pulled_in`): a step planned at the arm's
   full stretch (into the mobile configuration) is out of reach by a few millimetres;
3. still out of reach, it is moved across its face by up to `shift_m`, nearest first, never
   nearer the other foot than the plan's target (`shifted`): a foot planned beside the other
   one, with the other landed a little toward it and the full side gap overhanging the steel,
   needs the arm's yaw joints past their stops; a few millimetres out, or along, it does not.

Every moved target still fits on its surface (`fits`) with the caller's margin; where nothing
fits and reaches, the plan's target (after step 1) stands.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from controllers.kinematics import invert
from controllers.reach import IKReach
from planners.surfaces import FOOT_LENGTH_M

Fits = Callable[[np.ndarray], bool]  # a pose (4, 4), perception frame: on its surface?


def beside_goal(
    target: np.ndarray,
    other_pose: np.ndarray,
    other_planned: np.ndarray,
    fits: Fits,
    feet_margin_m: float,
) -> np.ndarray:
    """`target` (4, 4), moved across to keep the planned side gap to the other foot.

    `other_pose` is where the other foot stands, `other_planned` where the plan put it (both
    perception frame). Where the target is beside the other foot (their lengths overlap within
    `feet_margin_m`) and the other foot landed toward it, the target moves across the other
    foot's heading by as much, if the foot still fits there.
    """
    planned = invert(other_planned) @ target
    actual = invert(other_pose) @ target
    y_plan, y_now = float(planned[1, 3]), float(actual[1, 3])
    beside = abs(float(actual[0, 3])) < FOOT_LENGTH_M + feet_margin_m
    if not beside or y_plan * y_now <= 0.0 or abs(y_now) >= abs(y_plan):
        return target
    side = other_pose[:3, 1]
    shift = (y_plan - y_now) * side
    moved = target.copy()
    moved[:3, 3] = target[:3, 3] + shift - (shift @ target[:3, 2]) * target[:3, 2]
    return moved if fits(moved) else target


def pulled_in(
    target: np.ndarray,
    swing: str,
    other_pose: np.ndarray,
    reach: IKReach,
    fits: Fits,
    pull_in_m: float,
) -> np.ndarray | None:
    """`target` pulled in toward the other foot along its face until the IK reaches it (by
    more than the pillar tops' excess over the arm's span, at most `pull_in_m`), or None."""
    pillar = np.array([0.0, 0.0, reach.pillar_m, 1.0])
    gap = (other_pose @ pillar)[:3] - (target @ pillar)[:3]
    n = target[:3, 2]
    toward = gap - (gap @ n) * n
    if np.linalg.norm(toward) < 1e-6:
        return None
    toward /= np.linalg.norm(toward)
    excess = float(np.linalg.norm(gap)) - reach.span_m
    for pull in np.arange(max(excess, 0.0) + 0.002, pull_in_m + 1e-9, 0.002):
        moved = target.copy()
        moved[:3, 3] = target[:3, 3] + pull * toward
        if fits(moved) and reach(swing, other_pose, moved):
            return moved
    return None


def shifted(
    target: np.ndarray,
    swing: str,
    other_pose: np.ndarray,
    reach: IKReach,
    fits: Fits,
    shift_m: float,
    step_m: float = 0.005,
    directions: int = 8,
) -> np.ndarray | None:
    """`target` moved across its face (along its own x and y axes) by `step_m`, 2 `step_m`, ...
    up to `shift_m`, in `directions` evenly spaced directions at each distance, the first that
    fits, is no nearer the other foot (centre to centre) than `target` and that the IK reaches;
    None if none does."""
    near = float(np.linalg.norm(target[:3, 3] - other_pose[:3, 3]))
    angles = 2.0 * np.pi * np.arange(directions) / directions
    for r in np.arange(step_m, shift_m + 1e-9, step_m):
        for a in angles:
            d = r * (np.cos(a) * target[:3, 0] + np.sin(a) * target[:3, 1])
            moved = target.copy()
            moved[:3, 3] = target[:3, 3] + d
            if float(np.linalg.norm(moved[:3, 3] - other_pose[:3, 3])) < near - 1e-9:
                continue
            if fits(moved) and reach(swing, other_pose, moved):
                return moved
    return None


def step_goal(
    target: np.ndarray,
    swing: str,
    other_pose: np.ndarray,
    other_planned: np.ndarray,
    reach: IKReach,
    fits: Fits,
    feet_margin_m: float,
    pull_in_m: float,
    shift_m: float,
) -> np.ndarray:
    """The step's touch-down pose (4, 4), perception frame: the plan's `target` for the foot
    `swing` ("front" or "rear") kept beside the other foot as planned, then, if the IK cannot
    reach it from `other_pose`, pulled in or shifted until it can (the module's steps 1-3)."""
    target = beside_goal(target, other_pose, other_planned, fits, feet_margin_m)
    if reach(swing, other_pose, target):
        return target
    moved = pulled_in(target, swing, other_pose, reach, fits, pull_in_m)
    if moved is None:
        moved = shifted(target, swing, other_pose, reach, fits, shift_m)
    return target if moved is None else moved
