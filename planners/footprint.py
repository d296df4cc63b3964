"""The robot's footprint in mobile mode: two feet and four wheel contacts, in the robot frame.

Not a thesis algorithm: the robot parameter set P of Algorithm 6. Robot frame: x forward, y left,
origin midway between the feet, metres. Defaults: feet 0.21 m long (x) by 0.19 m wide (y),
centred at x = +-0.25 m; wheels at the feet's corners, x = +-0.25 +- 0.07 m, y = +-0.085 m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Footprint:
    """Mobile-mode footprint; `margin_m` inflates both feet (a clearance to the steel edge)."""

    foot_length_m: float = 0.21
    foot_width_m: float = 0.19
    foot_offset_m: float = 0.25
    wheel_dx_m: float = 0.07
    wheel_dy_m: float = 0.085
    wheel_radius_m: float = 0.0
    margin_m: float = 0.0

    @property
    def half_extents(self) -> tuple[float, float]:
        """Half length (x) and half width (y) of one (inflated) foot, metres."""
        return (self.foot_length_m / 2 + self.margin_m, self.foot_width_m / 2 + self.margin_m)

    @property
    def foot_centres(self) -> np.ndarray:
        """Shape (2, 2): front and rear foot centres in the robot frame."""
        return np.array([[self.foot_offset_m, 0.0], [-self.foot_offset_m, 0.0]])

    @property
    def wheels(self) -> np.ndarray:
        """Shape (4, 2): wheel contact points in the robot frame."""
        return np.array(
            [
                [cx + sx * self.wheel_dx_m, sy * self.wheel_dy_m]
                for cx in (self.foot_offset_m, -self.foot_offset_m)
                for sx in (1, -1)
                for sy in (1, -1)
            ]
        )

    @property
    def corners(self) -> np.ndarray:
        """Shape (8, 2): the corners of both (inflated) feet, four per foot, counter-clockwise."""
        hx, hy = self.half_extents
        box = np.array([[hx, -hy], [hx, hy], [-hx, hy], [-hx, -hy]])
        return np.concatenate([c + box for c in self.foot_centres])

    def points(self, per_side: int = 0) -> np.ndarray:
        """Footprint sample points: corners, `per_side` points inside each foot edge, wheels."""
        pts = [self.corners]
        if per_side > 0:
            f = np.linspace(0, 1, per_side + 2)[1:-1, None]
            for foot in self.corners.reshape(2, 4, 2):
                for a, b in zip(foot, np.roll(foot, -1, axis=0), strict=True):
                    pts.append(a + f * (b - a))
        pts.append(self.wheels)
        return np.concatenate(pts)

    def radius(self) -> float:
        """Distance from the robot origin to the farthest footprint point, metres."""
        return float(np.hypot(*np.abs(self.corners).max(axis=0)))


def to_world(local_xy: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """Robot-frame points (k, 2) at poses (N, 3) = (x, y, yaw) -> world points (N, k, 2)."""
    poses = np.atleast_2d(np.asarray(poses, float))
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    x = poses[:, None, 0] + c[:, None] * local_xy[None, :, 0] - s[:, None] * local_xy[None, :, 1]
    y = poses[:, None, 1] + s[:, None] * local_xy[None, :, 0] + c[:, None] * local_xy[None, :, 1]
    return np.stack([x, y], axis=-1)
