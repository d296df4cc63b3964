"""An inspection run: the planned drives and pivot steps, executed one after the other.

The plan (`planners.inspection.plan_inspection`, in the map frame: the robot's base frame when
it planned) becomes `controllers.steer.LineDrive` and `controllers.pivot.PivotStep` in turn, on
one `RobotPose` (front foot from wheel odometry, rear from the arm's kinematics). A drive
stopped by the steel-edge guard short of its goal, or a pivot that could not land, ends the run
where it is, in mobile mode (or with both feet clamped if a foot could not land back): the robot
never drives on into the unknown. A pivot's swing is aimed afresh from the pose estimate when
it starts, so the foot lands on the next member's centre line (`planners.inspection.aim_landing`).

Every `switch_every_s` the switching decision S (Eq. 3.1: plane, foot area, height, from
`perception.switching`) is evaluated on a camera frame and kept in `decisions`; on one plane
it should say mobile, and the run counts the frames where it did not (`switching_refusals`):
they are logged, not acted on (the route already keeps the robot on its plane).

Given the safety guard its commands pass through (`guard`), the run watches it: when the guard
has changed every command for `guard_stop_s` in a row (wheels held back at a foot that no
longer sees steel, say), the manoeuvre cannot go on, and the run ends there in a safe hold:
wheels stopped, both arrays touched, the joints where they are, the reason reported. Without
this the drive kept asking for wheel speed the guard kept refusing until the run timed out.

With `reseat`, a drive the steel-edge guard stops before it has moved (after a pivot that set
a foot a few centimetres off a narrow member: the guard checks the feet ahead with that offset)
is retried once after a re-seat: the trailing foot lifted and set down on the drive's line by
a pivot about the lead foot, aimed as any pivot is.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable

import numpy as np

from controllers.hardware import Command, MagnetMode, Observation
from controllers.kinematics import Foot
from controllers.pivot import MAX_SWING_RAD, PivotStep
from controllers.steer import LineDrive, RobotPose, SteerConfig, wrap
from perception.switching import decide_from_camera
from planners.inspection import Drive, InspectionPlan, Pivot, aim_landing

T, U = MagnetMode.TOUCHED, MagnetMode.UNTOUCHED
FEET = {"front": Foot.FRONT, "rear": Foot.REAR}


class InspectionRun:
    def __init__(
        self,
        plan: InspectionPlan,
        footprint_ok: Callable[[np.ndarray, np.ndarray], bool],
        control_period_s: float = 0.02,
        steer: SteerConfig | None = None,
        blocked_tolerance_m: float = 0.02,
        switch_every_s: float = 2.0,
        guard=None,
        guard_stop_s: float = 1.0,
        max_aim_rad: float = np.radians(15.0),
        reseat: bool = False,
    ):
        self.plan = plan
        self.footprint_ok = footprint_ok
        self.dt = control_period_s
        self.steer = steer or SteerConfig()
        self.blocked_tolerance_m = blocked_tolerance_m
        self.pose = RobotPose()
        self.index = 0
        self.current = None
        self.failed = False
        self.reason = ""
        self.events: list[tuple[float, str]] = []
        self.pivots_done = 0
        self.driven_m = 0.0
        self._hold: Command | None = None
        self.switch_every_s = switch_every_s
        self.decisions: list[tuple[float, bool]] = []
        self.pending = None  # (decision, frame) not yet handed to a recorder
        self._last_switch = -float("inf")
        self.guard = guard  # a controllers.safety.SafetyGuard, or None
        self.guard_stop_s = guard_stop_s
        self.max_aim_rad = max_aim_rad
        self._guard_seen: Counter = Counter()
        self._guard_since: float | None = None  # time of the first of the guard's run of changes
        self.reseat = reseat
        self.reseats = 0
        self._reseated: set[int] = set()  # drives already retried after a re-seat
        self._reseating = False

    @property
    def done(self) -> bool:
        return self.failed or self.index >= len(self.plan.actions)

    @property
    def succeeded(self) -> bool:
        return not self.failed and self.index >= len(self.plan.actions)

    def _start(self, action, obs: Observation) -> None:
        if isinstance(action, Drive):
            self.current = LineDrive(
                self.pose,
                FEET[action.lead],
                action.origin,
                action.direction,
                action.stop_at,
                self.footprint_ok,
                self.steer,
                self.dt,
            )
            note = f"drive {action.lead} leading {action.stop_at:.2f} m"
        else:
            angle = self._aimed(action)
            self.current = PivotStep(self.pose, FEET[action.base], angle, steer=self.steer)
            note = (
                f"pivot about the {action.base} foot by {np.degrees(angle):.1f} deg "
                f"(planned {np.degrees(action.angle_rad):.1f})"
            )
        self.events.append((obs.time_s, f"action {self.index}: {note}"))

    def _aimed(self, pivot: Pivot) -> float:
        """The swing that lands the foot on the next leg's centre line from where the base foot
        is now (`planners.inspection.aim_landing`, as the planner aimed it from where it put
        the feet: a few centimetres of drift put the landed foot that much off the member, at
        a narrow bar's edge); the plan's angle where the line is out of reach or the aim would
        move the landing by more than `max_aim_rad`."""
        if pivot.line_origin is None or pivot.line_direction is None:
            return pivot.angle_rad
        base = self.pose.foot(FEET[pivot.base])[:2]
        rel = self.pose.foot(FEET[pivot.base].other)[:2] - base
        start = float(np.arctan2(rel[1], rel[0]))
        planned = start + pivot.angle_rad
        to = aim_landing(
            base,
            pivot.line_origin,
            pivot.line_direction,
            np.array([np.cos(planned), np.sin(planned)]),
            float(np.linalg.norm(rel)),
        )
        if to is None:
            return pivot.angle_rad
        correction = wrap(float(np.arctan2(to[1], to[0])) - planned)
        angle = pivot.angle_rad + correction
        if abs(correction) > self.max_aim_rad or abs(angle) > MAX_SWING_RAD:
            return pivot.angle_rad
        return angle

    @property
    def switching_refusals(self) -> int:
        return sum(not s for _, s in self.decisions)

    def _switching(self, obs: Observation) -> None:
        frame = obs.depth
        if frame is None or not frame.valid or obs.time_s - self._last_switch < self.switch_every_s:
            return
        self._last_switch = obs.time_s
        decision = decide_from_camera(frame.points_camera_m, frame.camera_to_base)
        self.decisions.append((obs.time_s, bool(decision.S)))
        self.pending = (decision, frame)

    def update(self, obs: Observation) -> Command:
        self._switching(obs)
        if not self.done:
            self._watch_guard(obs)
        if self.done:
            return self._hold or Command(magnet_modes=(U, U))
        if self.current is None:
            self._start(self.plan.actions[self.index], obs)
        cmd = self.current.update(obs)
        if self.current.done:
            self._finish(obs, cmd)
        return cmd

    def _finish(self, obs: Observation, cmd: Command) -> None:
        action = self.plan.actions[self.index]
        if self._reseating:
            self._reseating = False
            self.events.extend(self.current.events)
            if self.current.failed:
                self._fail(obs, f"re-seat before action {self.index} failed", cmd)
                return
            self.current = None  # the drive again, from the re-seated feet
            self._hold = Command(joint_target_rad=cmd.joint_target_rad, magnet_modes=(U, U))
            return
        if isinstance(action, Drive):
            self.driven_m += self.current.travelled_m
            short = self.current.remaining()
            if (
                self.current.blocked
                and short > self.blocked_tolerance_m
                and self.reseat
                and self.current.travelled_m < 0.01
                and self.index not in self._reseated
            ):
                self._start_reseat(action, obs)
                return
            if self.current.blocked and short > self.blocked_tolerance_m:
                self._fail(
                    obs, f"the steel ends {short:.2f} m before the goal of action {self.index}", cmd
                )
                return
        else:
            self.events.extend(self.current.events)
            if self.current.failed:
                self._fail(obs, f"pivot {self.index} failed: {self.current.events[-1][1]}", cmd)
                return
            self.pivots_done += 1
        self.index += 1
        self.current = None
        self._hold = Command(joint_target_rad=cmd.joint_target_rad, magnet_modes=(U, U))

    def _start_reseat(self, drive: Drive, obs: Observation) -> None:
        """A drive the edge guard stopped before it moved (a foot a few centimetres off the
        member after a pivot): the trailing foot is lifted and set down again on the drive's
        line (a pivot about the lead foot aimed onto it, `_aimed`), then the drive is tried
        once more."""
        self._reseated.add(self.index)
        self.reseats += 1
        pivot = Pivot(
            drive.lead, 0.0, self.pose.foot(FEET[drive.lead])[:2], drive.origin, drive.direction
        )
        angle = self._aimed(pivot)
        self.current = PivotStep(self.pose, FEET[drive.lead], angle, steer=self.steer)
        self._reseating = True
        self.events.append(
            (
                obs.time_s,
                f"action {self.index}: blocked at once, re-seat by {np.degrees(angle):.1f} deg",
            )
        )

    def _watch_guard(self, obs: Observation) -> None:
        """End the run in a safe hold once the guard has changed `guard_stop_s` of commands in a
        row (it changed the previous tick's command when its counts grew since then)."""
        if self.guard is None:
            return
        counts = Counter(self.guard.violations)
        grown = counts - self._guard_seen
        self._guard_seen = counts
        if not grown:
            self._guard_since = None
            return
        if self._guard_since is None:
            self._guard_since = obs.time_s - self.dt
        if obs.time_s - self._guard_since < self.guard_stop_s - 1e-9:
            return
        kinds = ", ".join(sorted(grown))
        self.failed = True
        self.reason = (
            f"the guard stopped action {self.index} ({kinds}) for {self.guard_stop_s:.1f} s: "
            "safe hold"
        )
        self.events.append((obs.time_s, f"stopped: {self.reason}"))
        self._hold = Command(joint_target_rad=tuple(obs.joint_pos_rad), magnet_modes=(T, T))

    def _fail(self, obs: Observation, reason: str, cmd: Command) -> None:
        self.failed = True
        self.reason = reason
        self.events.append((obs.time_s, f"stopped: {reason}"))
        self._hold = Command(joint_target_rad=cmd.joint_target_rad, magnet_modes=cmd.magnet_modes)
