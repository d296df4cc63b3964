"""The firmware twin: an emulated Arduino speaking docs/protocol.md on a pseudo-terminal.

It runs lock-step with the host: `run_period()` takes the host's frames of this control period
from the pty, advances the arm servos of `DynamixelTwin` by one period, runs the firmware's
1 ms loop at every physics step (the lab's gap PID kp 40, ki 10: error in mm from the range
sensor, output in % of the lift motor's duty, 100 % being the lead screw's 20 mm/s, so kp acts
as 8 1/s on the lift; the wheel loop; the watchdog), steps the `Twin`'s physics, and writes one
TELEMETRY frame. Departures from the real board: the 1 ms loop runs at the physics step (4 ms
by default); the servos' set-points and the wheels' set-point slew (40 rad/s^2) move once per
control period, as their goals arrive (and as in the in-process twin); the wheel PI loop is
MuJoCo's `intvelocity` actuator (kp on the integrated set-point error is the PI's integral
term, kv its proportional term).

Watchdog: when no valid host frame has arrived for `watchdog_s` (40 ms) the firmware brakes the
wheels (set-points ramped to zero at 200 rad/s^2) until the next valid COMMAND (a HEARTBEAT
does not restart them), keeps both arrays in the mode they are in (link loss never releases a
foot) and forgets the host's sequence numbers (it may have restarted), as `ara::HostLink` on the
board does. A COMMAND out of range, or releasing both arrays, is refused and acted on in no
way. Faults on the wire (`WireFaults`) are applied to whole
frames at this end, seeded, so a faulty run is as reproducible as a clean one.
"""

from __future__ import annotations

import os
import select
import tempfile
import termios
import time
import tty
from collections import deque
from dataclasses import dataclass

import mujoco
import numpy as np

from ara_sim.dynamixel_twin import DynamixelTwin
from ara_sim.twin import Twin
from controllers.hardware import FEET, WHEELS, MagnetMode
from controllers.serial_framing import DELIMITER, FrameDecoder, encode_frame
from controllers.serial_messages import (
    HOST_TO_ARDUINO,
    Fault,
    MsgType,
    Telemetry,
    WheelCommand,
)
from scenes.world import ROBOT_PREFIX

Window = tuple[float, float]  # [start, end) in sim seconds


@dataclass(frozen=True)
class WireFaults:
    """Seeded faults between host and firmware (probabilities per byte / per frame)."""

    corrupt_byte_p: float = 0.0  # each byte replaced by a different random byte
    drop_frame_p: float = 0.0  # each frame lost whole
    down: tuple[Window, ...] = ()  # the wire carries nothing (cable fault)
    unplug: tuple[Window, ...] = ()  # the port vanishes (USB unplugged), then reappears
    garbage: tuple[Window, ...] = ()  # random bytes injected in both directions
    quiet: tuple[Window, ...] = ()  # only the firmware's replies are lost (commands still arrive)
    garbage_bytes: int = 64  # per direction per control period, inside a garbage window
    seed: int = 0


@dataclass(frozen=True)
class FirmwareConfig:
    baud: int = 1_000_000
    watchdog_s: float = 0.04  # two missed COMMANDs
    gap_kp_pct_per_mm: float = 40.0  # lab PID: % duty per mm of gap error (8 1/s at 20 mm/s)
    gap_ki_pct_per_mm_s: float = 10.0  # % duty per mm s
    stopped_rad_s: float = 0.05  # wheel speed counted as stopped
    brake_rad_s2: float = 200.0  # watchdog stop: set-point ramp (the driving slew is 40)
    rx_wait_s: float = 0.1  # wall time to wait for the host's frame of a period


def _inside(t: float, windows: tuple[Window, ...]) -> bool:
    return any(a <= t < b for a, b in windows)


