"""The physical twin: a compiled world, the robot's low level (servos, lifts, magnets) and stepping.

`Twin` owns one `MjModel`/`MjData` pair. Each physics step it (1) measures each array's gap and
sets its adhesion force (`ara_sim.magnets`), (2) moves each lift set-point toward its mode's
height at the lift's speed, (3) moves each arm servo's position set-point toward the commanded
target at the servo's profile velocity (0.5 rad/s), then calls `mj_step`. Wheel velocity
set-points go straight to the wheel servos. Everything is looked up by name.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import mujoco
import numpy as np

from ara_sim import ConfigError
from ara_sim.magnets import MagnetArrays, MagnetLaw
from controllers.hardware import FEET, N_JOINTS, WHEELS, MagnetMode
from scenes.world import MODEL_PATH, ROBOT_PREFIX, PhysicsOptions, SceneSpec, world_xml

JOINTS = tuple(f"joint{i}" for i in range(1, N_JOINTS + 1))


@dataclass(frozen=True)
class LowLevelConfig:
    """The robot's low-level behaviour the twin emulates."""

    joint_speed_rad_s: float = 0.5  # servo profile velocity (thesis: 0.5 rad/s)
    lift_speed_m_s: float = 0.02  # lead-screw lift speed
    lift_touched_m: float = -0.0005  # set-point below the wheel plane: presses onto the steel
    lift_untouched_m: float = 0.001  # 1 mm above the steel (thesis 3.1)
    lift_released_m: float = 0.012  # retracted
    gap_gain_per_s: float = 8.0  # untouched: integral gain of the gap loop on the range sensor
    gap_sensor_offset_m: float = 0.0005  # the range sensor sits 0.5 mm inside the array
    wheel_accel_rad_s2: float = 40.0  # the wheel loop's set-point slew rate
    settle_s: float = (
        0.3  # at reset the robot settles where it was placed; then the clock is zeroed
    )

    def lift_height(self, mode: MagnetMode) -> float:
        if mode is MagnetMode.UNTOUCHED:
            return self.lift_untouched_m
        if mode is MagnetMode.TOUCHED:
            return self.lift_touched_m
        if mode is MagnetMode.RELEASED:
            return self.lift_released_m
        raise KeyError(mode)


def home_joint_positions() -> dict[str, float]:
    """Joint values of the model's `home` keyframe, by joint name (free joint excluded)."""
    return dict(_home_joint_positions())


@functools.cache
def _home_joint_positions() -> dict[str, float]:
    """(Compiled once per process: `models/ara.xml` does not change while it runs.)"""
    model = mujoco.MjModel.from_xml_path(str(MODEL_PATH))
    key = model.key("home")
    out = {}
    for j in range(model.njnt):
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
            continue
        out[model.joint(j).name] = float(key.qpos[model.jnt_qposadr[j]])
    return out


