"""The inch-worm jump's recovery paths (`controllers.inchworm`): an abort's return to where
the swinging foot lifted off, and a base foot that starts to peel.

A touch-down that does not come in time aborts: the foot goes back to where it lifted off
(on down along the face's normal, up to `return_reach_m` more, until it meets the steel: a base
foot that has tilted puts the face lower than the arm's model does), is pressed flat there and
clamps (if it does not confirm within the confirmation timeout, the jump stops there, both
arrays touched); nothing else is ever released. An array that touches but does not adhere (not
steel) stops the jump where it is, both arrays touched: moving on could pry the base foot off.
A base foot that starts to lose its grip while the other swings stops the jump too, once the
swinging foot is back where it lifted off, set down and touched (not left released in the air);
a swinging array already touched and at the steel when the peel starts is kept (it is the hold
then), pressed flat where it is.
"""

from __future__ import annotations

import numpy as np

from controllers.hardware import Command, MagnetMode, Observation
from controllers.jump_config import Phase
from controllers.poses import _offset, _onto_plane

T, R = MagnetMode.TOUCHED, MagnetMode.RELEASED


class JumpRecovery:
    """Aborts, returns and peels, mixed into `controllers.inchworm.InchwormJump` (whose phase,
    magnet modes and segment they set)."""

    def _base_peeling(self, obs: Observation) -> bool:
        """The clamped foot is losing its grip (the arm is prying it off)."""
        if self._recovering or self.phase not in (
            Phase.LIFT,
            Phase.TRANSFER,
            Phase.APPROACH,
            Phase.DESCEND,
            Phase.RETURN,
        ):
            return False
        base = obs.feet[self.swing.other]
        floor = max(self.cfg.confirm_force_n, self.cfg.peel_fraction * self._clamp_force)
        weak = base.contact_force_n < floor or base.gap_m > self.cfg.peel_gap_m
        self._weak_ticks = self._weak_ticks + 1 if weak else 0
        return self._weak_ticks >= self.cfg.peel_ticks

    def _peeled(self, obs: Observation) -> Command:
        """The base foot is losing its grip: the swing foot goes back to where it lifted off
        (`_return`: via the pose above it), is touched and pressed flat, then the jump stops.
        The base stays touched throughout; the peel is not watched again during this recovery
        (stopping half-way would leave the swing foot released in the air, holding nothing)."""
        self._recovering = True
        self.modes[self.swing.other] = T
        self._q = np.asarray(obs.joint_pos_rad, float)
        self._joint_path, self._leg_from, self._line = [], None, []
        if self.modes[self.swing] is T and self._touching(obs.feet[self.swing]):
            # the swing array is already on the steel and pulling (set down on a return, or
            # touching down): it is the hold now; releasing it would leave only the peeling
            # base. It is pressed flat where it is and the jump stops there, both touched
            self.aborted, self._returning = True, True
            self.abort_reason = self.abort_reason or "base foot losing its grip: stopped"
            self._enter(Phase.RETURN, obs, "base foot losing its grip: swing foot held down")
            self._press_goal = _offset(self._swing_in_base(self._q), -self.cfg.press_m)
            self._return_stage, self._t0 = 2, obs.time_s
            return self._cmd(self._q)
        self._abort(obs, "base foot losing its grip: swing foot set down again")
        return self._cmd(self._q)

    def _touching(self, foot) -> bool:
        """An array at the steel: at contact by its gap, or with contact force (on an edge)."""
        return (
            foot.gap_m <= self.cfg.contact_gap_m or foot.contact_force_n >= self.cfg.contact_force_n
        )

    def _abort(self, obs: Observation, reason: str) -> None:
        self.aborted = True
        self.abort_reason = self.abort_reason or reason  # the first cause is the one to report
        self._returning = True
        self.modes[self.swing] = R
        self._enter(Phase.RETURN, obs, reason)
        self._start_segment(_offset(self._lift_off, self.cfg.approach_m), obs)
        self._return_stage = 0
        self._return_down = 0.0  # how far past the overshoot the return has gone on down

    def _return(self, obs: Observation) -> Command:
        cfg = self.cfg
        if self._return_stage == 0:
            if self._track(obs) or self._elapsed(obs) > cfg.segment_timeout_s:
                self._return_stage = 1
                self.modes[self.swing] = T
                self._start_segment(_offset(self._lift_off, -cfg.descend_overshoot_m), obs)
                self._segment = (
                    *self._segment[:2],
                    (cfg.approach_m + cfg.descend_overshoot_m) / cfg.descend_speed_m_s,
                )
            return self._cmd(self._q)
        if self._return_stage == 1:
            touching = self._touching(obs.feet[self.swing])
            reached = self._track(obs)
            if reached and not touching and self._return_down < cfg.return_reach_m - 1e-9:
                # at the goal in the arm's model but not on the steel: the base has tilted
                # (peeling, or on an edge) and the face is lower than the model puts it. On
                # down along the normal, a little at a time, up to `return_reach_m` more
                self._return_down += cfg.descend_overshoot_m
                deeper = _offset(self._lift_off, -cfg.descend_overshoot_m - self._return_down)
                self._start_segment(deeper, obs)
                self._segment = (
                    *self._segment[:2],
                    cfg.descend_overshoot_m / cfg.descend_speed_m_s,
                )
                return self._cmd(self._q)
            if touching or reached or self._elapsed(obs) > cfg.segment_timeout_s:
                self._q = np.asarray(obs.joint_pos_rad, float)
                # pressed flat onto the face it lifted off, as a landing is (a foot back on an
                # edge stays at 1.5 mm and never confirms)
                here = self._swing_in_base(self._q)
                face = self._lift_off.copy()
                face[:3, 3] = here[:3, 3]
                self._press_goal = _offset(_onto_plane(here, face), -cfg.press_m)
                self._return_stage = 2
                self._t0 = obs.time_s
            return self._cmd(self._q)
        if self.confirmed(obs, self.swing):
            self._enter(Phase.DONE, obs, "foot back at its start, clamped")
        elif self._elapsed(obs) > cfg.confirm_timeout_s:
            # back where it lifted off but not held: stop there, both arrays touched (the
            # base still holds; the other pulls on whatever it reaches)
            self._q = np.asarray(obs.joint_pos_rad, float)
            self._enter(Phase.DONE, obs, "foot back at its start, not confirmed: stopped")
        else:
            self._q = self.ik.step(self._q, self.swing.other, self._press_goal, self.dt)
        return self._cmd(self._q)
