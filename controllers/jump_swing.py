"""The swinging foot's way in the inch-worm jump (`controllers.inchworm`), from lift-off to
touch-down: lift, carry, approach and descent, each tracked as a Cartesian segment with the IK
(the reference held back while the foot lags it) or followed along straight legs in joint space
(the carry planned by `controllers.jump_paths`, the approach and descent along the descent
line)."""

from __future__ import annotations

import numpy as np

from controllers.arm_ik import pose_error
from controllers.hardware import Command, MagnetMode, Observation
from controllers.jump_config import Phase
from controllers.poses import _interp, _offset, _onto_plane

T = MagnetMode.TOUCHED


class SwingMotion:
    """The swing's phases and motion, mixed into `controllers.inchworm.InchwormJump` (whose
    state they read and move: joints `_q`, the segment, the joint path, the descent line)."""

    def _swing(self, obs: Observation) -> Command:
        """One tick of the swinging foot's way in `Phase.LIFT`, `TRANSFER`, `APPROACH` or
        `DESCEND` (called in those phases only: the last block is the descent's)."""
        cfg = self.cfg
        p = self.phase
        if p is Phase.LIFT:
            if self._track(obs) or self._elapsed(obs) > cfg.segment_timeout_s:
                lifted = self._swing_in_base(self._q)
                if not self._lifted_more and self._surface_clearance(lifted) < 0.0:
                    # lifted beside a higher surface (the target's edge within the path check's
                    # margin round it, as on a step up): no carry can start there; on up
                    self._lifted_more = True
                    self._start_segment(_offset(lifted, cfg.lift_more_m), obs)
                    return self._cmd(self._q)
                self._line = []
                waypoints = self._plan_transfer()
                if waypoints:
                    self._joint_path = self._joint_legs(waypoints)
                    self._enter(Phase.TRANSFER, obs, "in joint space")
                else:
                    self._enter(Phase.TRANSFER, obs)
                    self._via = self._via_pose()
                    self._start_segment(self._via, obs)
            return self._cmd(self._q)
        if p is Phase.TRANSFER and self._joint_path:
            if self._joint_step():
                # on along the descent line: down to the approach height at the carry's speed
                self._enter(Phase.APPROACH, obs, "along the descent line")
                self._joint_path = self._line_path(cfg.approach_m, np.inf, cfg.cart_speed_m_s)
            return self._cmd(self._q)
        if p is Phase.APPROACH and self._line:
            if self._joint_step():
                self._enter(Phase.DESCEND, obs, "along the descent line")
                self.modes[self.swing] = T  # array out first: it meets the steel before wheels
                legs = self._line_path(-np.inf, cfg.approach_m, cfg.descend_speed_m_s)
                # held at the line's end a moment: the foot lags its command
                self._joint_path = [*legs, (self._line[-1].q, cfg.contact_grace_s)]
            return self._cmd(self._q)
        if p is Phase.TRANSFER and self._via is not None:
            # the via pose need not be met exactly: on to the transfer pose once near it
            start, goal, duration = self._segment
            reached = self._track(obs)
            dp, _ = pose_error(self._swing_in_base(self._q), goal)
            if (
                reached
                or (self._elapsed(obs) >= duration and dp < cfg.via_tolerance_m)
                or (self._elapsed(obs) > duration + cfg.via_grace_s)
            ):
                self._via = None
                clear = _offset(self._target_in_base(self.goal), self._clear_m)
                self._start_segment(clear, obs)
            return self._cmd(self._q)
        if p is Phase.TRANSFER:
            # an intermediate pose too: near enough once its time is up (the approach that
            # follows is tracked tightly)
            reached = self._track(obs)
            dp, dr = pose_error(self._swing_in_base(self._q), self._segment[1])
            if self._elapsed(obs) >= self._segment[2] + cfg.via_grace_s:
                reached = reached or (dp < cfg.via_tolerance_m and dr < 0.1)
            if reached:
                self._enter(Phase.APPROACH, obs)
                above = _offset(self._target_in_base(self.goal), cfg.approach_m)
                self._start_segment(above, obs)
            elif self._elapsed(obs) > cfg.segment_timeout_s:
                self._abort(obs, "could not reach the transfer pose")
            return self._cmd(self._q)
        if p is Phase.APPROACH:
            reached = self._track(obs)
            if self._elapsed(obs) >= self._segment[2] + cfg.via_grace_s:
                # near a stretched (singular) arm the last millimetres may not come: close
                # enough above the face is enough, the descent goes on along its normal
                dp, dr = pose_error(self._swing_in_base(self._q), self._segment[1])
                reached = reached or (dp < cfg.approach_tolerance_m and dr < 0.03)
            if reached:
                self._enter(Phase.DESCEND, obs)
                self.modes[self.swing] = T  # array out first: it meets the steel before wheels
                goal = _offset(self._target_in_base(self.goal), -cfg.descend_overshoot_m)
                self._start_segment(goal, obs)
                self._segment = (
                    *self._segment[:2],
                    (cfg.approach_m + cfg.descend_overshoot_m) / cfg.descend_speed_m_s,
                )
            elif self._elapsed(obs) > cfg.segment_timeout_s:
                self._abort(obs, "could not reach the approach pose")
            return self._cmd(self._q)
        foot = obs.feet[self.swing]
        if foot.gap_m <= cfg.contact_gap_m or foot.contact_force_n >= cfg.contact_force_n:
            self._q = np.asarray(obs.joint_pos_rad, float)  # stop pushing
            self._joint_path, self._leg_from = [], None
            # the press turns the foot flat where it touched and pushes it `press_m` on
            # along the face's normal; toward the planned pose instead, the press also
            # drags the foot across the face by the landing's error (a centimetre at full
            # stretch), the chain strains and the base foot slides
            here = self._swing_in_base(self._q)
            face = self._target_in_base(self.goal).copy()
            face[:3, 3] = here[:3, 3]
            self._press_goal = _offset(_onto_plane(here, face), -cfg.press_m)
            self._enter(Phase.CONFIRM, obs, "contact")
            return self._cmd(self._q)
        if self._line:
            if self._joint_step():
                self._abort(obs, "no touch-down at the target")
            return self._cmd(self._q)
        if self._track(obs) or self._elapsed(obs) > cfg.segment_timeout_s:
            self._abort(obs, "no touch-down at the target")
        return self._cmd(self._q)

    def _start_segment(self, goal_base: np.ndarray, obs: Observation) -> None:
        start = self._swing_in_base(self._q)
        dp, dr = pose_error(start, goal_base)
        duration = max(dp / self.cfg.cart_speed_m_s, dr / self.cfg.rot_speed_rad_s, 0.2)
        self._segment = (start, goal_base, duration)
        self._progress = 0.0
        self._t0 = obs.time_s

    def _track(self, obs: Observation) -> bool:
        """One IK tick along the current segment; True once the end pose is reached."""
        self._q, self._progress, _, reached = self._tracked(self._q, self._progress, self._segment)
        return reached

    def _tracked(self, q: np.ndarray, progress: float, segment: tuple, limits: list | None = None):
        """One IK tick of `segment` (start, goal, duration [s]; base frame) from joints `q` at
        `progress` (0..1): (joints, progress, whether the reference moved on, whether the end
        pose is reached). `limits` as `ArmIK.step`'s (None: a control tick's, timed).

        The reference pose moves on by one tick's share of the segment only while the IK is
        within `track_lag_m` / `track_lag_rad` of it, so the foot follows the segment's line
        and keeps its orientation even where the joints' speed limit slows it down.
        """
        start, goal, duration = segment
        cfg = self.cfg
        lag_p, lag_r = pose_error(self._swing_in_base(q), _interp(start, goal, progress))
        moved = lag_p < cfg.track_lag_m and lag_r < cfg.track_lag_rad
        if moved:
            progress = min(1.0, progress + self.dt / duration)
        reference = _interp(start, goal, progress)
        q = self.ik.step(q, self.swing.other, reference, self.dt, limits)
        dp, dr = pose_error(self._swing_in_base(q), goal)
        return q, progress, moved, progress >= 1.0 and dp < 0.004 and dr < 0.03

    def _line_path(self, low_m: float, high_m: float, speed_m_s: float) -> list[tuple]:
        """The legs of `_line` whose lower end lies in [low_m, high_m) [m above the face], as
        (joints, duration [s]): the foot at `speed_m_s` along the normal, no joint faster
        than `transfer_speed_rad_s`."""
        legs = []
        for a, b in zip(self._line[:-1], self._line[1:], strict=True):
            if low_m - 1e-9 <= b.height_m < high_m - 1e-9:
                far = float(np.abs(b.q - a.q).max())
                dh = a.height_m - b.height_m
                legs.append((b.q, max(dh / speed_m_s, far / self.cfg.transfer_speed_rad_s)))
        return legs

    def _joint_legs(self, waypoints: list[np.ndarray]) -> list[tuple]:
        """Straight joint-space legs through `waypoints` from the current joints, as (joints,
        duration [s]): the fastest joint at `transfer_speed_rad_s`."""
        legs, q = [], self._q
        for w in waypoints:
            legs.append((w, float(np.abs(w - q).max()) / self.cfg.transfer_speed_rad_s))
            q = w
        return legs

    def _joint_step(self) -> bool:
        """Command the next tick along `_joint_path`'s legs; True once the last has ended."""
        if not self._joint_path:
            return True
        goal, duration = self._joint_path[0]
        if self._leg_from is None:
            self._leg_from, self._leg_s = np.asarray(self._q, float).copy(), 0.0
        self._leg_s = min(1.0, self._leg_s + self.dt / max(duration, 1e-9))
        self._q = self._leg_from + self._leg_s * (goal - self._leg_from)
        if self._leg_s >= 1.0:
            self._q = goal.copy()
            self._joint_path.pop(0)
            self._leg_from = None
        return not self._joint_path
