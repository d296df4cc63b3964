"""`SimBackend`: the in-process twin behind the robot software's `Backend` protocol.

Lifecycle as ros2_control: `configure()` compiles the world and (if enabled) the camera,
`activate()` arms it, then each `write(command)` applies the command and integrates the physics
for one control period (a fixed number of physics steps); `read()` reports the sensors. A depth
frame is rendered only on the first tick at or after it falls due (30 Hz), and only while the
controller wants frames (`want_depth`): a frame nobody looks at is not drawn, and draws no noise.
Every tick the `SafetyMonitor` checks the invariants on the twin's ground truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import mujoco
import numpy as np

from ara_sim import ConfigError
from ara_sim.camera import DepthCamera
from ara_sim.magnets import MagnetLaw
from ara_sim.safety import SafetyMonitor
from ara_sim.twin import LowLevelConfig, Twin
from ara_sim.xtion import XtionModel
from controllers.hardware import (
    FEET,
    WHEELS,
    BackendError,
    Command,
    CommandError,
    DepthFrame,
    FootState,
    MagnetMode,
    Observation,
)
from scenes.world import ROBOT_PREFIX, PhysicsOptions, SceneSpec


@dataclass(frozen=True)
class SimConfig:
    """How the twin runs: rates, camera, noise; defaults are the real robot's."""

    control_period_s: float = 0.02  # 50 Hz control loop
    camera: bool = False
    camera_rate_hz: float | None = None  # None: the sensor's own 30 Hz
    sensor: XtionModel = XtionModel()
    gap_noise_m: float = 0.00005  # VL6180X range noise after the firmware's Kalman filter
    seed: int = 0
    physics: PhysicsOptions = PhysicsOptions()
    low_level: LowLevelConfig = LowLevelConfig()
    magnet_law: MagnetLaw = MagnetLaw()
    magnet_scale: tuple[float, float] = (1.0, 1.0)
    gravity_scale: float = 1.0
    corrupt_frame_every: int = 0  # > 0: every n-th frame arrives flagged corrupt (a fault)

    def validate(self) -> None:
        steps = self.control_period_s / self.physics.timestep_s
        if self.control_period_s <= 0 or abs(steps - round(steps)) > 1e-9 or round(steps) < 1:
            raise ConfigError(
                f"control period {self.control_period_s} s must be a positive multiple of the "
                f"physics step {self.physics.timestep_s} s"
            )
        if not all(0.0 <= s <= 1.3 for s in self.magnet_scale):
            raise ConfigError(f"magnet_scale {self.magnet_scale} out of range [0, 1.3]")


