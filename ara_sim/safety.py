"""The twin's safety monitor: invariants checked on ground truth after every control tick.

The robot software checks its own invariants on what it observes (controllers/); this monitor
checks what the low level actually applied and what happened in the physics, so a controller
bug cannot hide from it. The first four are judged on the command as the low level applies it
(`check(applied)`: in process the command itself; over the serial twin the firmware's wheel
targets and array modes and the servos' goals, whatever the host asked):

- `both_released`: both magnet arrays released at once (the robot must never let go of both);
- `released_unsupported`: one array released while the other is not touched (the released
  foot hangs on an array in its hover mode, or on none);
- `wheels_moving_outside_mobile`: a wheel speed commanded while an array is not untouched;
- `joint_target_out_of_limits`: a commanded joint target outside the joint's range;
- `wheel_off_steel`: a wheel touching anything that is not steel;
- `physics_unstable`: MuJoCo had to reset an unstable state (also counted as a fall);
- `physics_blowthrough`: an array's lift joint more than `blowthrough_m` outside its travel.
  The lifts are stiff equality constraints inside (soft) joint limits: a foot pressed onto bare
  ground with the arm's full force pushes its array 7 mm past the upper stop, which the
  monitor lets pass; 10 mm out means the solver let a constraint go (seen once at a bar
  junction: a noslip kick sent the array 86 mm past its lower stop and 14 mm into the
  overlapping bar boxes, the foot reading 230 kN). Whatever follows is no longer physics, so
  the run counts it (once per episode) instead of scoring the controller on it;
- a *fall*: for longer than `fall_after_s` either no robot geom touches steel and no array has
  steel within its magnets' reach (detached), or the robot's root moves faster than
  `fall_speed_m_s` (sliding or dropping: no commanded motion is that fast). Counted once per
  episode; an episode ends when the robot is attached and slow again.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

import mujoco
import numpy as np

from controllers.hardware import Command, MagnetMode
from scenes.world import ROBOT_PREFIX


@dataclass
class SafetyEvent:
    time_s: float
    kind: str
    detail: str = ""


@dataclass
class SafetyMonitor:
    twin: object
    fall_after_s: float = 0.2
    fall_speed_m_s: float = 1.0
    blowthrough_m: float = 0.01
    violations: Counter = field(default_factory=Counter)
    events: list[SafetyEvent] = field(default_factory=list)
    falls: int = 0
    _detached_since: float | None = None
    _fallen: bool = False

    def __post_init__(self) -> None:
        self._resets = 0
        m = self.twin.model
        prefix = ROBOT_PREFIX
        self.robot_geom = np.zeros(m.ngeom, dtype=bool)
        self.robot_geom[self.twin.robot_geoms] = True
        self.steel_geom = (m.geom_conaffinity & 4).astype(bool) & ~self.robot_geom
        self.wheel_geom = np.zeros(m.ngeom, dtype=bool)
        for w in ("front_left", "front_right", "rear_left", "rear_right"):
            self.wheel_geom[m.geom(f"{prefix}{w}_wheel").id] = True
        root = m.body_rootid[self.twin.root_body]
        self._root_dof = int(m.jnt_dofadr[m.body_jntadr[root]])  # the free joint's linear part
        # per tick the monitor looks at a handful of contacts and six targets: plain lists and
        # floats (the same values) cost less than numpy's per-call overhead
        self._robot, self._steel = self.robot_geom.tolist(), self.steel_geom.tolist()
        self._wheel = self.wheel_geom.tolist()
        tol = 1e-3  # under one servo tick (1.5 mRad): a goal at a limit, as the servo holds it
        lo, hi = self.twin.joint_range[:, 0], self.twin.joint_range[:, 1]
        self._target_lo, self._target_hi = (lo - tol).tolist(), (hi + tol).tolist()
        lift_lo, lift_hi = self.twin.lift_range
        self._lift_qadr = [int(a) for a in self.twin.lift_qadr]
        self._lift_lo = float(lift_lo) - self.blowthrough_m
        self._lift_hi = float(lift_hi) + self.blowthrough_m
        self._blown = False

    @property
    def total_violations(self) -> int:
        return int(sum(self.violations.values()))

    def _violate(self, kind: str, detail: str = "") -> None:
        self.violations[kind] += 1
        if self.violations[kind] == 1 or len(self.events) < 200:
            self.events.append(SafetyEvent(self.twin.time_s, kind, detail))

    def contacts(self, geom1: list[int], geom2: list[int], efc_address: list[int]):
        """(a wheel touches something that is not steel, a robot geom touches steel), judged
        on the active contacts (`efc_address >= 0`) of the given geom pairs."""
        wheel, steel, robot = self._wheel, self._steel, self._robot
        off_steel = on_steel = False
        for g1, g2, efc in zip(geom1, geom2, efc_address, strict=True):
            if efc < 0:
                continue
            other = g2 if wheel[g1] else (g1 if wheel[g2] else -1)
            if other >= 0 and not steel[other]:
                off_steel = True
            if (robot[g1] and steel[g2]) or (robot[g2] and steel[g1]):
                on_steel = True
        return off_steel, on_steel

    def check(self, command: Command) -> None:
        """One control tick: `command` as the low level applied it, then the physics."""
        tw = self.twin
        modes = command.magnet_modes
        if all(m is MagnetMode.RELEASED for m in modes):
            self._violate("both_released")
        elif any(m is MagnetMode.RELEASED for m in modes) and not any(
            m is MagnetMode.TOUCHED for m in modes
        ):
            self._violate("released_unsupported")
        if any(m is not MagnetMode.UNTOUCHED for m in modes) and any(
            abs(s) > 1e-9 for s in command.wheel_speed_rad_s
        ):
            self._violate("wheels_moving_outside_mobile")
        target = command.joint_target_rad
        if target is not None and any(
            q < lo or q > hi
            for q, lo, hi in zip(target, self._target_lo, self._target_hi, strict=True)
        ):
            q = np.asarray(target)
            self._violate("joint_target_out_of_limits", str(np.round(q, 3).tolist()))

        d = tw.data
        resets = int(d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number)
        if resets > self._resets:  # MuJoCo reset an unstable state: the run is void
            self._resets = resets
            self._violate("physics_unstable")
            self.falls += 1
            self.events.append(SafetyEvent(tw.time_s, "fall", "physics became unstable"))
        qpos = d.qpos
        blown = [
            k
            for k, a in enumerate(self._lift_qadr)
            if not self._lift_lo <= qpos[a] <= self._lift_hi
        ]
        if blown and not self._blown:
            k = blown[0]
            self._violate(
                "physics_blowthrough",
                f"{('front', 'rear')[k]} lift at {1000 * qpos[self._lift_qadr[k]]:.1f} mm",
            )
        self._blown = bool(blown)
        n = d.ncon
        off_steel = on_steel = False
        if n:
            contact = d.contact
            off_steel, on_steel = self.contacts(
                contact.geom1[:n].tolist(),
                contact.geom2[:n].tolist(),
                contact.efc_address[:n].tolist(),
            )
        if off_steel:
            self._violate("wheel_off_steel")
        attached = on_steel or any(math.isfinite(g) for g in tw.magnets.gap_m)
        dof = self._root_dof
        v = d.qvel[dof : dof + 3]
        speed = math.sqrt(v.dot(v))  # np.linalg.norm's own sum, in one call
        if attached and speed < self.fall_speed_m_s:
            self._detached_since = None
            self._fallen = False
        else:
            if self._detached_since is None:
                self._detached_since = tw.time_s
            if not self._fallen and tw.time_s - self._detached_since >= self.fall_after_s:
                self._fallen = True
                self.falls += 1
                why = "detached from steel" if not attached else f"moving at {speed:.2f} m/s"
                self.events.append(SafetyEvent(tw.time_s, "fall", why))
