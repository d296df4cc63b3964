"""The robot-software side of the hardware boundary: the `Backend` protocol and its messages.

Everything the robot software knows arrives in an `Observation` from a `Backend` and leaves as a
`Command`. The lifecycle follows ros2_control: `configure()` once, `activate()`, then a
`read()` / `write()` cycle at the control rate, and `deactivate()`. The in-process twin
(`ara_sim.SimBackend`), the serial backends and the real robot all implement it.

Conventions: SI units in every field name; feet are ordered (front, rear) and the front foot
carries the depth camera; wheels are ordered (front-left, front-right, rear-left, rear-right);
arm joints are ordered joint1 (at the front foot) .. joint6 (at the rear foot).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from perception.errors import AraError

N_JOINTS = 6
N_WHEELS = 4
FEET = ("front", "rear")
WHEELS = ("front_left", "front_right", "rear_left", "rear_right")


class BackendError(AraError):
    """A backend could not be configured, or lost its link to the robot."""


class CommandError(AraError):
    """A command is malformed or out of range; it is never sent to an actuator."""


class MagnetMode(enum.Enum):
    """Working mode of one foot's magnet array (thesis section 3.1)."""

    TOUCHED = "touched"  # array lowered onto the steel: 0 mm gap, full holding force
    UNTOUCHED = "untouched"  # array hovers 1 mm above the steel: mobile mode, wheels drive
    RELEASED = "released"  # array retracted: the foot can be lifted off


@dataclass(frozen=True)
class FootState:
    """What one foot's sensors report."""

    magnet_mode: MagnetMode  # the mode the array's lift is in (as reported by the low level)
    gap_m: float  # range sensor under the array: distance to the surface below it [m]
    contact_force_n: float  # normal force between the array and the steel [N], >= 0
    wheel_angle_rad: tuple[float, float]  # (left, right) encoder angles [rad]
    wheel_speed_rad_s: tuple[float, float]  # (left, right) [rad/s]
    imu_quat_wxyz: tuple[float, float, float, float]  # foot orientation in the world
    imu_gyro_rad_s: tuple[float, float, float]  # in the foot frame
    imu_accel_m_s2: tuple[float, float, float]  # specific force in the foot frame


@dataclass(frozen=True)
class DepthFrame:
    """One depth-camera frame, as a cloud in the camera frame plus the camera-to-base transform.

    `points_camera_m` has shape (N, 3) in the optical frame (x right, y down, z forward);
    `camera_to_base` is the 4 x 4 homogeneous transform T_{rb,c} of thesis Eq. 3.3, taking
    camera coordinates to the robot base frame (the front foot's frame: z up, z = 0 on the
    surface the foot stands on).
    """

    stamp_s: float
    points_camera_m: np.ndarray
    camera_to_base: np.ndarray
    depth_m: np.ndarray | None = field(default=None, repr=False)  # (H, W), 0 = no return
    intrinsics: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)  # fx, fy, cx, cy [px]
    valid: bool = True  # False for a frame the driver flagged as corrupt: never act on it


@dataclass(frozen=True)
class Observation:
    """Everything the robot software learns in one control tick."""

    time_s: float
    joint_pos_rad: tuple[float, ...]  # (6,)
    joint_vel_rad_s: tuple[float, ...]  # (6,)
    feet: tuple[FootState, FootState]  # (front, rear)
    depth: DepthFrame | None = None  # present only on ticks where a frame arrived
    link_ok: bool = True  # False once the backend lost its link (serial heartbeat timeout)
    faults: frozenset[str] = frozenset()


def _numbers(values) -> tuple[float, ...] | None:
    """`values` as a tuple of finite floats, or None if any is not one (or it is no sequence;
    a string of digits such as "1234" is text, not four numbers)."""
    if isinstance(values, (str, bytes, bytearray)):
        return None
    try:
        out = tuple(map(float, values))
    except (TypeError, ValueError):
        return None
    return out if all(map(math.isfinite, out)) else None


@dataclass(frozen=True)
class Command:
    """One control tick's command. Validated on construction: a bad command never exists."""

    wheel_speed_rad_s: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    joint_target_rad: tuple[float, ...] | None = None  # (6,) position targets; None = hold
    magnet_modes: tuple[MagnetMode, MagnetMode] = (MagnetMode.UNTOUCHED, MagnetMode.UNTOUCHED)

    def __post_init__(self) -> None:
        speeds = _numbers(self.wheel_speed_rad_s)
        if speeds is None or len(speeds) != N_WHEELS:
            raise CommandError(f"wheel_speed_rad_s must be {N_WHEELS} finite numbers")
        object.__setattr__(self, "wheel_speed_rad_s", speeds)
        if self.joint_target_rad is not None:
            target = _numbers(self.joint_target_rad)
            if target is None or len(target) != N_JOINTS:
                raise CommandError(f"joint_target_rad must be {N_JOINTS} finite numbers or None")
            object.__setattr__(self, "joint_target_rad", target)
        modes = tuple(self.magnet_modes)
        if len(modes) != 2 or not all(isinstance(m, MagnetMode) for m in modes):
            raise CommandError("magnet_modes must be two MagnetMode values (front, rear)")
        object.__setattr__(self, "magnet_modes", modes)


@runtime_checkable
class Backend(Protocol):
    """A robot the controller can drive: the twin, the serial twin or the real one.

    `write()` returns once the command has been in force for one control period: the twin
    integrates its physics over that period, a hardware backend waits for it.

    Optional: `want_depth(on: bool)`, told before each `read()` whether the controller uses
    depth frames (its `wants_depth`, default True). A backend may then skip the frames nobody
    looks at (the twin does not render them); one without the method delivers every frame.
    """

    control_period_s: float

    def configure(self) -> None: ...

    def activate(self) -> None: ...

    def read(self) -> Observation: ...

    def write(self, command: Command) -> None: ...

    def deactivate(self) -> None: ...
