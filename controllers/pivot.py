"""A pivot step on one surface: clamp one foot, swing the other about it, hand over, re-align.

Where a bar turns and the robot cannot steer round on its wheels without leaving the steel, it
turns by an inch-worm step on the same plane (thesis 3.2's mode switch, with no change of
surface): the `base` foot's array is touched and its adhesion confirmed (gap sensor at contact,
contact force present), the other array released, the swinging foot lifted by pitching joints 2
and 5 against each other (the foot stays level), swung about the base foot's vertical axis by
`angle_rad` with the base foot's yaw joint (joint1 turns the rear foot round the front one,
joint6 the front round the rear), lowered and touched down. Only once its adhesion is confirmed
does the base foot go back to untouched; the robot is in mobile mode again and the base foot
turns in place until its yaw joint is back at zero (then the swung foot, if it landed askew),
so the arm is straight along the new heading.

The foot swings with the arm straight (the mobile pose: joints 2-5 at home) and `angle_rad` is
measured from where the swinging foot stands when the step begins. A step may begin with the
arm bent: a jump ends with the middle yaw joints 3 and 4 at about +-0.6 rad, which sets the
rear foot 8.6 cm across the arm's line and 1.9 cm nearer, the feet in line with joint 1 about
10 deg off zero. Straightening the arm about the measured joint 1 then swung the foot those
10 deg off its aim (bridge-span seeds 0 and 6: the rear set down 7 cm across the chord, the
robot 6 deg off the span, and the edge guard refused the part's first transverse drive). So
the base yaw joint's swing target carries the angle between where the foot stands and where
the straight arm would put it (`_offset`), and the arm is held as measured until the foot is
off the steel (it straightens while it lifts, joints 3 and 4 checked with 2 and 5): a foot
resting on the steel, released, is not dragged across it. An arm in the mobile pose (joints
2-5 within `BENT_RAD` of home) is taken as straight: the step then runs as it always has.

A touch-down that is not confirmed in time (no steel under the foot) swings the foot back to
where it lifted off and clamps it there; the step then ends `failed`, both feet on the steel.
Nothing is released before the other foot's adhesion is confirmed.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from controllers.hardware import Command, MagnetMode, Observation
from controllers.kinematics import Foot, home_arm
from controllers.steer import FootSpin, RobotPose, SteerConfig, wrap

T, U, R = MagnetMode.TOUCHED, MagnetMode.UNTOUCHED, MagnetMode.RELEASED
MAX_SWING_RAD = 2.85  # the yaw joints' range is +-2.97 rad
BENT_RAD = 0.05  # joints 2-5 further than this from home: the arm is bent (a jump's end pose)


@dataclass(frozen=True)
class PivotConfig:
    confirm_force_n: float = 300.0
    confirm_gap_m: float = 0.0025
    contact_gap_m: float = 0.004
    confirm_timeout_s: float = 2.0
    release_s: float = 0.7
    lift_rad: float = 0.2  # joints 2 and 5: about 6 cm of lift
    press_rad: float = 0.02  # past level at touch-down: presses the foot onto the steel
    joint_tolerance_rad: float = 0.04
    yaw_tolerance_rad: float = 0.01
    still_rad_s: float = 0.03
    move_timeout_s: float = 10.0
    mobile_s: float = 0.4


class Phase(enum.Enum):
    CLAMP = "clamp"
    RELEASE = "release"
    LIFT = "lift"
    SWING = "swing"
    LOWER = "lower"
    TOUCH = "touch"
    MOBILE = "mobile"
    ALIGN = "align"
    DONE = "done"


class PivotStep:
    def __init__(
        self,
        pose: RobotPose,
        base: Foot,
        angle_rad: float,
        config: PivotConfig | None = None,
        steer: SteerConfig | None = None,
    ):
        if abs(angle_rad) > MAX_SWING_RAD:
            raise ValueError(f"swing of {np.degrees(angle_rad):.0f} deg is beyond the yaw joints")
        self.pose = pose
        self.base = base
        self.angle = float(angle_rad)
        self.cfg = config or PivotConfig()
        self.steer = steer
        self.phase = Phase.CLAMP
        self.failed = False
        self.returning = False
        self.events: list[tuple[float, str]] = []
        self._t = 0.0
        self._q0: np.ndarray | None = None  # the arm straight, the yaw joints as measured
        self._held: np.ndarray | None = None  # the joints as measured when the step began
        self._offset = 0.0  # [rad] the swinging foot's bearing now less the straight arm's
        self._bent = False  # joints 2-5 away from home when the step began
        self._spin: FootSpin | None = None
        self._base_pose: np.ndarray | None = None
        self._done_modes = (U, U)

    @property
    def done(self) -> bool:
        return self.phase is Phase.DONE

    @property
    def swing(self) -> Foot:
        return self.base.other

    # -------------------------------------------------------------------------- helpers
    def _modes(self, base: MagnetMode, swing: MagnetMode) -> tuple[MagnetMode, MagnetMode]:
        return (base, swing) if self.base is Foot.FRONT else (swing, base)

    def _enter(self, phase: Phase, obs: Observation, note: str = "") -> None:
        self.phase = phase
        self._t = obs.time_s
        self.events.append((obs.time_s, f"pivot {self.base.name.lower()}: {phase.value} {note}"))

    def _adhered(self, obs: Observation, foot: Foot) -> bool:
        f = obs.feet[int(foot)]
        return (
            f.magnet_mode is T
            and f.gap_m <= self.cfg.confirm_gap_m
            and f.contact_force_n >= self.cfg.confirm_force_n
        )

    def _bearing(self, q: np.ndarray) -> float:
        """The swinging foot's bearing [rad] from the base foot, in the base foot's frame."""
        rel = self.pose.kin.swing_in_base(q, self.base)[:2, 3]
        return float(np.arctan2(rel[1], rel[0]))

    def _posture(self, lift: float, yaw: float) -> np.ndarray:
        """Joint targets: the arm straight, lifted by `lift` (rad of joints 2/5), the swinging
        foot's bearing `yaw` [rad] counter-clockwise of where it stood when the step began."""
        q = self._q0.copy()
        yaw = yaw + self._offset
        s = 1.0 if self.base is Foot.FRONT else -1.0
        q[1], q[4] = q[1] + s * lift, q[4] - s * lift
        if self.base is Foot.FRONT:
            q[0] = self._q0[0] + yaw  # the rear foot turns counter-clockwise about the front
        else:
            q[5] = self._q0[5] - yaw  # the front foot turns counter-clockwise about the rear
        return q

    def _at(self, obs: Observation, q: np.ndarray, joints: tuple[int, ...]) -> bool:
        """The moving joints are near their targets and have stopped (gravity sags the pitch
        joints by a few hundredths of a radian under the swinging foot)."""
        j = list(joints)
        err = np.abs(np.asarray(obs.joint_pos_rad)[j] - q[j])
        still = np.abs(np.asarray(obs.joint_vel_rad_s)[j]) <= self.cfg.still_rad_s
        return bool(np.all(err <= self.cfg.joint_tolerance_rad) and np.all(still))

    def _timed_out(self, obs: Observation, limit: float) -> bool:
        return obs.time_s - self._t > limit

    # -------------------------------------------------------------------------- the step
    def update(self, obs: Observation) -> Command:
        cfg = self.cfg
        self.pose.update(obs)
        if self._q0 is None:
            self._q0 = home_arm().copy()
            measured = np.asarray(obs.joint_pos_rad, float)
            self._q0[0], self._q0[5] = measured[0], measured[5]
            self._bent = bool(np.max(np.abs(measured[1:5] - self._q0[1:5])) > BENT_RAD)
            if self._bent:
                self._held = measured.copy()
                self._offset = wrap(self._bearing(measured) - self._bearing(self._q0))
            else:  # straight: nothing to straighten, the swing measured from the straight arm
                self._held = self._q0.copy()
            self._base_pose = self.pose.foot(self.base)
            self._enter(Phase.CLAMP, obs)
        yaw = 0.0 if self.returning else self.angle
        if self.phase is Phase.CLAMP:
            q = self._held
            if self._adhered(obs, self.base):
                self._enter(Phase.RELEASE, obs)
            elif self._timed_out(obs, cfg.confirm_timeout_s):
                self._finish(obs, "base foot does not adhere")
                return self._mobile(obs)
            return Command(joint_target_rad=tuple(q), magnet_modes=self._modes(T, U))
        if self.phase is Phase.RELEASE:
            if self._timed_out(obs, cfg.release_s):
                self._enter(Phase.LIFT, obs)
            return Command(joint_target_rad=tuple(self._held), magnet_modes=self._modes(T, R))
        if self.phase is Phase.LIFT:
            if self.swing is Foot.FRONT:
                self.pose.frozen = True
            q = self._posture(cfg.lift_rad, 0.0 if not self.returning else self.angle)
            lifting = (1, 2, 3, 4) if self._bent else (1, 4)  # bent: 3, 4 straighten too
            if self._at(obs, q, lifting) or self._timed_out(obs, cfg.move_timeout_s):
                self._enter(Phase.SWING, obs)
            return Command(joint_target_rad=tuple(q), magnet_modes=self._modes(T, R))
        if self.phase is Phase.SWING:
            q = self._posture(cfg.lift_rad, yaw)
            yaw_joint = 0 if self.base is Foot.FRONT else 5
            yaw_err = abs(obs.joint_pos_rad[yaw_joint] - q[yaw_joint])
            if (
                yaw_err <= cfg.yaw_tolerance_rad and self._at(obs, q, (yaw_joint,))
            ) or self._timed_out(obs, cfg.move_timeout_s):
                self._enter(Phase.LOWER, obs)
            return Command(joint_target_rad=tuple(q), magnet_modes=self._modes(T, R))
        if self.phase is Phase.LOWER:
            q = self._posture(-cfg.press_rad, yaw)
            gap = obs.feet[int(self.swing)].gap_m
            if (
                gap <= cfg.contact_gap_m
                or self._at(obs, q, (1, 4))
                or self._timed_out(obs, cfg.move_timeout_s)
            ):
                self._enter(Phase.TOUCH, obs)
            return Command(joint_target_rad=tuple(q), magnet_modes=self._modes(T, R))
        if self.phase is Phase.TOUCH:
            q = self._posture(0.0, yaw)  # level: the arrays pull the foot flat onto the steel
            if self._adhered(obs, self.swing):
                if self.returning:
                    self._finish(obs, "returned to the start: no steel to land on")
                else:
                    self._enter(Phase.MOBILE, obs)
            elif self._timed_out(obs, cfg.confirm_timeout_s):
                if self.returning:  # cannot even land where it came from: hold, both touched
                    self.failed = True
                    self._done_modes = self._modes(T, T)
                    self._enter(Phase.DONE, obs, "could not land back: holding")
                    return Command(joint_target_rad=tuple(q), magnet_modes=self._done_modes)
                self.returning = True
                self._enter(Phase.LIFT, obs, "touch-down not confirmed: returning")
            return Command(joint_target_rad=tuple(q), magnet_modes=self._modes(T, T))
        if self.phase is Phase.MOBILE:
            q = self._posture(0.0, yaw)
            if self.swing is Foot.FRONT and self.pose.frozen:
                self.pose.anchor_on_rear(self._base_pose)
                self.pose.frozen = False
            if self._timed_out(obs, cfg.mobile_s):
                self._enter(Phase.ALIGN, obs)
                self._spin = FootSpin(self.pose, self.base, 0.0, self.steer)
            return Command(joint_target_rad=tuple(q), magnet_modes=(U, U))
        if self.phase is Phase.ALIGN:
            cmd = self._spin.update(obs)
            if self._spin.done:
                if self._spin.foot is self.base:  # then the swung foot, if it landed askew
                    self._spin = FootSpin(self.pose, self.swing, 0.0, self.steer)
                else:
                    self._enter(Phase.DONE, obs)
            return cmd
        return self._mobile(obs)

    def _finish(self, obs: Observation, reason: str) -> None:
        self.failed = True
        if self.swing is Foot.FRONT and self.pose.frozen:
            self.pose.anchor_on_rear(self._base_pose)
            self.pose.frozen = False
        self._enter(Phase.DONE, obs, reason)

    def _mobile(self, obs: Observation) -> Command:
        """After the step: hold the arm straight where its yaw joints are (or both feet clamped
        if the foot could not land back)."""
        q = home_arm().copy()
        measured = np.asarray(obs.joint_pos_rad, float)
        q[0], q[5] = measured[0], measured[5]
        return Command(joint_target_rad=tuple(q), magnet_modes=self._done_modes)
