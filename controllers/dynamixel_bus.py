"""The arm's servo bus: six Dynamixel servos (IDs 1-6) on Protocol 2.0 via the official SDK.

Uses ROBOTIS `dynamixel_sdk` unchanged: `PortHandler` for the port, `PacketHandler(2.0)` for
ping and writes (goal positions are written one servo at a time with a status reply rather
than by one unacknowledged SYNC WRITE: a servo that stops answering is noticed in the same tick,
and the twin has applied every goal before the period runs), `GroupSyncRead` for present
velocity and position (addresses 576-583, one packet out, six status packets back).
The servos are Dynamixel-P: PH54-200-S500-R on the pitch joints 2 and 5 (44.7 N m, matching
the model's +-45 N m) and PH54-100-S500-R on the yaw joints (25.3 N m, the model's +-25 N m).
Control-table entries used (the same on both):

| entry             | address | bytes | unit                                     |
| ----------------- | ------- | ----- | ---------------------------------------- |
| Torque Enable     | 512     | 1     | 0 / 1                                    |
| Profile Velocity  | 560     | 4     | 0.01 rev/min                             |
| Goal Position     | 564     | 4     | 1,003,846 pulses / rev, 0 = centre, signed |
| Present Velocity  | 576     | 4     | 0.01 rev/min, signed                     |
| Present Position  | 580     | 4     | 1,003,846 pulses / rev, signed           |

Joint i of the robot is servo ID i. Every SDK failure becomes a `BackendError` naming the ID.
"""

from __future__ import annotations

import fcntl
import math
import os

import dynamixel_sdk as sdk
import serial

from controllers.hardware import N_JOINTS, BackendError

ADDR_MODEL_NUMBER = 0
ADDR_TORQUE_ENABLE = 512
ADDR_PROFILE_VELOCITY = 560
ADDR_GOAL_POSITION = 564
ADDR_PRESENT_VELOCITY = 576
ADDR_PRESENT_POSITION = 580
PULSES_PER_REV = 1_003_846
CENTER_PULSE = 0
VELOCITY_UNIT_RAD_S = 0.01 * 2.0 * math.pi / 60.0
MODEL_PH54_100, MODEL_PH54_200 = 2010, 2020
SERVO_IDS = tuple(range(1, N_JOINTS + 1))


def rad_to_pulse(q_rad: float) -> int:
    return CENTER_PULSE + round(q_rad * PULSES_PER_REV / (2.0 * math.pi))


def pulse_to_rad(pulse: int) -> float:
    return (pulse - CENTER_PULSE) * 2.0 * math.pi / PULSES_PER_REV


def _signed32(value: int) -> int:
    return value - (1 << 32) if value & 0x80000000 else value


