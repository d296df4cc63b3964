"""`SerialTwinBackend`: the robot's own serial backend wired to the firmware twin over ptys.

The host side is `controllers.serial_robot.RobotBackend`, unchanged from the real robot: it
opens the firmware twin's Arduino pty and the Dynamixel twin's bus pty by path, speaks the wire
protocols, and paces each control period with the firmware twin's `run_period` (lock-step, so
a run is as deterministic as the in-process twin). Its clock is the twin's simulated time and
its camera is the twin's rendered depth camera, fed in-process (on the robot the camera is a
separate USB device). The physics, camera and safety monitor are those of `SimBackend`, built
the same way from the same `SimConfig`, so scoring is identical.
"""

from __future__ import annotations

import threading

import numpy as np

from ara_sim.dynamixel_twin import DynamixelTwin
from ara_sim.firmware_twin import FirmwareConfig, FirmwareTwin, WireFaults
from ara_sim.sim_backend import SimBackend, SimConfig
from controllers.hardware import BackendError, Command, DepthFrame, Observation
from controllers.link_arduino import LinkConfig
from controllers.serial_robot import RobotBackend, RobotConfig
from scenes.world import SceneSpec

# wall time the host waits for a period's telemetry: generous, since in lock-step the frame is
# already written when the host reads (the wait is spent only on frames a fault dropped)
TELEMETRY_WAIT_S = 0.1
# the twin's servo bus is lossless: an SDK timeout (34 ms) can only mean the servo thread was not
# scheduled in time (a loaded machine); every transaction is idempotent, so it is simply retried
DYNAMIXEL_ATTEMPTS = 20


class SerialTwinBackend:
    """A `Backend` whose every tick crosses two serial links to the twin (see module doc)."""

    def __init__(
        self,
        spec: SceneSpec,
        config: SimConfig | None = None,
        faults: WireFaults | None = None,
        firmware: FirmwareConfig | None = None,
        link: LinkConfig | None = None,
    ):
        self.sim = SimBackend(spec, config)
        self.config = self.sim.config
        self.control_period_s = self.config.control_period_s
        self.faults = faults or WireFaults()
        self.firmware_config = firmware or FirmwareConfig()
        self.link_config = link or LinkConfig()
        self.servos: DynamixelTwin | None = None
        self.firmware: FirmwareTwin | None = None
        self.host: RobotBackend | None = None
        self._next_frame_s = 0.0

    @property
    def twin(self):
        return self.sim.twin

    @property
    def safety(self):
        return self.sim.safety

    @property
    def camera(self):
        """The twin's depth camera (scenarios may perturb it, e.g. its extrinsics)."""
        return self.sim.camera

    # ------------------------------------------------------------------ lifecycle
    def configure(self) -> None:
        self.sim.configure()
        tw = self.twin
        try:
            # powered servos holding the home pose the twin settled in (as SimBackend's arm)
            self.servos = DynamixelTwin(
                tw.data.ctrl[tw.joint_act].copy(), tw.data.qpos[tw.joint_qadr].copy(), True
            )
            self.firmware = FirmwareTwin(
                tw,
                self.servos,
                round(self.control_period_s / tw.model.opt.timestep),
                self.firmware_config,
                self.faults,
                gap_noise_m=self.config.gap_noise_m,
                seed=self.config.seed,
            )
            link = LinkConfig(
                **{**self.link_config.__dict__, "url": self.firmware.path},
            )
            self.host = RobotBackend(
                RobotConfig(
                    link=link,
                    dynamixel_url=self.servos.path,
                    control_period_s=self.control_period_s,
                    telemetry_wait_s=TELEMETRY_WAIT_S,
                    dynamixel_attempts=DYNAMIXEL_ATTEMPTS,
                ),
                clock=lambda: self.twin.time_s,
                pace=self.firmware.run_period,
                camera=self._frame if self.sim.camera is not None else None,
            )
            self._handshake()
        except BaseException:
            self.close()
            raise

    def _handshake(self) -> None:
        """Run the host's configure() while the firmware answers its start-up heartbeats."""
        stop = threading.Event()

        def answer() -> None:
            while not stop.is_set():
                self.firmware.serve_idle(0.02)

        helper = threading.Thread(target=answer, name="firmware-handshake", daemon=True)
        helper.start()
        try:
            self.host.configure()
        finally:
            stop.set()
            helper.join(timeout=2.0)

    def activate(self) -> None:
        if self.host is None:
            raise BackendError("activate() before configure()")
        self.host.activate()
        self.sim.active = True
        self._next_frame_s = self.twin.time_s

    def deactivate(self) -> None:
        if self.host is not None:
            self.host.deactivate()

    def close(self) -> None:
        for part in (self.host, self.firmware, self.servos):
            if part is not None:
                part.close()
        self.host = self.firmware = self.servos = None
        self.sim.close()

    # ------------------------------------------------------------------ cycle
    def read(self) -> Observation:
        if self.host is None:
            raise BackendError("read() before configure()")
        return self.host.read()

    def write(self, command: Command) -> None:
        if self.host is None:
            raise BackendError("write() before configure()")
        self.host.write(command)
        self.sim.ticks += 1
        self.safety.check(self.applied())

    def applied(self) -> Command:
        """What the low level is doing after the host's write: the firmware's wheel targets and
        array modes, the servos' goals. The safety monitor judges this, not the request (the
        host may have held it back, and a firmware bug must not hide behind a good request)."""
        fw = self.firmware
        return Command(
            wheel_speed_rad_s=tuple(float(w) for w in fw.wheel_target),
            joint_target_rad=tuple(float(q) for q in self.servos.goals()),
            magnet_modes=(fw.modes[0], fw.modes[1]),
        )

    def want_depth(self, on: bool) -> None:
        """As `SimBackend.want_depth`: the camera is the host's (USB), not on the wire."""
        self.sim.want_depth(on)

    def _frame(self, time_s: float) -> DepthFrame | None:
        if time_s + 1e-9 < self._next_frame_s:
            return None
        cfg = self.config
        self._next_frame_s += 1.0 / (cfg.camera_rate_hz or cfg.sensor.rate_hz)
        return self.sim.camera_frame() if self.sim.depth_wanted else None

    # ------------------------------------------------------------------ truth and link figures
    def warnings(self) -> int:
        return self.sim.warnings()

    def energy_ok(self) -> bool:
        return bool(np.all(np.isfinite(self.twin.data.qacc)))

    def link_figures(self) -> dict:
        """Wire statistics of the run: rejected frames (both ends), reconnects, watchdog."""
        host, fw = self.host.link, self.firmware
        stops = fw.watchdog_stops_ms
        return {
            "bad_frames": host.bad_frames + fw.decoder.bad_frames + fw.bad_values,
            "bad_frames_host": host.bad_frames,
            "bad_frames_firmware": fw.decoder.bad_frames + fw.bad_values,
            "reconnects": host.reconnects,
            "link_losses": host.losses,
            "link_loss_detect_ms": (
                host.last_detect_s * 1000.0 if host.last_detect_s is not None else None
            ),
            "watchdog_stop_ms": max(stops) if stops else None,
            "watchdog_trips": len(stops),
        }
