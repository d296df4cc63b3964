"""`RobotBackend`: the real robot's `Backend`, over the Arduino link and the Dynamixel bus.

Each `write()` validates the command (wheel speeds within the drive's limit, joint targets
within the servo limits: a bad command raises `CommandError` and nothing is sent), sends one
COMMAND frame and the six goal positions (each acknowledged), then calls `pace()` to let one
control period pass. `read()` collects the period's telemetry and the servos' present state.

Safe hold: while the link is lost (`Observation.link_ok=False`), whatever the controller asks,
the backend sends wheels stopped, magnets in the modes last commanded (a link fault never
releases a foot) and no new joint goals; it resumes the controller's commands when the link is
restored. The firmware's own watchdog does the same on its side (docs/protocol.md).

Injected hooks, so one class serves the robot and the serial twin:
- `clock() -> s`: the control clock (default `time.monotonic`; the twin passes its sim time);
- `pace()`: block for one control period (default: sleep to the next tick on `clock`);
- `camera(time_s) -> DepthFrame | None`: the depth camera, which on the robot is a separate USB
  device (OpenNI driver); None means no camera. The serial twin passes its rendered frames.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from controllers.dynamixel_bus import DynamixelBus
from controllers.hardware import (
    N_JOINTS,
    BackendError,
    Command,
    CommandError,
    DepthFrame,
    FootState,
    MagnetMode,
    Observation,
)
from controllers.link_arduino import ArduinoLink, LinkConfig
from controllers.serial_messages import Fault, WheelCommand

YAW, PITCH = (-2.97, 2.97), (-2.1, 2.1)


@dataclass(frozen=True)
class RobotConfig:
    """Ports and limits of the real robot (docs/protocol.md)."""

    link: LinkConfig = LinkConfig()
    dynamixel_url: str = "/dev/ttyUSB0"
    dynamixel_baud: int = 1_000_000
    dynamixel_attempts: int = 3  # tries per servo transaction before the bus counts as failed
    control_period_s: float = 0.02
    profile_velocity_rad_s: float = 0.5  # thesis: 0.5 rad/s
    joint_limits_rad: tuple[tuple[float, float], ...] = field(
        default=(YAW, PITCH, YAW, YAW, PITCH, YAW)
    )
    telemetry_wait_s: float = 0.03  # wall time read() waits for the period's telemetry


class RobotBackend:
    """Arduino link + Dynamixel bus as one `Backend` (see controllers.hardware)."""

    def __init__(
        self,
        config: RobotConfig | None = None,
        *,
        clock: Callable[[], float] = time.monotonic,
        pace: Callable[[], None] | None = None,
        camera: Callable[[float], DepthFrame | None] | None = None,
    ):
        self.config = config or RobotConfig()
        self.control_period_s = self.config.control_period_s
        self.clock = clock
        self.pace = pace or self._sleep_to_next_tick
        self.camera = camera
        self.link = ArduinoLink(self.config.link, clock)
        cfg = self.config
        self.bus = DynamixelBus(
            cfg.dynamixel_url, cfg.dynamixel_baud, attempts=cfg.dynamixel_attempts
        )
        self.active = False
        self._modes: tuple[MagnetMode, MagnetMode] | None = None
        self._joints: tuple[tuple[float, ...], tuple[float, ...]] | None = None
        self._next_tick: float | None = None

    # ------------------------------------------------------------------ lifecycle
    def configure(self) -> None:
        self.link.open()
        try:
            self.bus.open()
            self.bus.set_profile_velocity(self.config.profile_velocity_rad_s)
        except BackendError:
            self.close()
            raise
        self._modes = self.link.telemetry.magnet_modes

    def activate(self) -> None:
        if self.bus.port is None:
            raise BackendError("activate() before configure()")
        if not all(self.bus.torque_enabled()):  # unpowered arm: hold where it is, then power it
            pos, _ = self.bus.read_state()
            self.bus.write_goals(pos)
            self.bus.set_torque(True)
        self.active = True  # servos already powered keep holding their goals

    def deactivate(self) -> None:
        """Stop the wheels and keep the arrays and the arm as they are (torque stays on)."""
        if self.active and self._modes is not None:
            self.link.send_command(WheelCommand((0.0, 0.0, 0.0, 0.0), self._modes))
        self.active = False

    def close(self) -> None:
        self.link.close()
        self.bus.close()

    # ------------------------------------------------------------------ cycle
    def read(self) -> Observation:
        if self.link.telemetry is None:
            raise BackendError("read() before configure()")
        self.link.poll(wait_s=self.config.telemetry_wait_s)
        self._joints = self.bus.read_state()
        t = self.link.telemetry
        now = self.clock()
        feet = []
        for k in range(2):
            gap = t.gap_m[k]
            feet.append(
                FootState(
                    magnet_mode=t.magnet_modes[k],
                    gap_m=float("inf") if math.isnan(gap) else gap,
                    contact_force_n=t.contact_force_n[k],
                    wheel_angle_rad=(t.wheel_angle_rad[2 * k], t.wheel_angle_rad[2 * k + 1]),
                    wheel_speed_rad_s=(t.wheel_speed_rad_s[2 * k], t.wheel_speed_rad_s[2 * k + 1]),
                    imu_quat_wxyz=tuple(t.imu_quat_wxyz[4 * k : 4 * k + 4]),
                    imu_gyro_rad_s=tuple(t.imu_gyro_rad_s[3 * k : 3 * k + 3]),
                    imu_accel_m_s2=tuple(t.imu_accel_m_s2[3 * k : 3 * k + 3]),
                )
            )
        faults = {f.name.lower() for f in Fault if f in t.faults}
        if not self.link.ok:
            faults.add("link_lost")
        return Observation(
            time_s=now,
            joint_pos_rad=self._joints[0],
            joint_vel_rad_s=self._joints[1],
            feet=(feet[0], feet[1]),
            depth=self.camera(now) if self.camera is not None else None,
            link_ok=self.link.ok,
            faults=frozenset(faults),
        )

    def write(self, command: Command) -> None:
        if not self.active:
            raise BackendError("write() on a backend that is not active")
        if not isinstance(command, Command):
            raise CommandError(f"expected a Command, got {type(command).__name__}")
        self._validate(command)
        if self.link.ok:
            wheels, self._modes = command.wheel_speed_rad_s, command.magnet_modes
            goals = command.joint_target_rad
        else:  # safe hold
            wheels, goals = (0.0, 0.0, 0.0, 0.0), None
        self.link.send_command(WheelCommand(wheels, self._modes))
        if goals is not None:
            self.bus.write_goals(goals)
        self.pace()

    def _validate(self, command: Command) -> None:
        WheelCommand(command.wheel_speed_rad_s, command.magnet_modes).pack()
        if command.joint_target_rad is not None:
            for i, (q, (lo, hi)) in enumerate(
                zip(command.joint_target_rad, self.config.joint_limits_rad, strict=True)
            ):
                if not lo <= q <= hi:
                    raise CommandError(f"joint{i + 1} target {q:.3f} rad outside [{lo}, {hi}]")
        if len(self.config.joint_limits_rad) != N_JOINTS:
            raise CommandError("joint_limits_rad must have one range per joint")

    def _sleep_to_next_tick(self) -> None:
        now = self.clock()
        if self._next_tick is None or self._next_tick < now - self.control_period_s:
            self._next_tick = now
        self._next_tick += self.control_period_s
        while (left := self._next_tick - self.clock()) > 0:
            self.link.heartbeat_if_idle()
            time.sleep(min(left, 0.005))
