"""What the robot software knows of its own body: dimensions the controllers need.

These numbers are the design values of `models/ara.xml` (tests check the two agree); the
controllers never read the simulator for them.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RobotGeometry:
    wheel_radius_m: float = 0.03
    track_m: float = 0.16  # distance between a foot's left and right wheels
    foot_length_m: float = 0.21  # along the robot's x
    foot_width_m: float = 0.19
    foot_height_m: float = 0.112
    foot_spacing_m: float = 0.5  # front foot centre to rear foot centre in the mobile pose
    joint_speed_rad_s: float = 0.5
    arm_offsets_m: tuple[float, ...] = (0.163, 0.089, 0.085, 0.152, 0.085, 0.089, 0.163)
