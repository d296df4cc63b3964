"""An emulated Dynamixel Protocol 2.0 bus: servos 1-6 of the arm on a pseudo-terminal.

A service thread answers instruction packets on the pty's master side exactly as X-series
servos do: header FF FF FD 00, ID, length, instruction, parameters, CRC-16 (polynomial 0x8005,
initial 0, not reflected: the ROBOTIS CRC) and byte stuffing (FF FF FD -> FF FF FD FD). It
implements PING, READ, WRITE, SYNC READ and SYNC WRITE; an unknown instruction gets a status
with the instruction error (0x02), a bad CRC the CRC error (0x03), a write outside the writable
entries the access error (0x07). The servos are Dynamixel-P PH54 (model numbers 2010 and 2020).
The control table (see controllers.dynamixel_bus) is shared,
under a lock, with the physics: `step(dt)` moves each powered servo's set-point toward its goal at
its profile velocity, `publish()` writes present position and velocity back.
"""

from __future__ import annotations

import math
import os
import select
import threading

import numpy as np

from controllers.dynamixel_bus import (
    ADDR_GOAL_POSITION,
    ADDR_PRESENT_POSITION,
    ADDR_PRESENT_VELOCITY,
    ADDR_PROFILE_VELOCITY,
    ADDR_TORQUE_ENABLE,
    MODEL_PH54_100,
    MODEL_PH54_200,
    SERVO_IDS,
    VELOCITY_UNIT_RAD_S,
    pulse_to_rad,
    rad_to_pulse,
)

HEADER = b"\xff\xff\xfd\x00"
BROADCAST = 0xFE
PING, READ, WRITE, STATUS, SYNC_READ, SYNC_WRITE = 0x01, 0x02, 0x03, 0x55, 0x82, 0x83
ERR_INSTRUCTION, ERR_CRC, ERR_ACCESS = 0x02, 0x03, 0x07
FIRMWARE_VERSION = 6
MODELS = {1: MODEL_PH54_100, 2: MODEL_PH54_200, 3: MODEL_PH54_100, 4: MODEL_PH54_100,
          5: MODEL_PH54_200, 6: MODEL_PH54_100}  # fmt: skip
TABLE_BYTES = 1024
WRITABLE = set(range(ADDR_TORQUE_ENABLE, ADDR_TORQUE_ENABLE + 4)) | set(
    range(ADDR_PROFILE_VELOCITY, ADDR_GOAL_POSITION + 4)
)


def dxl_crc(data: bytes) -> int:
    """The ROBOTIS CRC-16: polynomial 0x8005, initial 0, no reflection, no final XOR."""
    crc = 0
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else (crc << 1)
            crc &= 0xFFFF
    return crc


def stuff(body: bytes) -> bytes:
    out = bytearray()
    for b in body:
        out.append(b)
        if b == 0xFD and out[-3:] == b"\xff\xff\xfd" and len(out) >= 3:
            out.append(0xFD)
    return bytes(out)


def unstuff(body: bytes) -> bytes:
    out = bytearray()
    i = 0
    while i < len(body):
        out.append(body[i])
        if body[i] == 0xFD and out[-3:] == b"\xff\xff\xfd" and body[i + 1 : i + 2] == b"\xfd":
            i += 1
        i += 1
    return bytes(out)


def packet(dxl_id: int, instruction: int, params: bytes) -> bytes:
    """A Protocol 2.0 packet (instruction or status) with stuffing and CRC."""
    body = stuff(bytes((instruction,)) + params)
    head = HEADER + bytes((dxl_id,)) + (len(body) + 2).to_bytes(2, "little")
    crc = dxl_crc(head + body)
    return head + body + crc.to_bytes(2, "little")