class FirmwareTwin:
    """The Arduino of `twin`, behind a pty whose stable path (a symlink) is `path`."""

    def __init__(
        self,
        twin: Twin,
        servos: DynamixelTwin,
        steps_per_period: int,
        config: FirmwareConfig | None = None,
        faults: WireFaults | None = None,
        gap_noise_m: float = 0.0,
        seed: int = 0,
    ):
        self.twin, self.servos, self.steps = twin, servos, steps_per_period
        self.config = config or FirmwareConfig()
        self.faults = faults or WireFaults()
        self.gap_noise_m = gap_noise_m
        self._noise = np.random.default_rng([seed, 0xB4C])
        self._wire = np.random.default_rng([self.faults.seed, 0xFA17])
        self._dir = tempfile.mkdtemp(prefix="ara-fw-")
        self.path = os.path.join(self._dir, "ttyARA0")
        self.decoder = FrameDecoder(HOST_TO_ARDUINO)
        self.modes = list(twin.modes)
        self.wheel_target = np.zeros(len(WHEELS))
        self.tripped = True  # wheels are not driven before the first host frame
        self.last_rx_s = twin.time_s
        self.ack_seq = 0
        self.watchdog_stops_ms: list[float] = []
        self.acted: deque[tuple[int, bytes]] = deque(maxlen=20_000)
        self.sent: deque[tuple[int, bytes, bool]] = deque(maxlen=20_000)  # seq, body, damaged
        self.corrupted_in = 0
        self.bad_values = 0  # CRC-valid commands with out-of-range fields (rejected)
        self.dropped_in = 0
        self._tx_seq = 0
        self._stop_pending = False
        self._running = False  # set by the first run_period()
        self._boot_body: bytes | None = None
        self._trip_speed = np.zeros(len(WHEELS))
        self._stopped = np.zeros(len(WHEELS), bool)
        self._gap_int = np.zeros(2)
        self._master: int | None = None
        self._slave: int | None = None
        self._rx = bytearray()
        self._bad_since_telemetry = False
        self._lookup()
        self._plug()

    # ------------------------------------------------------------------ port
    def _plug(self) -> None:
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        attrs = termios.tcgetattr(self._slave)
        attrs[4] = attrs[5] = termios.B1000000
        termios.tcsetattr(self._slave, termios.TCSANOW, attrs)
        os.symlink(os.ttyname(self._slave), self.path + ".new")
        os.replace(self.path + ".new", self.path)
        self._rx.clear()

    def _unplug(self) -> None:
        if self._master is None:
            return
        os.unlink(self.path)
        os.close(self._master)
        os.close(self._slave)
        self._master = self._slave = None

    def close(self) -> None:
        self._unplug()
        os.rmdir(self._dir)

    def _baud_matches(self) -> bool:
        speed = termios.tcgetattr(self._master)[4]
        return speed == getattr(termios, f"B{self.config.baud}")

    def _read_host(self, wait_s: float) -> list[bytes]:
        """Whole frames the host sent (waiting up to `wait_s` wall seconds for one)."""
        deadline = time.monotonic() + wait_s
        while DELIMITER not in self._rx:
            left = deadline - time.monotonic()
            ready, _, _ = select.select([self._master], [], [], max(left, 0.0))
            if not ready:
                break
            try:
                self._rx += os.read(self._master, 4096)
            except OSError:
                break
        while True:  # take whatever else is already there, without waiting
            ready, _, _ = select.select([self._master], [], [], 0.0)
            if not ready:
                break
            try:
                self._rx += os.read(self._master, 4096)
            except OSError:
                break
        *frames, rest = bytes(self._rx).split(DELIMITER)
        self._rx = bytearray(rest)
        return [f + DELIMITER for f in frames]

    def _damage(self, frame: bytes) -> tuple[bytes | None, bool]:
        """Apply the per-frame faults: (bytes to deliver or None, whether they were altered)."""
        f = self.faults
        if not self._running:  # the start-up handshake is never faulted (its length varies)
            return frame, False
        if f.drop_frame_p and self._wire.random() < f.drop_frame_p:
            return None, True
        if not f.corrupt_byte_p:
            return frame, False
        hits = self._wire.random(len(frame)) < f.corrupt_byte_p
        if not hits.any():
            return frame, False
        out = bytearray(frame)
        for i in np.flatnonzero(hits):
            out[i] = (out[i] + int(self._wire.integers(1, 256))) % 256
        return bytes(out), True

    def _garbage(self) -> bytes:
        return self._wire.integers(0, 256, self.faults.garbage_bytes, dtype=np.uint8).tobytes()

    # ------------------------------------------------------------------ host frames
    def _receive(self, wait_s: float) -> int:
        """Decode and act on the host's frames; return how many valid ones arrived."""
        now = self.twin.time_s
        raw = self._read_host(wait_s)
        if not self._baud_matches():
            raw = [bytes(((b << 1) | 1) & 0xFF for b in r) for r in raw]  # framing errors
        if _inside(now, self.faults.down):
            return 0
        if _inside(now, self.faults.garbage):
            raw = [self._garbage()] + raw
        valid = 0
        bad_before = self.decoder.bad_frames
        for frame in raw:
            delivered, damaged = self._damage(frame)
            if delivered is None:
                self.dropped_in += 1
                continue
            self.corrupted_in += int(damaged)
            for msg in self.decoder.feed(delivered):
                if msg.msg_type == MsgType.COMMAND:
                    try:
                        command = WheelCommand.unpack(msg.body)
                    except ValueError:
                        self.bad_values += 1
                        continue
                    self.wheel_target = np.asarray(command.wheel_speed_rad_s, float)
                    self.modes = list(command.magnet_modes)
                    self.acted.append((msg.seq, msg.body))
                    self.tripped = False  # only a COMMAND drives the wheels again
                valid += 1
                self.ack_seq = msg.seq
                self.last_rx_s = now
        self._bad_since_telemetry |= self.decoder.bad_frames > bad_before
        return valid

    def serve_idle(self, wait_s: float = 0.02) -> None:
        """Answer a host HEARTBEAT at once with TELEMETRY (start-up handshake, no physics).

        The first answer's sensor readings (their noise drawn once) are repeated for every
        later heartbeat, so the noise sequence does not depend on how many the host sent.
        """
        if self._master is None:
            return
        if self._receive(wait_s):
            if self._boot_body is None:
                self._boot_body = self.telemetry(noise=True).pack()
            self._send_telemetry(self._boot_body)

    # ------------------------------------------------------------------ the period
    def run_period(self) -> None:
        """One control period: host frames in, firmware loop + physics, telemetry out."""
        self._running = True
        now = self.twin.time_s
        if self._master is not None and _inside(now, self.faults.unplug):
            self._unplug()
        elif self._master is None and not _inside(now, self.faults.unplug):
            self._plug()
        if self._master is not None:
            self._receive(self.config.rx_wait_s)
        tw = self.twin
        # the servos' profile generators and the wheel set-point slew advance once per period,
        # as their goals arrive
        period = self.steps * tw.model.opt.timestep
        tw.data.ctrl[tw.joint_act] = self.servos.step(period)
        if not self.tripped:
            wheels = tw.data.ctrl[tw.wheel_act]
            max_dw = tw.low_level.wheel_accel_rad_s2 * period
            tw.data.ctrl[tw.wheel_act] = wheels + np.clip(
                self.wheel_target - wheels, -max_dw, max_dw
            )
        for _ in range(self.steps):
            self._firmware_step()
        d = self.twin.data
        self.servos.publish(d.qpos[self.twin.joint_qadr], d.qvel[self.twin.joint_vadr])
        if self._master is not None:
            self._send_telemetry(self.telemetry(noise=True).pack())

    def _firmware_step(self) -> None:
        tw, m, d, cfg = self.twin, self.twin.model, self.twin.data, self.config
        dt = m.opt.timestep
        since = tw.time_s - self.last_rx_s
        speed = d.qvel[self._wheel_vadr]
        if not self.tripped and since > cfg.watchdog_s:
            self.tripped = True
            self._stop_pending = True
            self._trip_speed = speed.copy()
            self._stopped = np.zeros(len(speed), bool)
            self.wheel_target[:] = 0.0
            self.decoder.resync()  # the host may have restarted: forget its sequence numbers
        if self._stop_pending:
            # a wheel has stopped once it is below the threshold or has passed through zero
            self._stopped |= (np.abs(speed) < cfg.stopped_rad_s) | (speed * self._trip_speed < 0)
            if self._stopped.all():
                self.watchdog_stops_ms.append(since * 1000.0)
                self._stop_pending = False
        if self.tripped:  # the brake ramps at every step; driving slews once per period
            wheels = d.ctrl[tw.wheel_act]
            max_dw = cfg.brake_rad_s2 * dt
            d.ctrl[tw.wheel_act] = wheels + np.clip(-wheels, -max_dw, max_dw)
        for k in range(2):
            self._lift_step(k, dt)
        tw.modes = list(self.modes)
        tw.magnets.update(d)
        mujoco.mj_step(m, d)

    def _lift_step(self, k: int, dt: float) -> None:
        """The lift of array k: gap PID in untouched mode, else position to the mode's height."""
        tw, ll, cfg = self.twin, self.twin.low_level, self.config
        eq = tw.lift_eq[k]
        z = tw.model.eq_data[eq, 0]
        nominal = ll.lift_height(self.modes[k])
        v_max = ll.lift_speed_m_s
        gap = tw.measured_gap(k)
        if self.modes[k] is MagnetMode.UNTOUCHED and 0.0 <= gap < 0.01 and abs(z - nominal) < 0.003:
            # the lab's PID: error in mm, output in % of the L298N's duty (100 % = v_max)
            error_mm = (ll.lift_untouched_m - gap) * 1000.0
            self._gap_int[k] += error_mm * dt
            duty = cfg.gap_kp_pct_per_mm * error_mm + cfg.gap_ki_pct_per_mm_s * self._gap_int[k]
            if abs(duty) > 100.0:  # saturated: do not wind up
                self._gap_int[k] -= error_mm * dt
                duty = float(np.sign(duty)) * 100.0
            z_new = z + duty / 100.0 * v_max * dt
        else:
            self._gap_int[k] = 0.0
            z_new = z + float(np.clip(nominal - z, -v_max * dt, v_max * dt))
        tw.model.eq_data[eq, 0] = min(max(z_new, tw.lift_range[0]), tw.lift_range[1])

    # ------------------------------------------------------------------ telemetry
    def _lookup(self) -> None:
        m, p = self.twin.model, ROBOT_PREFIX

        def adr(name: str) -> int:
            return int(m.sensor_adr[m.sensor(f"{p}{name}").id])

        self._adr = {
            "enc": [adr(f"{w}_wheel_enc") for w in WHEELS],
            "wvel": [adr(f"{w}_wheel_vel") for w in WHEELS],
            "quat": [adr(f"{f}_imu_quat") for f in FEET],
            "gyro": [adr(f"{f}_imu_gyro") for f in FEET],
            "acc": [adr(f"{f}_imu_accel") for f in FEET],
            "force": [adr(f"{f}_array_force") for f in FEET],
        }
        joints = [m.joint(f"{p}{w}_wheel").id for w in WHEELS]
        self._wheel_qadr = np.array([m.jnt_qposadr[j] for j in joints])
        self._wheel_vadr = np.array([m.jnt_dofadr[j] for j in joints])

    def telemetry(self, noise: bool) -> Telemetry:
        tw, a = self.twin, self._adr
        sd = tw.data.sensordata
        gaps, forces = [], []
        for k in range(2):
            gap = tw.measured_gap(k)
            if np.isfinite(gap) and noise:
                gap += float(self._noise.normal(0.0, self.gap_noise_m))
            gaps.append(gap if np.isfinite(gap) else float("nan"))
            f = a["force"][k]
            forces.append(float(np.linalg.norm(sd[f + 1 : f + 4])) if sd[f] > 0 else 0.0)
        faults = Fault(0)
        if self.tripped:
            faults |= Fault.WATCHDOG
        if not all(np.isfinite(gaps)):
            faults |= Fault.GAP_SENSOR
        if self._bad_since_telemetry:
            faults |= Fault.BAD_FRAME
        self._bad_since_telemetry = False
        return Telemetry(
            firmware_time_us=round(tw.time_s * 1e6),
            ack_seq=self.ack_seq,
            wheel_angle_rad=tuple(float(sd[i]) for i in a["enc"]),
            wheel_speed_rad_s=tuple(float(sd[i]) for i in a["wvel"]),
            gap_m=(gaps[0], gaps[1]),
            contact_force_n=(forces[0], forces[1]),
            magnet_modes=(self.modes[0], self.modes[1]),
            faults=faults,
            imu_quat_wxyz=tuple(float(v) for k in range(2) for v in sd[a["quat"][k] :][:4]),
            imu_gyro_rad_s=tuple(float(v) for k in range(2) for v in sd[a["gyro"][k] :][:3]),
            imu_accel_m_s2=tuple(float(v) for k in range(2) for v in sd[a["acc"][k] :][:3]),
        )

    def _send_telemetry(self, body: bytes) -> None:
        now = self.twin.time_s
        seq = self._tx_seq
        self._tx_seq = (seq + 1) % 256
        frame = encode_frame(MsgType.TELEMETRY, seq, body)
        if _inside(now, self.faults.down) or _inside(now, self.faults.quiet):
            self.sent.append((seq, body, True))
            return
        out, damaged = self._damage(frame)
        self.sent.append((seq, body, damaged))
        out = out or b""
        if _inside(now, self.faults.garbage):
            out = self._garbage() + out
        if not self._baud_matches():
            out = bytes(((b << 1) | 1) & 0xFF for b in out)
        if out:
            try:
                os.write(self._master, out)
            except OSError:
                return
