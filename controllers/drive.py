"""Straight-line driving in mobile mode on wheel odometry: drive a distance, stop, hold.

The simplest controller that closes the loop through a `Backend`: it reads the wheel encoders,
integrates the distance driven (mean of the four wheels times the wheel radius), commands equal
wheel speeds with a slow-down ramp near the goal, then stops and holds with both arrays
untouched. Used by the `drive-wall` scenario.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from controllers.hardware import Command, MagnetMode, Observation
from controllers.robot import RobotGeometry


class DrivePhase(enum.Enum):
    DRIVE = "drive"
    HOLD = "hold"
    DONE = "done"


@dataclass(frozen=True)
class DriveConfig:
    distance_m: float = 0.5
    speed_m_s: float = 0.1
    slow_zone_m: float = 0.05  # ramp the speed down over the last 5 cm
    min_speed_m_s: float = 0.01
    tolerance_m: float = 0.002
    hold_s: float = 10.0


class DriveStraight:
    """Drive `distance_m` forward on odometry, then hold still for `hold_s`."""

    def __init__(self, config: DriveConfig | None = None, geometry: RobotGeometry | None = None):
        self.config = config or DriveConfig()
        self.geometry = geometry or RobotGeometry()
        self.phase = DrivePhase.DRIVE
        self._start_angle: float | None = None
        self._hold_start: float | None = None
        self.driven_m = 0.0

    def _odometry(self, obs: Observation) -> float:
        angles = [a for foot in obs.feet for a in foot.wheel_angle_rad]
        mean = float(np.mean(angles))
        if self._start_angle is None:
            self._start_angle = mean
        return (mean - self._start_angle) * self.geometry.wheel_radius_m

    def update(self, obs: Observation) -> Command:
        cfg = self.config
        self.driven_m = self._odometry(obs)
        hold = Command(magnet_modes=(MagnetMode.UNTOUCHED, MagnetMode.UNTOUCHED))
        if self.phase is DrivePhase.DRIVE:
            remaining = cfg.distance_m - self.driven_m
            if remaining <= cfg.tolerance_m:
                self.phase = DrivePhase.HOLD
                self._hold_start = obs.time_s
                return hold
            speed = cfg.speed_m_s * min(1.0, remaining / cfg.slow_zone_m)
            w = max(speed, cfg.min_speed_m_s) / self.geometry.wheel_radius_m
            return Command(wheel_speed_rad_s=(w, w, w, w), magnet_modes=hold.magnet_modes)
        if self.phase is DrivePhase.HOLD and obs.time_s - self._hold_start >= cfg.hold_s:
            self.phase = DrivePhase.DONE
        return hold

    @property
    def done(self) -> bool:
        return self.phase is DrivePhase.DONE
