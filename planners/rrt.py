"""Wheel paths on steel by RRT / RRT-Connect through OMPL (thesis sections 2.3 and 4.3).

SE(2) planning of the mobile-mode robot, the validity of a configuration being Algorithm 6 on
the whole footprint (both feet, all wheels) through `planners.free_space.FreeSpace`. Motions
are checked every `resolution_m` (a centimetre: thin bars leave little room), the solution is
shortcut-smoothed by OMPL's path simplifier, interpolated, and every returned pose is checked
again; a path with an invalid pose is re-planned, never returned. `member_poses` places start and
goal of a route member on its centre line, heading along it, as near its ends as the footprint
allows; its sampling box is the member's, padded by the footprint radius.

Departures from the thesis: it plans one edge at a time with RRT; here RRT-Connect is the
default (`planner="rrt"` keeps plain RRT) and the planner is always named explicitly (OMPL's
default self-configuration would pick another). OMPL seeds one process-wide generator, set once
from `seed` before the first plan: plans are reproducible for the same sequence of requests.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from planners.errors import MotionPlanError
from planners.free_space import FreeSpace

PLANNERS = {"rrtconnect": og.RRTConnect, "rrt": og.RRT}
_SEEDED: list[int] = []


@dataclass(frozen=True)
class RRTParams:
    """Planner settings: time in seconds, lengths in metres."""

    planner: str = "rrtconnect"
    time_limit_s: float = 1.0
    resolution_m: float = 0.01
    range_m: float = 0.0  # 0: OMPL's default step of the tree
    shortcut: bool = True
    output_step_m: float = 0.02
    attempts: int = 3
    seed: int = 0


@dataclass(frozen=True)
class Path:
    """A planned wheel path: poses (k, 3) = (x [m], y [m], yaw [rad]), every one on steel;
    `length_m` is the length of its (x, y) trace."""

    poses: np.ndarray
    length_m: float
    plan_time_s: float
    planner: str


def _pose(p: object, name: str) -> np.ndarray:
    q = np.asarray(p, float).reshape(-1)
    if q.shape != (3,) or not np.isfinite(q).all():
        raise MotionPlanError(f"{name} must be a finite (x, y, yaw), got {p!r}")
    return q


def plan_path(
    free_space: FreeSpace,
    start_pose: object,
    goal_pose: object,
    params: RRTParams | None = None,
    bounds: tuple[float, float, float, float] | None = None,
) -> Path | None:
    """Plan from `start_pose` to `goal_pose` (x, y, yaw) with the footprint on steel; None if
    either end is off steel or no path is found within the time limit.

    bounds: (x0, y0, x1, y1) [m] of the sampled positions; default the outline's bounds."""
    p = params or RRTParams()
    if p.planner not in PLANNERS:
        raise MotionPlanError(f"unknown planner {p.planner!r} (choose from {', '.join(PLANNERS)})")
    start, goal = _pose(start_pose, "start_pose"), _pose(goal_pose, "goal_pose")
    if not (free_space.valid_pose(*start) and free_space.valid_pose(*goal)):
        return None
    if not _SEEDED:
        ou.setLogLevel(ou.LOG_NONE)
        ou.RNG.setSeed(p.seed + 1)
        _SEEDED.append(p.seed)
    t0 = time.perf_counter()
    space = ob.SE2StateSpace()
    box = ob.RealVectorBounds(2)
    x0, y0, x1, y1 = bounds or free_space.bounds
    for axis, (lo, hi) in enumerate(((x0, x1), (y0, y1))):
        box.setLow(axis, float(lo))
        box.setHigh(axis, float(hi))
    space.setBounds(box)
    setup = og.SimpleSetup(space)
    setup.setStateValidityChecker(lambda s: free_space.valid_pose(s.getX(), s.getY(), s.getYaw()))
    info = setup.getSpaceInformation()
    info.setStateValidityCheckingResolution(min(0.5, p.resolution_m / space.getMaximumExtent()))
    planner = PLANNERS[p.planner](info)
    if p.range_m > 0:
        planner.setRange(p.range_m)
    setup.setPlanner(planner)
    states = []
    for q in (start, goal):
        s = space.allocState()
        s.setX(float(q[0]))
        s.setY(float(q[1]))
        s.setYaw(float(q[2]))
        states.append(s)
    setup.setStartAndGoalStates(states[0], states[1])
    for _ in range(max(1, p.attempts)):
        setup.clear()
        if not setup.solve(p.time_limit_s) or not setup.haveExactSolutionPath():
            continue
        path = setup.getSolutionPath()
        if p.shortcut:
            simplifier = og.PathSimplifier(info)
            simplifier.reduceVertices(path)
            simplifier.ropeShortcutPath(path)
        path.interpolate(max(2, int(math.ceil(path.length() / p.output_step_m)) + 1))
        poses = np.array([[s.getX(), s.getY(), s.getYaw()] for s in path.getStates()])
        if free_space.valid_poses(poses).all():
            length = float(np.linalg.norm(np.diff(poses[:, :2], axis=0), axis=1).sum())
            return Path(poses, length, time.perf_counter() - t0, p.planner)
    return None


def member_poses(
    free_space: FreeSpace, p0: object, p1: object, step_m: float = 0.01
) -> tuple[np.ndarray, np.ndarray] | None:
    """Start and goal poses for walking a member p0 -> p1: on its centre line, heading along it,
    the valid poses nearest to p0 and to p1 (the same pose if only one fits); None if none."""
    a, b = np.asarray(p0, float).reshape(2), np.asarray(p1, float).reshape(2)
    length = float(np.linalg.norm(b - a))
    if not math.isfinite(length) or length <= 0:
        raise MotionPlanError(f"member from {p0!r} to {p1!r} has no length")
    yaw = math.atan2(b[1] - a[1], b[0] - a[0])
    f = np.linspace(0.0, 1.0, max(2, int(math.ceil(length / step_m)) + 1))
    line = a + f[:, None] * (b - a)
    ok = np.flatnonzero(free_space.valid_poses(np.column_stack([line, np.full(f.size, yaw)])))
    if ok.size == 0:
        return None
    first, last = line[ok[0]], line[ok[-1]]
    return np.array([*first, yaw]), np.array([*last, yaw])


def plan_member(
    free_space: FreeSpace, p0: object, p1: object, params: RRTParams | None = None
) -> Path | None:
    """Plan the wheel path over one route member (see `member_poses`)."""
    ends = member_poses(free_space, p0, p1)
    if ends is None:
        return None
    start, goal = ends
    if np.allclose(start, goal):
        return Path(start[None, :], 0.0, 0.0, (params or RRTParams()).planner)
    pad = free_space.footprint.radius() + 0.05
    lo = np.minimum(start[:2], goal[:2]) - pad
    hi = np.maximum(start[:2], goal[:2]) + pad
    return plan_path(free_space, start, goal, params, bounds=(lo[0], lo[1], hi[0], hi[1]))