class DynamixelBus:
    """Open the bus, check every servo answers, then write goals and read states in groups."""

    def __init__(
        self,
        url: str,
        baud: int = 1_000_000,
        ids: tuple[int, ...] = SERVO_IDS,
        attempts: int = 3,
    ):
        self.url = url
        self.baud = baud
        self.ids = ids
        self.port: sdk.PortHandler | None = None
        self.packet = sdk.PacketHandler(2.0)
        self.comm_errors = 0  # transactions that had to be repeated or failed
        self.attempts = attempts  # per transaction, on a timeout or a corrupt reply
        # the SDK opens its port non-blocking and polls it in a loop; a short blocking read
        # lets it sleep in select() instead of spinning a core while a reply is on its way
        self.read_block_s = 0.002

    def open(self) -> None:
        if not os.path.exists(self.url):
            raise BackendError(f"Dynamixel port {self.url} does not exist")
        port = sdk.PortHandler(self.url)
        if port.getCFlagBaud(self.baud) <= 0:
            raise BackendError(f"baud rate {self.baud} is not a Dynamixel rate")
        port.baudrate = self.baud
        try:
            port.openPort()
            fcntl.flock(port.ser.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            port.ser.timeout = self.read_block_s
        except BlockingIOError as exc:
            port.closePort()
            busy = f"Dynamixel port {self.url} is busy (held by another process)"
            raise BackendError(busy) from exc
        except (serial.SerialException, OSError) as exc:
            raise BackendError(f"cannot open Dynamixel port {self.url}: {exc}") from exc
        self.port = port
        for dxl_id in self.ids:
            _, result, error = self.packet.ping(port, dxl_id)
            if result != sdk.COMM_SUCCESS or error:
                self.close()
                raise BackendError(
                    f"Dynamixel ID {dxl_id} does not answer on {self.url} at {self.baud} baud "
                    f"({self.packet.getTxRxResult(result)})"
                )

    def close(self) -> None:
        if self.port is not None and self.port.is_open:
            self.port.closePort()
        self.port = None

    def _retry(self, call):
        """Run an SDK transaction, again on a timeout or a corrupt reply (at most `attempts`).

        Each attempt flushes the port first (the SDK does), and every transaction here is
        idempotent, so a late reply to an earlier attempt carries the same data.
        """
        for attempt in range(self.attempts):
            out = call()
            result = out if isinstance(out, int) else out[-2 if len(out) == 3 else 0]
            if (
                result not in (sdk.COMM_RX_TIMEOUT, sdk.COMM_RX_CORRUPT)
                or attempt == self.attempts - 1
            ):
                return out
            self.comm_errors += 1
        return out

    def _check(self, dxl_id: int, result: int, error: int, what: str) -> None:
        if result != sdk.COMM_SUCCESS or error:
            self.comm_errors += 1
            detail = (
                self.packet.getTxRxResult(result)
                if result != sdk.COMM_SUCCESS
                else self.packet.getRxPacketError(error)
            )
            raise BackendError(f"Dynamixel ID {dxl_id}: {what} failed ({detail})")

    def torque_enabled(self) -> tuple[bool, ...]:
        """Torque Enable of every servo, in ID order."""
        out = []
        for dxl_id in self.ids:
            value, result, error = self._retry(
                lambda i=dxl_id: self.packet.read1ByteTxRx(self.port, i, ADDR_TORQUE_ENABLE)
            )
            self._check(dxl_id, result, error, "torque read")
            out.append(bool(value))
        return tuple(out)

    def set_torque(self, on: bool) -> None:
        for dxl_id in self.ids:
            result, error = self._retry(
                lambda i=dxl_id: self.packet.write1ByteTxRx(
                    self.port, i, ADDR_TORQUE_ENABLE, int(on)
                )
            )
            self._check(dxl_id, result, error, "torque enable")

    def set_profile_velocity(self, speed_rad_s: float) -> None:
        units = max(1, round(speed_rad_s / VELOCITY_UNIT_RAD_S))
        for dxl_id in self.ids:
            result, error = self._retry(
                lambda i=dxl_id: self.packet.write4ByteTxRx(
                    self.port, i, ADDR_PROFILE_VELOCITY, units
                )
            )
            self._check(dxl_id, result, error, "profile velocity")

    def write_goals(self, q_rad: tuple[float, ...]) -> None:
        """Goal positions [rad]: one acknowledged write per servo."""
        for dxl_id, q in zip(self.ids, q_rad, strict=True):
            pulse = rad_to_pulse(q) & 0xFFFFFFFF
            result, error = self._retry(
                lambda i=dxl_id, p=pulse: self.packet.write4ByteTxRx(
                    self.port, i, ADDR_GOAL_POSITION, p
                )
            )
            self._check(dxl_id, result, error, "goal position")

    def read_state(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Present positions [rad] and velocities [rad/s] of all servos, in ID order."""
        group = sdk.GroupSyncRead(self.port, self.packet, ADDR_PRESENT_VELOCITY, 8)
        for dxl_id in self.ids:
            group.addParam(dxl_id)
        result = self._retry(group.txRxPacket)
        if result != sdk.COMM_SUCCESS:
            self.comm_errors += 1
            raise BackendError(f"Dynamixel state read failed ({self.packet.getTxRxResult(result)})")
        pos, vel = [], []
        for dxl_id in self.ids:
            if not group.isAvailable(dxl_id, ADDR_PRESENT_VELOCITY, 8):
                self.comm_errors += 1
                raise BackendError(f"Dynamixel ID {dxl_id}: no state in the sync read")
            v = _signed32(group.getData(dxl_id, ADDR_PRESENT_VELOCITY, 4))
            p = _signed32(group.getData(dxl_id, ADDR_PRESENT_POSITION, 4))
            vel.append(v * VELOCITY_UNIT_RAD_S)
            pos.append(pulse_to_rad(p))
        return tuple(pos), tuple(vel)
