"""The inch-worm jump (thesis 3.2, Fig. 5.4), executed step by step through a `Backend`.

Given a `planners.jump.JumpPlan` (poses in the perception frame), the controller drives to the
convenient pose P_conv, then for every step: clamps the base foot (touched) and waits until its
adhesion is confirmed (gap at contact and contact force present), releases the swinging foot,
lifts it with mink differential IK in the loop (`controllers.arm_ik`) along the lift-off's
normal (`lift_m`, or as high on that line as the arm reaches: `_lift_height`), carries it above
the target, descends along the target's normal, touches down, and confirms the new adhesion before
the next step may release anything. After the last step both arrays go untouched and the
arm returns to the mobile pose.

Adhesion counts as confirmed only when it holds for several ticks in a row (one tick at contact
force can be the edge of a tilted foot). After touch-down the foot is pressed a few millimetres
into the face toward its planned pose, which turns a foot that met the steel on one edge flat.
The swinging array backs off to untouched before it is released. The carry to the transfer
pose above the target moves in joint space, on a path checked to keep the foot clear of the
known steel and of the other foot (`controllers.jump_paths`).
The press after touch-down turns the foot flat where it touched. A landed foot is booked flat on
the surface it landed on. Driving ramps its speed up (a wheel step slips on low-friction
steel). Once both feet are down the arm takes the joints that put both soles flat on one plane
at the landed spacing, not the nominal home pose (the arm is then a closed chain).

Each step's target is fixed when the step starts, from where the other foot actually landed (a
foot lands a centimetre or so off its target, `controllers.step_goal`): a foot landing beside
the other keeps the side gap the plan had between them, and a target just out of the arm's
reach from there (the step into the mobile spacing is at full stretch; beside, the yaw joints
at their stops) is pulled in toward the other foot or shifted across its face; the transfer
then ends at the approach height if the clearance above the target is out of reach, or at the
top of the descent line where that is lower still.

A touch-down that does not come in time aborts, and a base foot that starts to lose its
grip stops the jump: `controllers.jump_recovery`.

This module executes the phases (`controllers.jump_config`); the swinging foot's motion from
lift-off to touch-down is in `controllers.jump_swing`, the pose arithmetic in `controllers.poses`.
"""

from __future__ import annotations

import numpy as np

from controllers.arm_ik import ArmIK, pose_error
from controllers.descent_line import LinePoint
from controllers.hardware import Command, MagnetMode, Observation
from controllers.jump_config import JumpConfig, Phase
from controllers.jump_paths import CarryPaths
from controllers.jump_recovery import JumpRecovery
from controllers.jump_swing import SwingMotion
from controllers.kinematics import ArmKinematics, Foot, home_arm, invert
from controllers.poses import _offset, _onto_plane
from controllers.reach import IKReach
from controllers.robot import RobotGeometry
from controllers.steel_clearance import KnownSteel
from controllers.step_goal import step_goal
from planners.jump import JumpPlan, Step

T, U, R = MagnetMode.TOUCHED, MagnetMode.UNTOUCHED, MagnetMode.RELEASED


