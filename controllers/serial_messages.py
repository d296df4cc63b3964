"""Message layouts of the host-Arduino link (docs/protocol.md, "Messages").

Every field is little-endian (the AVR's native order); floats are IEEE-754 binary32 (the AVR's
`float` and `double`). Each message type has a fixed body length, so a frame of the right CRC but
the wrong length is rejected. Values are range-checked when a message is built: an out-of-range
command raises `CommandError` and is never encoded.
"""

from __future__ import annotations

import enum
import math
import struct
from dataclasses import dataclass

from controllers.hardware import N_WHEELS, CommandError, MagnetMode

MAX_WHEEL_SPEED_RAD_S = 12.0  # the wheel drive's limit (L298N at full duty, no load)


class MsgType(enum.IntEnum):
    COMMAND = 0x01  # host -> Arduino, every control period
    HEARTBEAT = 0x02  # host -> Arduino, whenever the host has sent nothing for 50 ms
    TELEMETRY = 0x81  # Arduino -> host, every control period


class Fault(enum.IntFlag):
    """Fault flags the firmware reports in TELEMETRY."""

    WATCHDOG = 0x01  # heartbeat lost: wheels stopped, arrays held in their state
    GAP_SENSOR = 0x02  # a range sensor returned no reading this period
    BAD_FRAME = 0x04  # the firmware rejected a frame since the last telemetry


MODE_CODE = {MagnetMode.TOUCHED: 0, MagnetMode.UNTOUCHED: 1, MagnetMode.RELEASED: 2}
CODE_MODE = {v: k for k, v in MODE_CODE.items()}

_COMMAND = struct.Struct("<4f2BB")
_HEARTBEAT = struct.Struct("<I")
_TELEMETRY = struct.Struct("<IB4f4f2f2f2BB8f6f6f")

BODY_LENGTHS = {
    MsgType.COMMAND: _COMMAND.size,
    MsgType.HEARTBEAT: _HEARTBEAT.size,
    MsgType.TELEMETRY: _TELEMETRY.size,
}
HOST_TO_ARDUINO = {t: BODY_LENGTHS[t] for t in (MsgType.COMMAND, MsgType.HEARTBEAT)}
ARDUINO_TO_HOST = {MsgType.TELEMETRY: BODY_LENGTHS[MsgType.TELEMETRY]}


@dataclass(frozen=True)
class WheelCommand:
    """COMMAND: wheel speed set-points [rad/s] and the two arrays' modes (front, rear)."""

    wheel_speed_rad_s: tuple[float, float, float, float]
    magnet_modes: tuple[MagnetMode, MagnetMode]

    def pack(self) -> bytes:
        speeds = tuple(float(w) for w in self.wheel_speed_rad_s)
        if len(speeds) != N_WHEELS or not all(
            math.isfinite(w) and abs(w) <= MAX_WHEEL_SPEED_RAD_S for w in speeds
        ):
            raise CommandError(f"wheel speeds must be 4 values within +-{MAX_WHEEL_SPEED_RAD_S}")
        if len(self.magnet_modes) != 2 or not all(m in MODE_CODE for m in self.magnet_modes):
            raise CommandError("magnet_modes must be two MagnetMode values")
        if all(m is MagnetMode.RELEASED for m in self.magnet_modes):
            raise CommandError("refused: a command may not release both arrays")
        return _COMMAND.pack(*speeds, *(MODE_CODE[m] for m in self.magnet_modes), 0)

    @classmethod
    def unpack(cls, body: bytes) -> WheelCommand:
        *speeds, front, rear, _flags = _COMMAND.unpack(body)
        if front not in CODE_MODE or rear not in CODE_MODE:
            raise ValueError("unknown magnet mode code")
        if CODE_MODE[front] is CODE_MODE[rear] is MagnetMode.RELEASED:
            raise ValueError("refused: a command may not release both arrays")
        if not all(math.isfinite(w) and abs(w) <= MAX_WHEEL_SPEED_RAD_S for w in speeds):
            raise ValueError("wheel speed out of range")
        return cls(tuple(speeds), (CODE_MODE[front], CODE_MODE[rear]))


@dataclass(frozen=True)
class Heartbeat:
    host_time_ms: int

    def pack(self) -> bytes:
        return _HEARTBEAT.pack(self.host_time_ms & 0xFFFFFFFF)

    @classmethod
    def unpack(cls, body: bytes) -> Heartbeat:
        return cls(*_HEARTBEAT.unpack(body))


@dataclass(frozen=True)
class Telemetry:
    """TELEMETRY: the Arduino's sensors and state, feet ordered (front, rear).

    `gap_m` is NaN when the range sensor saw nothing; `ack_seq` is the sequence number of the
    last valid host frame the firmware accepted.
    """

    firmware_time_us: int
    ack_seq: int
    wheel_angle_rad: tuple[float, ...]  # (4,) encoders
    wheel_speed_rad_s: tuple[float, ...]  # (4,)
    gap_m: tuple[float, float]
    contact_force_n: tuple[float, float]
    magnet_modes: tuple[MagnetMode, MagnetMode]
    faults: Fault
    imu_quat_wxyz: tuple[float, ...]  # (8,): front then rear
    imu_gyro_rad_s: tuple[float, ...]  # (6,)
    imu_accel_m_s2: tuple[float, ...]  # (6,)

    def pack(self) -> bytes:
        return _TELEMETRY.pack(
            self.firmware_time_us & 0xFFFFFFFF,
            self.ack_seq & 0xFF,
            *self.wheel_angle_rad,
            *self.wheel_speed_rad_s,
            *self.gap_m,
            *self.contact_force_n,
            *(MODE_CODE[m] for m in self.magnet_modes),
            int(self.faults),
            *self.imu_quat_wxyz,
            *self.imu_gyro_rad_s,
            *self.imu_accel_m_s2,
        )

    @classmethod
    def unpack(cls, body: bytes) -> Telemetry:
        v = _TELEMETRY.unpack(body)
        if v[14] not in CODE_MODE or v[15] not in CODE_MODE:
            raise ValueError("unknown magnet mode code")
        return cls(
            firmware_time_us=v[0],
            ack_seq=v[1],
            wheel_angle_rad=tuple(v[2:6]),
            wheel_speed_rad_s=tuple(v[6:10]),
            gap_m=(v[10], v[11]),
            contact_force_n=(v[12], v[13]),
            magnet_modes=(CODE_MODE[v[14]], CODE_MODE[v[15]]),
            faults=Fault(v[16]),
            imu_quat_wxyz=tuple(v[17:25]),
            imu_gyro_rad_s=tuple(v[25:31]),
            imu_accel_m_s2=tuple(v[31:37]),
        )