class Twin:
    """One simulated world with the ARA robot in it."""

    def __init__(
        self,
        spec: SceneSpec,
        options: PhysicsOptions | None = None,
        low_level: LowLevelConfig | None = None,
        magnet_law: MagnetLaw | None = None,
    ):
        self.spec = spec
        self.truth = spec.truth
        self.options = options or PhysicsOptions()
        self.low_level = low_level or LowLevelConfig()
        xml, assets = world_xml(spec, self.options)
        try:
            self.model = mujoco.MjModel.from_xml_string(xml, assets)
        except ValueError as exc:  # a scene that does not compile is a configuration error
            raise ConfigError(f"scene {spec.truth.shape!r} does not compile: {exc}") from exc
        self.xml = xml
        self.assets = assets
        self.data = mujoco.MjData(self.model)
        p = ROBOT_PREFIX
        m = self.model
        self.root_body = m.body(f"{p}front_foot").id
        self.foot_bodies = np.array([m.body(f"{p}{f}_foot").id for f in FEET])
        self.joint_qadr = np.array([m.jnt_qposadr[m.joint(f"{p}{j}").id] for j in JOINTS])
        self.joint_vadr = np.array([m.jnt_dofadr[m.joint(f"{p}{j}").id] for j in JOINTS])
        self.joint_range = np.array([m.jnt_range[m.joint(f"{p}{j}").id] for j in JOINTS])
        self.joint_act = np.array([m.actuator(f"{p}{j}").id for j in JOINTS])
        self.wheel_act = np.array([m.actuator(f"{p}{w}_wheel").id for w in WHEELS])
        self.lift_eq = np.array([m.equality(f"{p}{f}_lift_hold").id for f in FEET])
        self.lift_qadr = np.array([m.jnt_qposadr[m.joint(f"{p}{f}_lift").id] for f in FEET])
        self.gap_adr = np.array([m.sensor_adr[m.sensor(f"{p}{f}_gap").id] for f in FEET])
        self.lift_range = tuple(m.jnt_range[m.joint(f"{p}front_lift").id])
        self.magnets = MagnetArrays(m, p, magnet_law)
        self.robot_geoms = np.array(
            [g for g in range(m.ngeom) if m.body(m.geom_bodyid[g]).name.startswith(p)]
        )
        free = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        self.free_qadr = int(m.jnt_qposadr[free[0]])
        self.modes = [MagnetMode.UNTOUCHED, MagnetMode.UNTOUCHED]
        self.joint_target = np.zeros(N_JOINTS)
        self.wheel_target = np.zeros(len(WHEELS))
        self.reset()

    # ----------------------------------------------------------------------------- state
    def reset(self, joint_positions: dict[str, float] | None = None) -> None:
        """Put the robot at the scene's spawn pose in its home configuration, at rest."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        home = home_joint_positions()
        if joint_positions:
            home.update(joint_positions)
        for name, value in home.items():
            d.qpos[m.jnt_qposadr[m.joint(f"{ROBOT_PREFIX}{name}").id]] = value
        self.modes = [MagnetMode.UNTOUCHED, MagnetMode.UNTOUCHED]
        self.joint_target = d.qpos[self.joint_qadr].copy()
        self.wheel_target[:] = 0.0
        d.ctrl[self.joint_act] = self.joint_target
        for k in range(2):
            m.eq_data[self.lift_eq[k], 0] = d.qpos[self.lift_qadr[k]]
        mujoco.mj_forward(m, d)
        self._settle()

    def _settle(self) -> None:
        """Let the robot come to rest where it was placed (wheels held), then zero the clock."""
        m, d = self.model, self.data
        per_tick = 5
        for _ in range(int(round(self.low_level.settle_s / (per_tick * m.opt.timestep)))):
            self.step(per_tick)
        d.time = 0.0

    @property
    def time_s(self) -> float:
        return float(self.data.time)

    # ----------------------------------------------------------------------------- commands
    def set_joint_targets(self, target_rad: np.ndarray) -> None:
        """Servo goal positions (clipped to the joint limits, as the servos do)."""
        lo, hi = self.joint_range[:, 0], self.joint_range[:, 1]
        self.joint_target = np.clip(np.asarray(target_rad, float), lo, hi)

    def set_wheel_speeds(self, speed_rad_s: np.ndarray) -> None:
        self.wheel_target = np.asarray(speed_rad_s, float).copy()

    def set_magnet_modes(self, modes: tuple[MagnetMode, MagnetMode]) -> None:
        self.modes = list(modes)
        self.magnets.hover = [m is MagnetMode.UNTOUCHED for m in self.modes]

    # ----------------------------------------------------------------------------- stepping
    def step(self, n: int = 1) -> None:
        """Advance the physics by `n` steps (one control period) with the low level running.

        Servo and lift set-points move once per call, by at most their speed times the period
        (the servos' own profile generators); the magnet law runs every physics step.
        """
        m, d = self.model, self.data
        ll = self.low_level
        period = n * m.opt.timestep
        max_dq = ll.joint_speed_rad_s * period
        max_dz = ll.lift_speed_m_s * period
        # (np.minimum of np.maximum is np.clip's own arithmetic without its wrapper's cost)
        minimum, maximum = np.minimum, np.maximum
        ctrl = d.ctrl[self.joint_act]
        d.ctrl[self.joint_act] = ctrl + minimum(maximum(self.joint_target - ctrl, -max_dq), max_dq)
        eq_data = m.eq_data
        lift_lo, lift_hi = self.lift_range
        for k in range(2):
            eq = self.lift_eq[k]
            z = float(eq_data[eq, 0])
            mode = self.modes[k]
            goal = ll.lift_height(mode)
            if mode is MagnetMode.UNTOUCHED:
                # the firmware's gap loop: trim the lift so the range sensor reads 1 mm
                gap = self.measured_gap(k)
                if 0.0 <= gap < 0.01 and abs(z - goal) < 0.003:
                    trim = ll.gap_gain_per_s * (ll.lift_untouched_m - gap) * period
                    goal = z + min(max(trim, -max_dz), max_dz)
            if z != goal:
                z_new = z + min(max(goal - z, -max_dz), max_dz)
                eq_data[eq, 0] = min(max(z_new, lift_lo), lift_hi)
        wheels = d.ctrl[self.wheel_act]
        max_dw = ll.wheel_accel_rad_s2 * period
        d.ctrl[self.wheel_act] = wheels + minimum(
            maximum(self.wheel_target - wheels, -max_dw), max_dw
        )
        # mj_step in its two halves: the magnet law between them, on the contacts of the step
        # it acts in (step 1 computes them; the law reads the sensors of the step before)
        set_pull, level = self.magnets.set_pull, self.magnets.level
        step1, step2 = mujoco.mj_step1, mujoco.mj_step2
        for _ in range(n):
            set_pull(d)
            step1(m, d)
            level(d)
            step2(m, d)

    # ----------------------------------------------------------------------------- queries
    def foot_pose(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) and rotation (3, 3) of foot k (0 front, 1 rear)."""
        b = self.foot_bodies[k]
        return self.data.xpos[b].copy(), self.data.xmat[b].reshape(3, 3).copy()

    def measured_gap(self, k: int) -> float:
        """Foot k's range-sensor gap [m] (calibrated), or inf when the sensor sees nothing."""
        r = float(self.data.sensordata[self.gap_adr[k]])
        return r - self.low_level.gap_sensor_offset_m if r >= 0.0 else float("inf")

    def lift_setpoints(self) -> np.ndarray:
        return self.model.eq_data[self.lift_eq, 0].copy()

    def robot_state(self) -> np.ndarray:
        """The robot's full physical state (qpos, qvel) as one vector, for determinism checks."""
        return np.concatenate([self.data.qpos, self.data.qvel])