class DynamixelTwin:
    """Servos 1-6 behind a pty: `path` is the slave device the host opens."""

    def __init__(
        self,
        q0_rad: np.ndarray,
        present_rad: np.ndarray | None = None,
        torque_on: bool = False,
    ):
        """Servos with goal and set-point `q0_rad`, at `present_rad` (default: the goal).

        `torque_on=True` models servos that are already powered and holding their goal (the
        twin's arm after it settled in its home pose).
        """
        self.table = {i: bytearray(TABLE_BYTES) for i in SERVO_IDS}
        for i, q in zip(SERVO_IDS, q0_rad, strict=True):
            t = self.table[i]
            t[0:2] = MODELS[i].to_bytes(2, "little")
            t[6] = FIRMWARE_VERSION
            t[7] = i
            t[ADDR_TORQUE_ENABLE] = int(torque_on)
            t[ADDR_GOAL_POSITION : ADDR_GOAL_POSITION + 4] = _u32(rad_to_pulse(q))
        self.setpoint = np.asarray(q0_rad, float).copy()
        self.lock = threading.Lock()
        present = self.setpoint if present_rad is None else np.asarray(present_rad, float)
        self.publish(present, np.zeros_like(self.setpoint))
        self.crc_errors = 0
        self.packets = 0
        self._master, slave = os.openpty()
        self.path = os.ttyname(slave)
        self._slave = slave  # kept open so the pty survives the host's open/close
        self._buf = bytearray()
        self._stop_r, self._stop_w = os.pipe()
        self._thread = threading.Thread(target=self._serve, name="dynamixel-twin", daemon=True)
        self._thread.start()

    def close(self) -> None:
        if self._thread.is_alive():
            os.write(self._stop_w, b"x")
            self._thread.join(timeout=2.0)
        for fd in (self._master, self._slave, self._stop_r, self._stop_w):
            os.close(fd)

    # ------------------------------------------------------------------ physics side
    def step(self, dt: float) -> np.ndarray:
        """Advance each powered servo's profile by `dt` [s]; return the set-points [rad]."""
        with self.lock:
            for k, i in enumerate(SERVO_IDS):
                t = self.table[i]
                if not t[ADDR_TORQUE_ENABLE]:
                    continue
                goal = pulse_to_rad(_s32(t[ADDR_GOAL_POSITION : ADDR_GOAL_POSITION + 4]))
                speed = _s32(t[ADDR_PROFILE_VELOCITY : ADDR_PROFILE_VELOCITY + 4])
                max_dq = speed * VELOCITY_UNIT_RAD_S * dt if speed > 0 else math.inf
                self.setpoint[k] += float(np.clip(goal - self.setpoint[k], -max_dq, max_dq))
            return self.setpoint.copy()

    def goals(self) -> np.ndarray:
        """The six goal positions [rad] in the control tables (what the host last wrote)."""
        with self.lock:
            return np.array(
                [
                    pulse_to_rad(_s32(self.table[i][ADDR_GOAL_POSITION : ADDR_GOAL_POSITION + 4]))
                    for i in SERVO_IDS
                ]
            )

    def publish(self, q_rad: np.ndarray, qd_rad_s: np.ndarray) -> None:
        """Write the joints' present position and velocity into the control table."""
        with self.lock:
            for k, i in enumerate(SERVO_IDS):
                t = self.table[i]
                vel = round(float(qd_rad_s[k]) / VELOCITY_UNIT_RAD_S)
                t[ADDR_PRESENT_VELOCITY : ADDR_PRESENT_VELOCITY + 4] = _u32(vel)
                t[ADDR_PRESENT_POSITION : ADDR_PRESENT_POSITION + 4] = _u32(rad_to_pulse(q_rad[k]))

    # ------------------------------------------------------------------ bus side
    def _serve(self) -> None:
        while True:
            ready, _, _ = select.select([self._master, self._stop_r], [], [], 1.0)
            if self._stop_r in ready:
                return
            if self._master in ready:
                try:
                    self._buf += os.read(self._master, 4096)
                except OSError:
                    continue
                for reply in self._parse():
                    os.write(self._master, reply)

    def _parse(self) -> list[bytes]:
        replies = []
        while True:
            start = self._buf.find(HEADER)
            if start < 0:
                del self._buf[: max(len(self._buf) - 3, 0)]
                return replies
            del self._buf[:start]
            if len(self._buf) < 7:
                return replies
            length = int.from_bytes(self._buf[5:7], "little")
            if len(self._buf) < 7 + length:
                return replies
            raw = bytes(self._buf[: 7 + length])
            del self._buf[: 7 + length]
            dxl_id = raw[4]
            self.packets += 1
            if length < 3 or dxl_crc(raw[:-2]) != int.from_bytes(raw[-2:], "little"):
                self.crc_errors += 1
                if dxl_id in self.table:
                    replies.append(packet(dxl_id, STATUS, bytes((ERR_CRC,))))
                continue
            body = unstuff(raw[7:-2])
            with self.lock:
                replies.extend(self._execute(dxl_id, body[0], body[1:]))

    def _execute(self, dxl_id: int, inst: int, p: bytes) -> list[bytes]:
        ids = [dxl_id] if dxl_id in self.table else (list(SERVO_IDS) if dxl_id == BROADCAST else [])
        if inst == PING:
            return [
                packet(
                    i,
                    STATUS,
                    b"\x00" + MODELS[i].to_bytes(2, "little") + bytes((FIRMWARE_VERSION,)),
                )
                for i in ids
            ]
        if inst == READ and len(p) == 4 and dxl_id in self.table:
            addr, n = int.from_bytes(p[0:2], "little"), int.from_bytes(p[2:4], "little")
            return [packet(dxl_id, STATUS, b"\x00" + bytes(self.table[dxl_id][addr : addr + n]))]
        if inst == WRITE and len(p) >= 3:
            addr, data = int.from_bytes(p[0:2], "little"), p[2:]
            ok = all(a in WRITABLE for a in range(addr, addr + len(data)))
            for i in ids:
                if ok:
                    self.table[i][addr : addr + len(data)] = data
            status = bytes((0 if ok else ERR_ACCESS,))
            return [packet(i, STATUS, status) for i in ids if i == dxl_id]
        if inst == SYNC_READ and len(p) >= 4 and dxl_id == BROADCAST:
            addr, n = int.from_bytes(p[0:2], "little"), int.from_bytes(p[2:4], "little")
            return [
                packet(i, STATUS, b"\x00" + bytes(self.table[i][addr : addr + n]))
                for i in p[4:]
                if i in self.table
            ]
        if inst == SYNC_WRITE and len(p) >= 4 and dxl_id == BROADCAST:
            addr, n = int.from_bytes(p[0:2], "little"), int.from_bytes(p[2:4], "little")
            if not all(a in WRITABLE for a in range(addr, addr + n)):
                return []
            for j in range(4, len(p) - n, n + 1):
                if p[j] in self.table:
                    self.table[p[j]][addr : addr + n] = p[j + 1 : j + 1 + n]
            return []
        return [packet(dxl_id, STATUS, bytes((ERR_INSTRUCTION,)))] if dxl_id in self.table else []


def _u32(value: int) -> bytes:
    return (value & 0xFFFFFFFF).to_bytes(4, "little")


def _s32(data: bytes | bytearray) -> int:
    v = int.from_bytes(data, "little")
    return v - (1 << 32) if v & 0x80000000 else v