class SimBackend:
    """The twin as a `Backend` (see controllers.hardware)."""

    def __init__(self, spec: SceneSpec, config: SimConfig | None = None):
        self.spec = spec
        self.config = config or SimConfig()
        self.config.validate()
        self.control_period_s = self.config.control_period_s
        self.twin: Twin | None = None
        self.camera: DepthCamera | None = None
        self.safety: SafetyMonitor | None = None
        self.active = False
        self._next_frame_s = 0.0
        self.depth_wanted = True
        self._frames = 0
        self._corrupt_rng = np.random.default_rng([self.config.seed, 0xBAD])
        self._rng = np.random.default_rng([self.config.seed, 0xB4C])
        self.ticks = 0

    # ------------------------------------------------------------------ lifecycle
    def configure(self) -> None:
        cfg = self.config
        self.twin = Twin(self.spec, cfg.physics, cfg.low_level, cfg.magnet_law)
        # the settled state's derived quantities (body poses, ...) brought up to its qpos, with
        # or without a camera (which works on a scratch copy): every run starts the same way
        mujoco.mj_kinematics(self.twin.model, self.twin.data)
        self.twin.magnets.scale = list(cfg.magnet_scale)
        if cfg.gravity_scale != 1.0:
            self.twin.model.opt.gravity[:] = np.array([0, 0, -9.81]) * cfg.gravity_scale
        self._steps = round(cfg.control_period_s / cfg.physics.timestep_s)
        if cfg.camera:
            self.camera = DepthCamera(self.twin, cfg.sensor, cfg.seed)
        self.safety = SafetyMonitor(self.twin)
        m = self.twin.model
        p = ROBOT_PREFIX

        def adr(name: str) -> int:
            return int(m.sensor_adr[m.sensor(f"{p}{name}").id])

        self._adr = {
            "jpos": [adr(f"joint{i}_pos") for i in range(1, 7)],
            "jvel": [adr(f"joint{i}_vel") for i in range(1, 7)],
            "enc": [adr(f"{w}_wheel_enc") for w in WHEELS],
            "wvel": [adr(f"{w}_wheel_vel") for w in WHEELS],
            "quat": [adr(f"{f}_imu_quat") for f in FEET],
            "gyro": [adr(f"{f}_imu_gyro") for f in FEET],
            "acc": [adr(f"{f}_imu_accel") for f in FEET],
            "force": [adr(f"{f}_array_force") for f in FEET],
        }
        # every tick's sensor values in one gather (float64 to Python floats, the same values):
        # the joints, then per foot its wheels' angles and speeds and its IMU
        a = self._adr
        gather = [*a["jpos"], *a["jvel"]]
        for k in range(2):
            q, g, c = a["quat"][k], a["gyro"][k], a["acc"][k]
            gather += [a["enc"][2 * k], a["enc"][2 * k + 1], a["wvel"][2 * k], a["wvel"][2 * k + 1]]
            gather += [*range(q, q + 4), *range(g, g + 3), *range(c, c + 3)]
        self._gather = np.array(gather)

    def activate(self) -> None:
        if self.twin is None:
            raise BackendError("activate() before configure()")
        self.active = True
        self._next_frame_s = self.twin.time_s

    def deactivate(self) -> None:
        if self.twin is not None:
            self.twin.set_wheel_speeds(np.zeros(4))
        self.active = False

    def close(self) -> None:
        if self.camera is not None:
            self.camera.close()
            self.camera = None

    def want_depth(self, on: bool) -> None:
        """Whether the controller uses depth frames (see `controllers.hardware.Backend`)."""
        self.depth_wanted = bool(on)

    def camera_frame(self) -> DepthFrame:
        """One rendered frame, as the driver delivers it: with the `corrupt_frame_every` fault,
        the first frame and every n-th after it are garbage (points scrambled by up to half a
        metre) and flagged invalid, as a driver flags a frame whose transfer failed its check."""
        frame = self.camera.render()
        self._frames += 1
        n = self.config.corrupt_frame_every
        if n > 0 and (self._frames - 1) % n == 0:
            pts = frame.points_camera_m
            scrambled = pts + self._corrupt_rng.uniform(-0.5, 0.5, pts.shape).astype(pts.dtype)
            frame = replace(frame, points_camera_m=scrambled, depth_m=None, valid=False)
        return frame

    # ------------------------------------------------------------------ cycle
    def read(self) -> Observation:
        if self.twin is None:
            raise BackendError("read() before configure()")
        tw = self.twin
        sd = tw.data.sensordata
        a = self._adr
        v = sd[self._gather].tolist()
        feet = []
        for k in range(2):
            gap = tw.measured_gap(k)
            if math.isfinite(gap):
                gap += float(self._rng.normal(0.0, self.config.gap_noise_m))
            f = a["force"][k]
            if sd[f] > 0:
                xyz = sd[f + 1 : f + 4]
                force = math.sqrt(xyz.dot(xyz))  # np.linalg.norm's own sum, in one call
            else:
                force = 0.0
            b = 12 + 14 * k
            feet.append(
                FootState(
                    magnet_mode=tw.modes[k],
                    gap_m=gap,
                    contact_force_n=force,
                    wheel_angle_rad=(v[b], v[b + 1]),
                    wheel_speed_rad_s=(v[b + 2], v[b + 3]),
                    imu_quat_wxyz=(v[b + 4], v[b + 5], v[b + 6], v[b + 7]),
                    imu_gyro_rad_s=(v[b + 8], v[b + 9], v[b + 10]),
                    imu_accel_m_s2=(v[b + 11], v[b + 12], v[b + 13]),
                )
            )
        depth = None
        if self.camera is not None and tw.time_s + 1e-9 >= self._next_frame_s:
            depth = self.camera_frame() if self.depth_wanted else None
            self._next_frame_s += 1.0 / (self.config.camera_rate_hz or self.config.sensor.rate_hz)
        return Observation(
            time_s=tw.time_s,
            joint_pos_rad=tuple(v[0:6]),
            joint_vel_rad_s=tuple(v[6:12]),
            feet=(feet[0], feet[1]),
            depth=depth,
        )

    def write(self, command: Command) -> None:
        if not self.active or self.twin is None:
            raise BackendError("write() on a backend that is not active")
        if not isinstance(command, Command):
            raise CommandError(f"expected a Command, got {type(command).__name__}")
        if all(m is MagnetMode.RELEASED for m in command.magnet_modes):
            # the low level's interlock, as the firmware's: one array always holds
            raise CommandError("refused: a command may not release both arrays")
        tw = self.twin
        tw.set_wheel_speeds(np.asarray(command.wheel_speed_rad_s))
        if command.joint_target_rad is not None:
            tw.set_joint_targets(np.asarray(command.joint_target_rad))
        tw.set_magnet_modes(command.magnet_modes)
        tw.step(self._steps)
        self.ticks += 1
        self.safety.check(command)  # in process, the command is what the low level applies

    # ------------------------------------------------------------------ truth (twin side only)
    def warnings(self) -> int:
        """Number of MuJoCo warnings raised so far (instability, contact overflow, ...)."""
        return int(sum(w.number for w in self.twin.data.warning))

    def energy_ok(self) -> bool:
        return bool(np.all(np.isfinite(self.twin.data.qacc)))


def mj_warning_names(data: mujoco.MjData) -> list[str]:
    return [mujoco.mjtWarning(i).name for i, w in enumerate(data.warning) if w.number > 0]
