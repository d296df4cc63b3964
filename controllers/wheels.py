"""Wheel path following in mobile mode: odometry, pure pursuit, a wheel-speed PI loop, a guard.

The robot drives as one skid-steered body (both feet's wheels: left pair, right pair). Its pose
comes from the wheel encoders (differential-drive odometry, with an effective track that
accounts for skid); pure pursuit turns a path of (x, y) way-points into a curvature; a PI loop
per wheel (the lab's gains kp 0.8, ki 0.2 as the starting point) trims the speed set-points
against the measured wheel speeds. The guard predicts the pose `lookahead_m` ahead and stops
before any pose whose footprint would leave the steel (`footprint_ok`, e.g. a
`planners.free_space.FreeSpace` query); the robot then reports `blocked`.

Poses are (x, y, yaw) of the front foot in the frame the path is given in.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from controllers.hardware import Command, MagnetMode, Observation
from controllers.robot import RobotGeometry

U = MagnetMode.UNTOUCHED


@dataclass(frozen=True)
class FollowConfig:
    speed_m_s: float = 0.1
    lookahead_m: float = 0.15
    goal_tolerance_m: float = 0.02
    kp: float = 0.8
    ki: float = 0.2
    effective_track_m: float = 0.16
    guard_ahead_m: float = 0.04
    max_wheel_rad_s: float = 10.0


class Odometry:
    """Differential-drive dead reckoning from the four wheel encoders."""

    def __init__(
        self,
        pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
        geometry: RobotGeometry | None = None,
        track_m: float = 0.16,
    ):
        self.pose = np.asarray(pose, float)
        self.geo = geometry or RobotGeometry()
        self.track = track_m
        self._last: np.ndarray | None = None

    def update(self, obs: Observation) -> np.ndarray:
        enc = np.array([a for foot in obs.feet for a in foot.wheel_angle_rad])  # FL FR RL RR
        if self._last is None:
            self._last = enc
            return self.pose
        d = (enc - self._last) * self.geo.wheel_radius_m
        self._last = enc
        left, right = (d[0] + d[2]) / 2, (d[1] + d[3]) / 2
        ds, dth = (left + right) / 2, (right - left) / self.track
        x, y, th = self.pose
        mid = th + dth / 2
        self.pose = np.array([x + ds * np.cos(mid), y + ds * np.sin(mid), th + dth])
        return self.pose


class PathFollower:
    """Follow way-points with pure pursuit; stop at the end or in front of the steel's edge."""

    def __init__(
        self,
        path: np.ndarray,
        footprint_ok: Callable[[float, float, float], bool],
        config: FollowConfig | None = None,
        start: tuple[float, float, float] = (0, 0, 0),
        control_period_s: float = 0.02,
        geometry: RobotGeometry | None = None,
    ):
        self.path = np.asarray(path, float).reshape(-1, 2)
        self.footprint_ok = footprint_ok
        self.cfg = config or FollowConfig()
        self.geo = geometry or RobotGeometry()
        self.dt = control_period_s
        self.odometry = Odometry(start, self.geo, self.cfg.effective_track_m)
        self._integral = np.zeros(4)
        self._index = 0
        self.done = False
        self.blocked = False
        self.travelled_m = 0.0

    def _target(self, pose: np.ndarray) -> np.ndarray | None:
        p = pose[:2]
        while (
            self._index < len(self.path) - 1
            and np.linalg.norm(self.path[self._index] - p) < self.cfg.lookahead_m
        ):
            self._index += 1
        goal = self.path[-1]
        if np.linalg.norm(goal - p) < self.cfg.goal_tolerance_m:
            return None
        return self.path[self._index]

    def update(self, obs: Observation) -> Command:
        cfg = self.cfg
        pose = self.odometry.update(obs)
        hold = Command(magnet_modes=(U, U))
        if self.done or self.blocked:
            return hold
        target = self._target(pose)
        if target is None:
            self.done = True
            return hold
        x, y, th = pose
        ahead = (x + cfg.guard_ahead_m * np.cos(th), y + cfg.guard_ahead_m * np.sin(th), th)
        if not self.footprint_ok(*ahead):
            self.blocked = True
            return hold
        dx, dy = target[0] - x, target[1] - y
        local_y = -np.sin(th) * dx + np.cos(th) * dy
        dist2 = max(dx * dx + dy * dy, 1e-6)
        curvature = 2.0 * local_y / dist2
        v = min(cfg.speed_m_s, 2.0 * np.sqrt(dist2))
        half = cfg.effective_track_m / 2
        left = v * (1 - curvature * half) / self.geo.wheel_radius_m
        right = v * (1 + curvature * half) / self.geo.wheel_radius_m
        want = np.array([left, right, left, right])
        measured = np.array([w for foot in obs.feet for w in foot.wheel_speed_rad_s])
        error = want - measured
        self._integral = np.clip(self._integral + error * self.dt, -2.0, 2.0)
        cmd = np.clip(
            want + cfg.kp * error + cfg.ki * self._integral,
            -cfg.max_wheel_rad_s,
            cfg.max_wheel_rad_s,
        )
        self.travelled_m += abs(v) * self.dt
        return Command(wheel_speed_rad_s=tuple(float(c) for c in cmd), magnet_modes=(U, U))