class InchwormJump(SwingMotion, CarryPaths, JumpRecovery):
    """Runs one jump plan; `done`, `succeeded`, `aborted` and `events` report the outcome."""

    def __init__(
        self,
        plan: JumpPlan,
        control_period_s: float,
        ik: ArmIK | None = None,
        config: JumpConfig | None = None,
        geometry: RobotGeometry | None = None,
    ):
        self.plan = plan
        self.dt = control_period_s
        self.ik = ik or ArmIK()
        self.kin: ArmKinematics = self.ik.kin
        self._q_lo, self._q_hi = self.kin.range[:, 0].copy(), self.kin.range[:, 1].copy()
        self.cfg = config or JumpConfig()
        self.geo = geometry or RobotGeometry()
        self.ik_home = home_arm()
        self._steel = KnownSteel((plan.base, plan.target))  # a carry's path checks
        self.phase = Phase.DRIVE if plan.drive_m > 1e-3 else Phase.CLAMP
        self.modes = [U, U]
        self.step_index = 0
        self.events: list[tuple[float, str]] = []
        self.succeeded = False
        self.aborted = False
        self.abort_reason = ""
        self._t0: float | None = None
        self._q: np.ndarray | None = None
        self._odo0: float | None = None
        # feet poses in the perception frame (bookkeeping updated at every touch-down)
        self.pose = {Foot.FRONT: np.eye(4), Foot.REAR: np.eye(4)}
        self.pose[Foot.REAR][0, 3] = -self.geo.foot_spacing_m
        self._segment: tuple[np.ndarray, np.ndarray, float] | None = None
        self._progress = 0.0  # along the current segment, 0..1
        self._joint_path: list[tuple] = []  # (joints, duration [s]) legs in joint space
        self._leg_from: np.ndarray | None = None  # where the current leg started
        self._leg_s = 0.0  # along it, 0..1
        self._line: list[LinePoint] = []  # the current step's descent line (joint transfer)
        self._lifted_more = False  # the current lift has gone on by `lift_more_m`
        self._press_goal: np.ndarray | None = None  # base frame: the touch-down press's goal
        self._weak_ticks = 0
        self._clamp_force = 0.0
        self._lift_off: np.ndarray | None = None
        self._returning = False
        self._recovering = False  # setting the swing foot down after a peel
        self._return_down = 0.0  # a return's way on down past its overshoot (`_return`)
        self._adhered_ticks = 0
        self._via: np.ndarray | None = None
        self._drive_v = 0.0
        self._flat_q: np.ndarray | None = None
        self._last_swing = Foot.FRONT
        # where the plan puts each foot before the current step (perception frame): the start
        # of the drive's end, then each step's target
        self._planned = {Foot.FRONT: np.eye(4), Foot.REAR: np.eye(4)}
        self._planned[Foot.FRONT][0, 3] = plan.drive_m
        self._planned[Foot.REAR][0, 3] = plan.drive_m - self.geo.foot_spacing_m
        self._goals: dict[int, np.ndarray] = {}
        self._clear_m = self.cfg.clearance_m  # the current transfer's height above its target
        self._reach = IKReach(self.ik, self.cfg.approach_m)

    # ------------------------------------------------------------------ helpers
    @property
    def done(self) -> bool:
        return self.phase is Phase.DONE

    @property
    def step(self) -> Step:
        return self.plan.steps[self.step_index]

    @property
    def swing(self) -> Foot:
        return Foot.FRONT if self.step.swing == "front" else Foot.REAR

    @property
    def goal(self) -> np.ndarray:
        """The current step's touch-down pose (4, 4), perception frame (`_step_goal`), fixed
        when the step first asks for it (its other foot has landed by then)."""
        if self.step_index not in self._goals:
            self._goals[self.step_index] = self._step_goal()
        return self._goals[self.step_index]

    def _step_goal(self) -> np.ndarray:
        """The plan's target kept beside the other foot as planned and, if the IK cannot
        reach it from where the other foot actually stands, pulled in or shifted across its
        face until it can (`controllers.step_goal`)."""
        cfg = self.cfg
        other = self.swing.other
        return step_goal(
            self.step.target,
            self.step.swing,
            self.pose[other],
            self._planned[other],
            self._reach,
            self._fits,
            cfg.feet_margin_m,
            cfg.pull_in_m,
            cfg.shift_m,
        )

    def _fits(self, pose: np.ndarray) -> bool:
        surface = self.plan.target if self.step.surface == 1 else self.plan.base
        return surface is not None and surface.foot_fits(pose, self.cfg.goal_margin_m)

    def _enter(self, phase: Phase, obs: Observation, note: str = "") -> None:
        self.phase = phase
        self._adhered_ticks = 0
        self._t0 = obs.time_s
        self.events.append((obs.time_s, f"{phase.value}{': ' + note if note else ''}"))

    def _elapsed(self, obs: Observation) -> float:
        return obs.time_s - (self._t0 if self._t0 is not None else obs.time_s)

    def _cmd(self, q: np.ndarray | None = None) -> Command:
        """The command for joint targets `q`, kept inside the joint ranges (a phase that holds
        the joints it measured can read a joint driven to its limit a hair past it: 6e-5 rad
        past joint 3's on bridge-span seed 1, which the guard clipped and counted)."""
        if q is not None:
            q = np.minimum(np.maximum(q, self._q_lo), self._q_hi)
        return Command(
            joint_target_rad=None if q is None else tuple(q),
            magnet_modes=(self.modes[0], self.modes[1]),
        )

    def adhered(self, obs: Observation, foot: Foot) -> bool:
        """This tick's reading of `foot`: touched, at contact, pulling."""
        f = obs.feet[foot]
        return (
            f.magnet_mode is T
            and f.gap_m <= self.cfg.confirm_gap_m
            and f.contact_force_n >= self.cfg.confirm_force_n
        )

    def confirmed(self, obs: Observation, foot: Foot) -> bool:
        """`adhered` for `confirm_ticks` ticks in a row (call once per tick)."""
        self._adhered_ticks = self._adhered_ticks + 1 if self.adhered(obs, foot) else 0
        return self._adhered_ticks >= self.cfg.confirm_ticks

    def _swing_in_base(self, q: np.ndarray) -> np.ndarray:
        return self.kin.swing_in_base(q, self.swing.other)

    def _target_in_base(self, pose_p: np.ndarray) -> np.ndarray:
        return invert(self.pose[self.swing.other]) @ pose_p

    # ------------------------------------------------------------------ the loop
    def update(self, obs: Observation) -> Command:
        cfg = self.cfg
        if self._q is None:
            self._q = np.asarray(obs.joint_pos_rad, float)
        if self._base_peeling(obs):
            return self._peeled(obs)
        p = self.phase
        if p is Phase.DRIVE:
            return self._drive(obs)
        if p is Phase.CLAMP:
            base = self.swing.other
            self.modes[base] = T
            if self.confirmed(obs, base):
                self._clamp_force = obs.feet[base].contact_force_n
                self._enter(Phase.RELEASE, obs, f"{base.name.lower()} confirmed")
                # staged: untouched first (the array backs off to 1 mm on its gap loop and its
                # pull drops to a third), released only then: retracting an array that still
                # holds at contact jams its lift against the pull
                self.modes[self.swing] = U
            elif self._elapsed(obs) > cfg.confirm_timeout_s:
                self.aborted, self.abort_reason = True, "base array did not adhere"
                self.modes = [U, U]
                self._enter(Phase.DONE, obs, self.abort_reason)
            return self._cmd()
        if p is Phase.RELEASE:
            if self._elapsed(obs) >= cfg.untouch_wait_s:
                self.modes[self.swing] = R
            if self._elapsed(obs) >= cfg.untouch_wait_s + cfg.release_wait_s:
                self._q = np.asarray(obs.joint_pos_rad, float)
                self._lift_off = self._swing_in_base(self._q)
                self._enter(Phase.LIFT, obs)
                self._lifted_more = False
                self._start_segment(_offset(self._lift_off, self._lift_height()), obs)
            return self._cmd(self._q)
        if p in (Phase.LIFT, Phase.TRANSFER, Phase.APPROACH, Phase.DESCEND):
            return self._swing(obs)
        if p is Phase.CONFIRM:
            if self.confirmed(obs, self.swing):
                self._landed(obs)
                return self._cmd(self._q)
            # press the sole onto the face: flat where it touched, a few millimetres in, so
            # that a foot that met the steel on one edge is turned flat instead of held tilted
            # by the stiff servos
            if self._elapsed(obs) > cfg.confirm_timeout_s:
                # In contact but not held: moving again could pry the base off. Stop here with
                # both arrays touched (the base still holds) and report.
                self.aborted = True
                self.abort_reason = "target array did not adhere (not steel?): stopped"
                self.modes = [T, T]
                self._q = np.asarray(obs.joint_pos_rad, float)
                self._enter(Phase.DONE, obs, self.abort_reason)
                return self._cmd(self._q)
            self._q = self.ik.step(self._q, self.swing.other, self._press_goal, self.dt)
            return self._cmd(self._q)
        if p is Phase.RETURN:
            return self._return(obs)
        if p is Phase.MOBILE:
            # both feet are down, so the arm is a closed chain: it takes the joints that put
            # both soles flat on one plane at the spacing they landed with (the mobile pose up
            # to the landing's error); the nominal home pose would strain the chain and pry a
            # foot off, and the landed joints leave a foot tilted once the arrays back off
            if self._flat_q is None:
                self._flat_q = self._flat_joints()
            self._q = self._flat_q
            self.modes = [U, U]
            if self._elapsed(obs) >= cfg.settle_s:
                self.succeeded = not self.aborted
                self._enter(Phase.DONE, obs)
            return self._cmd(self._q)
        return self._cmd()

    def _lift_height(self) -> float:
        """How far [m] the lift goes up along the lift-off's normal: `lift_m`, or where the
        lift's tracking (`_track`'s, run here ahead on the arm's model: the lift moves the
        commanded joints only) does not end there, the highest of `lift_m` times 5/6 .. 1/6
        whose tracking ends; none: `lift_m` as before.

        A lift's end pose the tracking never reaches makes its segment wait out
        `segment_timeout_s`: jump-random 935298437's step-3 lift, the rear foot off the slab
        with the front clamped on a steep wall and the arm stretched, got 39 of its 60 mm up
        and settled 3.0 mm and 0.5 deg off its reference beside a singular pose (one singular
        value of the task Jacobian 2.5e-4; over the 3 mm tracking lag, so the reference stayed
        there 12 s); the IK run to convergence from 62 starts gets no nearer than 6.4 mm and
        0.05 rad to the 60 mm pose. The posture weight, the speed limit and gravity play no
        part (without the posture task or at 5 rad/s the IK settles as far off; the lag is the
        IK's own model's). A pose the offline IK reaches is not enough: 456021552's lift
        settles the same way 18 mm up on the way to a 20 mm pose `ArmIK.reach` reaches.
        """
        cfg = self.cfg
        for k in range(6, 0, -1):
            h = cfg.lift_m * k / 6
            if self._lift_ends(_offset(self._lift_off, h)):
                return h
        return cfg.lift_m

    def _lift_ends(self, goal: np.ndarray, stall_s: float = 1.0) -> bool:
        """True if `_track`'s segment from the current joints to `goal` (base frame) ends, run
        on the arm's model; False once its reference has not moved on for `stall_s` [s] or
        after `segment_timeout_s`. Nothing of the jump's state changes (the IK's steps are not
        counted as control ticks)."""
        cfg = self.cfg
        q = np.asarray(self._q, float).copy()
        start = self._swing_in_base(q)
        dp, dr = pose_error(start, goal)
        segment = (start, goal, max(dp / cfg.cart_speed_m_s, dr / cfg.rot_speed_rad_s, 0.2))
        progress, still = 0.0, 0
        for _ in range(int(cfg.segment_timeout_s / self.dt)):
            q, progress, moved, reached = self._tracked(q, progress, segment, self.ik.limits)
            still = 0 if moved else still + 1
            if still * self.dt >= stall_s:
                return False
            if reached:
                return True
        return False

    def _flat_joints(self) -> np.ndarray:
        """Joints with the last-landed foot flat beside the other: same plane, yaw kept."""
        base = self._last_swing.other
        pose = self.kin.swing_in_base(self._q, base)
        yaw = float(np.arctan2(pose[1, 0], pose[0, 0]))
        flat = np.eye(4)
        flat[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
        flat[:2, 3] = pose[:2, 3]
        result = self.ik.reach(self._q, base, flat)
        return result.q if result.reachable else self._q

    def _landed(self, obs: Observation) -> None:
        q = np.asarray(obs.joint_pos_rad, float)
        swing = self.swing
        self._last_swing = swing
        landed = self.pose[swing.other] @ self.kin.swing_in_base(q, swing.other)
        # confirmed is clamped: the sole lies flat on the surface it landed on, whatever tilt
        # the joints read at contact (a foot that met the steel on an edge is pulled flat)
        self.pose[swing] = landed if self._returning else _onto_plane(landed, self.goal)
        if not self._returning:
            self._planned[swing] = self.step.target
        self._q = q
        self.events.append(
            (obs.time_s, f"step {self.step_index + 1} landed ({swing.name.lower()})")
        )
        if self._returning:
            self._enter(Phase.DONE, obs, "returned after abort")
            return
        self.step_index += 1
        if self.step_index >= len(self.plan.steps):
            self._enter(Phase.MOBILE, obs)
        else:
            self._enter(Phase.CLAMP, obs)

    def _drive(self, obs: Observation) -> Command:
        angles = [a for foot in obs.feet for a in foot.wheel_angle_rad]
        odo = float(np.mean(angles))
        if self._odo0 is None:
            self._odo0 = odo
        driven = (odo - self._odo0) * self.geo.wheel_radius_m
        remaining = self.plan.drive_m - driven
        if remaining <= 0.002:
            self.pose[Foot.FRONT][0, 3] = driven
            self.pose[Foot.REAR][0, 3] = driven - self.geo.foot_spacing_m
            if not self.plan.steps:  # a drive alone (a closer look)
                self._enter(Phase.DONE, obs, f"driven {driven:.3f} m")
                return self._cmd()
            self._enter(Phase.CLAMP, obs, f"at P_conv after {driven:.3f} m")
            return self._cmd()
        v = max(0.01, min(self.cfg.drive_speed_m_s, remaining * 2.0))
        # ramp up: a wheel step to full speed makes the wheels slip on low-friction steel
        v = min(v, self._drive_v + self.cfg.drive_accel_m_s2 * self.dt)
        self._drive_v = v
        w = v / self.geo.wheel_radius_m
        return Command(wheel_speed_rad_s=(w, w, w, w), magnet_modes=(U, U))
