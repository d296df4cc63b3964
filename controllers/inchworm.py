"""The inch-worm jump (thesis 3.2, Fig. 5.4), executed step by step through a `Backend`.

Given a `planners.jump.JumpPlan` (poses in the perception frame), the controller drives to the
convenient pose P_conv, then for every step: clamps the base foot (touched) and waits until its
adhesion is confirmed (gap at contact and contact force present), releases the swinging foot,
lifts it with mink differential IK in the loop (`controllers.arm_ik`), carries it above the
target, descends along the target's normal, touches down, and confirms the new adhesion before
the next step may release anything. After the last step both arrays go untouched and the
arm returns to the mobile pose.

Adhesion counts as confirmed only when it holds for several ticks in a row (one tick at contact
force can be the edge of a tilted foot). After touch-down the foot is pressed a few millimetres
into the face toward its planned pose, which turns a foot that met the steel on one edge flat.
The swinging array backs off to untouched before it is released. The carry to the transfer
pose above the target moves in joint space: the joints that land the foot are solved before it
moves (from the current joints and the planner's seeds), with the descent line above the target
on their branch (`controllers.descent_line`: joints for the foot every few millimetres along
the target's normal, each solved from the last); the carry ends at the line's top, and the
approach and the descent follow the line in joint space (tracked with the IK tick by tick, the
descent onto a target tilted 11-23 deg drifted onto another branch and stalled at a singular
arm 3 cm above the face). The straight joint path to the line's top, through a via pose if need
be, or one found by a seeded RRT-connect (`controllers.joint_search`), is checked to keep the
foot 2.5 cm out of the known steel (base and target), above the lowest known steel, and clear of
the other foot (`controllers.steel_clearance`); only if none is found do the carry, approach
and descent track Cartesian poses with the IK, through a via pose kept clear of the target
plane. A foot lifted beside a higher surface (within the path check's margin round a step's
edge) lifts on before its carry is planned.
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

import enum
from dataclasses import dataclass

import numpy as np

from controllers.arm_ik import ArmIK, pose_error
from controllers.descent_line import LinePoint, descent_line
from controllers.hardware import Command, MagnetMode, Observation
from controllers.joint_search import rrt_connect, shortcut
from controllers.kinematics import ArmKinematics, Foot, home_arm, invert
from controllers.reach import APPROACH_M, IK_SEEDS, IKReach
from controllers.robot import RobotGeometry
from controllers.steel_clearance import FOOT_POINTS, KnownSteel, feet_apart
from controllers.step_goal import step_goal
from planners.jump import JumpPlan, Step
from planners.surfaces import FOOT_LENGTH_M

T, U, R = MagnetMode.TOUCHED, MagnetMode.UNTOUCHED, MagnetMode.RELEASED


@dataclass(frozen=True)
class JumpConfig:
    # adhesion is confirmed when the array is touched, its gap at most `confirm_gap_m` and its
    # contact force at least `confirm_force_n` for `confirm_ticks` ticks in a row: one tick at
    # 300 N can be an edge of a tilted foot, which then lets go when the other foot lifts
    confirm_force_n: float = 600.0
    confirm_gap_m: float = 0.0012
    confirm_ticks: int = 5
    contact_gap_m: float = 0.002
    contact_force_n: float = 150.0  # or this much contact force: touching (maybe on an edge)
    confirm_timeout_s: float = 2.0
    press_m: float = 0.004  # after contact the foot is pressed this far into the surface
    untouch_wait_s: float = 0.3
    release_wait_s: float = 0.7
    lift_m: float = 0.06
    approach_m: float = APPROACH_M
    clearance_m: float = 0.07  # the transfer ends this far out along the target's normal
    min_transfer_m: float = 0.02  # or, where the descent line is shorter, as low as this
    via_tolerance_m: float = 0.02  # the transfer's via pose counts as passed this close
    via_grace_s: float = 2.0
    approach_tolerance_m: float = 0.01  # the approach pose counts as reached this close, late
    cart_speed_m_s: float = 0.12
    rot_speed_rad_s: float = 0.45
    descend_speed_m_s: float = 0.03
    descend_overshoot_m: float = 0.02
    return_reach_m: float = 0.06  # a return may go on down this much past its overshoot
    contact_grace_s: float = 0.3  # a descent line's end is held this long before aborting
    segment_timeout_s: float = 12.0
    settle_s: float = 0.6
    drive_speed_m_s: float = 0.08
    drive_accel_m_s2: float = 0.2
    peel_fraction: float = 0.55  # base force below this share of its force at clamping: stop
    peel_gap_m: float = 0.0015
    peel_ticks: int = 2  # consecutive ticks: a real peel builds up, a transient does not
    # a segment's reference pose advances only while the IK follows it this closely: where the
    # arm's joints saturate at 0.5 rad/s (near a singular or folded pose) the foot keeps to
    # the straight line and its orientation instead of cutting the corner
    track_lag_m: float = 0.003
    track_lag_rad: float = 0.017
    transfer_speed_rad_s: float = 0.4  # joint-space transfer: the fastest joint's speed
    surface_margin_m: float = 0.025  # a transfer's foot stays this far out of the steel
    turn_clearance_m: float = 0.12  # a foot turning to face the target does so this far off it
    feet_margin_m: float = 0.01  # a transfer's foot keeps this far from the other foot
    # joint-space path search (RRT-connect) when no via clears: a rear foot crossing from the
    # slab to the far side of the front foot on a wall took 4,400-10,700 iterations (jump-random
    # seeds 1812265911, 456021552, 2129353160, 2093173102); a search that ends sooner is the same
    search_iterations: int = 12000
    search_step_rad: float = 0.3
    search_resolution_rad: float = 0.05  # a leg is checked this densely
    lift_more_m: float = 0.08  # a transfer may first rise this much higher above its lift-off
    goal_margin_m: float = 0.01  # a step's target moved off the plan keeps this inside steel
    pull_in_m: float = 0.015  # an unreachable target may come this much nearer the other foot
    shift_m: float = 0.02  # or, still unreachable, move this much across its face


class Phase(enum.Enum):
    DRIVE = "drive"
    CLAMP = "clamp"
    RELEASE = "release"
    LIFT = "lift"
    TRANSFER = "transfer"
    APPROACH = "approach"
    DESCEND = "descend"
    CONFIRM = "confirm"
    MOBILE = "mobile"
    RETURN = "return"
    DONE = "done"


def _interp(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    """Pose between a and b (4, 4): position linear, rotation along the geodesic."""
    out = np.eye(4)
    out[:3, 3] = (1 - s) * a[:3, 3] + s * b[:3, 3]
    rel = a[:3, :3].T @ b[:3, :3]
    angle = np.arccos(np.clip((np.trace(rel) - 1) / 2, -1.0, 1.0))
    if angle < 1e-9:
        out[:3, :3] = a[:3, :3]
        return out
    axis = np.array([rel[2, 1] - rel[1, 2], rel[0, 2] - rel[2, 0], rel[1, 0] - rel[0, 1]])
    norm = np.linalg.norm(axis)
    if norm < 1e-9:  # 180 degrees: any perpendicular axis
        w, v = np.linalg.eigh(rel + rel.T)
        axis = v[:, np.argmax(w)]
    else:
        axis = axis / norm
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    th = s * angle
    out[:3, :3] = a[:3, :3] @ (np.eye(3) + np.sin(th) * k + (1 - np.cos(th)) * k @ k)
    return out


def _onto_plane(pose: np.ndarray, plane_pose: np.ndarray) -> np.ndarray:
    """`pose` (4, 4) laid flat on the plane through `plane_pose` (its z axis the normal): the
    position projected onto the plane, z along the normal, the heading kept in the plane."""
    n, o = plane_pose[:3, 2], plane_pose[:3, 3]
    out = np.eye(4)
    x = pose[:3, 0] - (pose[:3, 0] @ n) * n
    x /= np.linalg.norm(x)
    out[:3, :3] = np.column_stack([x, np.cross(n, x), n])
    out[:3, 3] = pose[:3, 3] - ((pose[:3, 3] - o) @ n) * n
    return out


def _offset(pose: np.ndarray, along_z: float) -> np.ndarray:
    out = pose.copy()
    out[:3, 3] = pose[:3, 3] + along_z * pose[:3, 2]
    return out


class InchwormJump:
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

    def _start_segment(self, goal_base: np.ndarray, obs: Observation) -> None:
        start = self._swing_in_base(self._q)
        dp, dr = pose_error(start, goal_base)
        duration = max(dp / self.cfg.cart_speed_m_s, dr / self.cfg.rot_speed_rad_s, 0.2)
        self._segment = (start, goal_base, duration)
        self._progress = 0.0
        self._t0 = obs.time_s

    def _track(self, obs: Observation) -> bool:
        """One IK tick along the current segment; True once the end pose is reached.

        The reference pose moves on by one tick's share of the segment only while the IK is
        within `track_lag_m` / `track_lag_rad` of it, so the foot follows the segment's line
        and keeps its orientation even where the joints' speed limit slows it down.
        """
        start, goal, duration = self._segment
        cfg = self.cfg
        here = self._swing_in_base(self._q)
        lag_p, lag_r = pose_error(here, _interp(start, goal, self._progress))
        if lag_p < cfg.track_lag_m and lag_r < cfg.track_lag_rad:
            self._progress = min(1.0, self._progress + self.dt / duration)
        reference = _interp(start, goal, self._progress)
        self._q = self.ik.step(self._q, self.swing.other, reference, self.dt)
        dp, dr = pose_error(self._swing_in_base(self._q), goal)
        return self._progress >= 1.0 and dp < 0.004 and dr < 0.03

    def _via_pose(self) -> np.ndarray:
        """Halfway from the lifted pose to the transfer pose, kept clear of the target plane.

        Going straight, a foot turning to face a wall sweeps its nose (and camera) through the
        wall it starts next to; over a step it skims the edge. The via point is the midway pose
        (position and rotation) moved out along the target's normal until the foot's centre is
        a half foot length plus the clearance from the target plane.
        """
        cfg = self.cfg
        target = self._target_in_base(self.goal)
        clear = _offset(target, self._clear_m)
        via = _interp(self._swing_in_base(self._q), clear, 0.5)
        n, o = target[:3, 2], target[:3, 3]
        need = FOOT_LENGTH_M / 2 + cfg.clearance_m
        short = need - float(n @ (via[:3, 3] - o))
        if short > 0:
            via[:3, 3] = via[:3, 3] + short * n
        return via

    def _plan_transfer(self) -> list[np.ndarray]:
        """Joint waypoints from the lifted foot to the transfer pose, or [] (Cartesian then).

        Tracking the transfer in Cartesian space, the IK can fold the arm into a joint stop on
        the way (a yaw joint at 2.95 rad, the foot short of its goal). Instead the joints that
        put the foot on the target are found first (from the current joints and the planner's
        seeds), with the descent line above it on their branch (`controllers.descent_line`);
        the transfer ends at the line's top and the approach and descent follow the line. The
        arm moves straight in joint space, through a via pose if the direct path passes a
        plane or the base foot. Sets `_line` to the chosen end's line.
        """
        base = self.swing.other
        target = self._target_in_base(self.goal)
        q0 = np.asarray(self._q, float)
        self._clear_m, lines = self._transfer_ends(q0, target)
        clear = _offset(target, self._clear_m)
        lifted = self.kin.swing_in_base(q0, base)
        if self._surface_clearance(lifted) < 0.0:
            return []
        lines.sort(key=lambda line: float(np.abs(line[0].q - q0).max()))
        for vias in self._via_candidates(lifted, target, clear):
            for line in lines:
                q1 = line[0].q
                qs = self._via_joints(q0, vias, q1)
                if qs is not None and self._path_clear([q0, *qs, q1]):
                    self._line = line
                    return [*qs, q1]
        # no straight joint path clears the steel (the foot would swing through an edge):
        # search the joint space for one (RRT-connect, seeded: the same run, the same path)
        for line in lines[:2]:
            path = self._search_path(q0, line[0].q)
            if path:
                self._line = line
                return path
        return []

    def _transfer_ends(self, q0: np.ndarray, target: np.ndarray) -> tuple[float, list]:
        """The transfer pose's height above the target and the descent lines that start there.

        Each line (`descent_line`, highest point first) is on the branch of joints that put
        the foot on the target (from the current joints or one of the planner's seeds) and
        reaches `clearance_m` above it. A foot landing at the arm's full stretch (the mobile
        spacing: the arm straight between the pillars) cannot rise that far above its target;
        its transfer ends at the approach height instead, where the planner checked that it
        can, or lower, at the top of the highest line, down to `min_transfer_m`. Each line is
        cut to start at the height returned.
        """
        base = self.swing.other
        lines, landed = [], []
        for seed in (q0, *(self.ik_home + k for k in IK_SEEDS)):
            land = self.ik.reach(seed, base, target)
            if not land.reachable or any(np.abs(land.q - q).max() < 1e-3 for q in landed):
                continue  # seeds often converge on the same joints: one line for them
            landed.append(land.q)
            line = descent_line(
                self.ik, base, target, land.q, self.cfg.clearance_m, self.cfg.descend_overshoot_m
            )
            if line:
                lines.append(line)
        # a line reaching neither (on its branch the arm meets a joint's stop or a singular
        # stretch a few centimetres up: the planner's approach pose was on another branch)
        # ends the transfer at its top, if that is at least `min_transfer_m` above the face
        tops = sorted(
            {line[0].height_m for line in lines if line[0].height_m < self.cfg.approach_m},
            reverse=True,
        )
        lowest = self.cfg.min_transfer_m - 1e-9
        for height in (self.cfg.clearance_m, self.cfg.approach_m, *(h for h in tops if h > lowest)):
            ends: list[list[LinePoint]] = []
            for line in lines:
                if line[0].height_m < height - 1e-9:
                    continue
                cut = [p for p in line if p.height_m <= height + 1e-9]
                # lines from different landings often meet on the way up: one of each (the
                # path search below tries the first two)
                if all(np.abs(cut[0].q - end[0].q).max() > 0.01 for end in ends):
                    ends.append(cut)
            if ends:
                return height, ends
        return self.cfg.clearance_m, []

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

    def _search_path(self, q0: np.ndarray, q1: np.ndarray) -> list[np.ndarray]:
        """Joint waypoints from q0 to q1 (q0 excluded) whose straight legs all stay clear, by
        bidirectional RRT-connect in the joint ranges, shortcut afterwards; [] if none."""
        cfg = self.cfg
        base = self.swing.other
        ends = (self.kin.swing_in_base(q, base) for q in (q0, q1))
        need = min(cfg.surface_margin_m, *(self._surface_clearance(p) - 0.002 for p in ends))
        if need < 0.0:
            return []
        lo = self.kin.range[:, 0] + 0.05
        hi = self.kin.range[:, 1] - 0.05

        def free(q: np.ndarray) -> bool:
            pose = self.kin.swing_in_base(q, base)
            return self._surface_clearance(pose) >= need and self._feet_apart(pose)

        def leg_free(a: np.ndarray, b: np.ndarray) -> bool:
            n = max(1, int(np.ceil(np.abs(b - a).max() / cfg.search_resolution_rad)))
            return all(free(a + s * (b - a)) for s in np.linspace(0.0, 1.0, n + 1)[1:])

        rng = np.random.default_rng(self.step_index)
        path = rrt_connect(
            q0, q1, leg_free, lo, hi, rng, cfg.search_iterations, cfg.search_step_rad
        )
        return shortcut(path, leg_free, rng)[1:] if path else []

    def _via_candidates(self, lifted: np.ndarray, target: np.ndarray, clear: np.ndarray):
        """Via poses to try, fewest first: none; the midway pose kept off the target plane;
        backed off along the target's normal, then turned to face it farther out than the
        transfer pose (a foot starting next to a wall turns where it cannot touch it)."""
        yield []
        mid = self._via_pose()
        yield [mid]
        higher = _offset(lifted, self.cfg.lift_more_m)  # up off the surface it lifted from
        yield [higher]
        yield [higher, mid]
        n, o = target[:3, 2], target[:3, 3]
        pts = (lifted @ FOOT_POINTS.T).T[:, :3]
        backoff = max(0.0, self.cfg.turn_clearance_m - float(((pts - o) @ n).min()))
        back = lifted.copy()
        back[:3, 3] = lifted[:3, 3] + backoff * n
        out = _offset(clear, self.cfg.turn_clearance_m)
        yield [back, out]
        yield [out]

    def _via_joints(self, q0: np.ndarray, vias: list[np.ndarray], q1: np.ndarray):
        """Joints for each via pose, each solved from the previous joints (or the end's)."""
        base = self.swing.other
        out, q = [], q0
        for via in vias:
            for seed in (q, q1, 0.5 * (q + q1)):
                hit = self.ik.reach(seed, base, via)
                if hit.reachable:
                    break
            else:
                return None
            out.append(hit.q)
            q = hit.q
        return out

    def _surface_clearance(self, pose: np.ndarray) -> float:
        """How far [m] the swing foot's housing at `pose` (base frame) is out of the known
        steel and above its lowest point (`KnownSteel.clearance`); negative where not."""
        return self._steel.clearance(self.pose[self.swing.other] @ pose)

    def _feet_apart(self, pose: np.ndarray) -> bool:
        """The swing foot at `pose` (base frame) keeps `feet_margin_m` from the base foot."""
        return feet_apart(pose, self.cfg.feet_margin_m)

    def _path_clear(self, waypoints: list[np.ndarray], n: int = 16) -> bool:
        """Every sampled pose of the straight joint path through `waypoints` keeps the foot
        `surface_margin_m` out of the steel (less only where its end is nearer: the transfer
        pose of a foot landing by an edge, or its start) and clear of the other foot."""
        base = self.swing.other
        ends = (self.kin.swing_in_base(waypoints[k], base) for k in (0, -1))
        need = min(self.cfg.surface_margin_m, *(self._surface_clearance(p) - 0.002 for p in ends))
        if need < 0.0:
            return False
        for a, b in zip(waypoints[:-1], waypoints[1:], strict=True):
            for s in np.linspace(0.0, 1.0, n + 1)[1:]:
                pose = self.kin.swing_in_base(a + s * (b - a), base)
                if self._surface_clearance(pose) < need or not self._feet_apart(pose):
                    return False
        return True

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

    def _abort(self, obs: Observation, reason: str) -> None:
        self.aborted = True
        self.abort_reason = self.abort_reason or reason  # the first cause is the one to report
        self._returning = True
        self.modes[self.swing] = R
        self._enter(Phase.RETURN, obs, reason)
        self._start_segment(_offset(self._lift_off, self.cfg.approach_m), obs)
        self._return_stage = 0
        self._return_down = 0.0  # how far past the overshoot the return has gone on down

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

    # ------------------------------------------------------------------ the loop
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
                self._start_segment(_offset(self._lift_off, cfg.lift_m), obs)
            return self._cmd(self._q)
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
        if p is Phase.DESCEND:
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
