"""Scenario `bridge-span`: inspect a bridge span part by part, jumping where the parts meet.

The span (`scenes.bridge`) is a truss of flat bars in parts; the next part lies `step_m` higher
(or lower) across a splice. The robot software knows the span's axis (it faces along it at the
start) and how many parts there are, and on arriving on each part it gets that part's structure
map from a mapping front end (top-down Xtion scans over the part, `ara_sim.camera.
structure_cloud`, in its base frame where it stands; what the scans see of the next part lies
at another height and the segmentation keeps to the plane the robot stands on). `SpanRun`
then plans the part (`ara_sim.scenarios.bridge_parts`: as in inspect, a covering route from
where it stands, which on every part but the last ends lined up facing the splice), drives it
(`controllers.inspection.InspectionRun`), and at the line-up jumps the splice
(`ara_sim.scenarios.bridge_splice.SpliceJump`) or refuses before any magnet changes. On the
next part the robot is mapped again where it stands; straight after the jump the rear foot is
lifted and set down again in the mobile pose, and a foot the jump left off its member is set
back onto the member's middle (`bridge_parts.reseat_pivot`, at most `MAX_RESEATS` pivots, the
part mapped again after each); its route starts at the node nearest the front foot (the rear
one stands at the part's very edge). Travel is up the step (part 0 to the higher part 1):
that is the span the scene builds and the robot starts on. A drive the edge guard stops
within `BLOCKED_TOLERANCE_M` of its goal counts as arrived.

Coverage is tracked on the truth over the whole run, as in inspect (per bar at its own height;
driven over only on the steel the feet stand on). Success: every part's route completed and
every jump landed (both feet on the next part's steel, ground truth), coverage >= 0.99, no
fall, no safety violation, no guard intervention, no MuJoCo warning. A failed step ends the run
in the state the failing layer leaves (a safe hold or a refused jump): the robot never goes on.

A map on which no route plans (a scan's noise can shape a truss corner's cross area so that
no pivot there keeps the feet on the mapped steel: one scan of fourteen taken about where seed
6 stood on part 1) is scanned again where the robot stands, at most `MAX_REMAPS` times, before
the run stops.

Seeds 0 and 6 of the default span used to stop on part 1 right after the jump: the re-seat
straightened the arm the jump had left bent (joints 3 and 4 at +-0.6 rad) about the measured
joint 1, which set the rear foot 7 cm across the chord and the robot 6 deg off the span, and the
edge guard refused the part's first transverse drive twice. A pivot now swings its foot from
where it stands (`controllers.pivot`). Seed 8 used to stop on part 0: coming down the first
transverse member to the truss corner, the rear foot's turn there would have swept its corner
past the mapped end of the steel, so it stopped 13 cm short of the node, and the swing (aimed
onto the diagonal's line) left the robot 11 deg off the diagonal with the rear foot 9.6 cm off
its centre line; the edge guard stopped the drive along it 0.24 m short of its goal (the map's
centre lines were right: the diagonal's within 1.1 cm and 0.4 deg of the truth). Such a base
foot is now set onto the line too by a second pivot (`planners.inspection`, `SEAT_M`); seed 8
completes.

Measured on this machine (`ara-sim run`, two BLAS threads): seeds 0, 1, 3, 4, 6, 7, 8, 9, 10 and
11 complete (coverage 1.0 on every part, no fall, no safety violation, no guard intervention).
Seeds 2 and 5 stop safely in the splice jump: seed 5's aborts (the base foot losing its grip,
the swing foot set down again), as on main. Seed 2's was refused on main (no foot placement on
the target ahead): the target taken was a plane 6 mm down, the ground beside the chord, whose
sliver seen through the splice gap reached into the path 5 mm nearer than the next part; the
target is now never level with the base where another is seen (`bridge_splice._level`), and seed
2's jump is planned and aborts as seed 5's does. Session 7's machine gave other results at the
splice (2 and 5 completed, 9 was refused; here 9 completes, on main and on the commit that
reported it too): the splice jump is where these runs turn on small differences of arithmetic.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ara_sim.backends import make_backend
from ara_sim.camera import structure_cloud
from ara_sim.scenarios import RunOptions, outcome_header, register, session
from ara_sim.scenarios.bridge_parts import STANDOFF_M, plan_part, reseat_pivot
from ara_sim.scenarios.bridge_splice import SpliceJump
from ara_sim.scenarios.inspect import CAMERA_HZ, CoverageTracker, _record_plan
from ara_sim.scenarios.jumps import LINE_SEARCH_ITERATIONS, extrinsics_error, fault_config
from controllers.hardware import Command, MagnetMode, Observation
from controllers.inspection import InspectionRun
from controllers.kinematics import Foot
from controllers.safety import Guarded, SafetyGuard
from controllers.steer import RobotPose
from perception.errors import AraError
from planners.inspection import InspectionPlan
from scenes.bridge import BridgeParams, build_bridge

MAX_TIME_S = 2400.0
SETTLE_S = 1.0  # still in mobile mode before the jump mission looks
# a drive the steel-edge guard stops this close to its goal counts as arrived: backing onto a
# part's start corner right after a jump, the guard stopped the rear foot 7 cm short of the
# corner's centre (the estimate's few centimetres of error near the steel's end)
BLOCKED_TOLERANCE_M = 0.08
MAX_RESEATS = 2  # feet set back onto their members on arriving on a part (the front, the rear)
MAX_REMAPS = 2  # a map on which no route plans is scanned again this many times (see above)
HOLD = Command(magnet_modes=(MagnetMode.UNTOUCHED, MagnetMode.UNTOUCHED))


# --- robot software: a span, part after part --------------------------------------------------


class SpanRun:
    """The robot software across a span of `parts` parts: map, inspect, jump, map, inspect...

    `mapper()` is the mapping front end: the structure map (N, 3) of the part the robot stands
    on, in its base frame there. Commands go through `guard` (a controllers.safety.SafetyGuard)
    by the caller; the inspection runs watch it as in inspect.
    """

    def __init__(self, parts: int, mapper, control_period_s: float, seed: int = 0, guard=None):
        self.parts = parts
        self.mapper = mapper
        self.dt = control_period_s
        self.seed = seed
        self.guard = guard
        self.part = 0
        self.stage = "map"
        self.plans: list[dict] = []  # one per part planned: the planning and its map points
        self.runs: list = []  # the InspectionRun of each part
        self.missions: list[SpliceJump] = []
        self.reseat_runs: list = []  # a foot set back onto its member after a jump, per part
        self._reseated: list[int] = []  # the part of each re-seat
        self._remapped: list[int] = []  # the part of each map scanned again
        self.parts_completed = 0
        self.failed = False
        self.reason = ""
        self.events: list[tuple[float, str]] = []
        self._since = 0.0
        self._hold = HOLD

    @property
    def done(self) -> bool:
        return self.failed or self.stage == "done"

    @property
    def succeeded(self) -> bool:
        return self.stage == "done" and not self.failed

    @property
    def wants_depth(self) -> bool:
        if self.stage == "jump":
            return self.missions[-1].wants_depth
        return True

    @property
    def pending(self):
        return self.runs[-1].pending if self.stage == "inspect" else None

    @pending.setter
    def pending(self, value) -> None:
        if self.runs:
            self.runs[-1].pending = value

    def _fail(self, obs: Observation, reason: str) -> None:
        self.failed = True
        self.reason = reason
        self.events.append((obs.time_s, f"stopped: {reason}"))

    def update(self, obs: Observation) -> Command:
        if self.done:
            return self._hold
        if self.stage == "map":
            return self._map(obs)
        if self.stage == "inspect":
            return self._inspect(obs)
        if self.stage == "reseat":
            return self._reseat(obs)
        if self.stage == "settle":
            if obs.time_s - self._since >= SETTLE_S:
                # the map's steel end, 1 cm nearer for the line-up's pose error
                end = STANDOFF_M - 0.01
                mission = SpliceJump(self.dt, seed=self.seed + 1000 * self.part, base_end_m=end)
                self.missions.append(mission)
                self.stage = "jump"
                self.events.append((obs.time_s, f"part {self.part}: jump mission"))
            return self._hold
        return self._jump(obs)

    def _map(self, obs: Observation) -> Command:
        points = self.mapper()
        last = self.part == self.parts - 1
        # where the rear foot is: from the arm's kinematics, the front foot at the origin
        pose = RobotPose()
        pose.update(obs)
        rear = pose.foot(Foot.REAR)[:2]
        # after a jump the rear foot stands at the part's very edge: the route starts at the
        # node nearest the front foot (a pivot about a foot at the edge straight after landing
        # did not land the other foot on the member)
        start_xy = rear if self.part == 0 else pose.foot(Foot.FRONT)[:2]
        try:
            planning = plan_part(points, self.seed + 1000 * self.part, start_xy, last)
        except AraError as exc:
            if self._remapped.count(self.part) < MAX_REMAPS:
                self._remapped.append(self.part)
                self.events.append((obs.time_s, f"part {self.part}: no plan ({exc}): map again"))
                return self._hold
            self._fail(obs, f"part {self.part}: {exc}")
            return self._hold
        if self.part > 0 and self._reseated.count(self.part) < MAX_RESEATS:
            front = pose.foot(Foot.FRONT)
            first = self.part not in self._reseated  # straight after the jump
            pivot = reseat_pivot(
                planning["steel"], planning["feet_ok"], front, pose.rear, always=first
            )
            if pivot is not None:
                # the arm back in the mobile pose, a foot the jump set off the member back
                # onto it (`reseat_pivot`), then map again from there
                self._reseated.append(self.part)
                self.reseat_runs.append(
                    InspectionRun(
                        InspectionPlan((), (pivot,), 0.0),
                        planning["feet_ok"],
                        self.dt,
                        guard=self.guard,
                    )
                )
                self.stage = "reseat"
                self.events.append(
                    (
                        obs.time_s,
                        f"part {self.part}: re-seat about the {pivot.base} foot",
                    )
                )
                return self._hold
        self.plans.append({**planning, "points": points})
        run = InspectionRun(
            planning["plan"],
            planning["feet_ok"],
            self.dt,
            guard=self.guard,
            blocked_tolerance_m=BLOCKED_TOLERANCE_M,
            reseat=True,
        )
        self.runs.append(run)
        self.stage = "inspect"
        self.events.append((obs.time_s, f"part {self.part}: mapped and planned"))
        return self._hold

    def _advance(self, run, obs: Observation, failing: str) -> tuple[Command, bool | None]:
        """One tick of an inspection run: its command and None while it runs, then whether
        it ended well (the hold it left is kept; a failed run fails the span, `failing` and
        the run's reason saying why)."""
        cmd = run.update(obs)
        if not run.done:
            return cmd, None
        self._hold = run._hold or HOLD
        if run.failed:
            self._fail(obs, f"part {self.part}: {failing}{run.reason}")
            return cmd, False
        return cmd, True

    def _reseat(self, obs: Observation) -> Command:
        cmd, ok = self._advance(self.reseat_runs[-1], obs, "re-seat failed: ")
        if ok:
            self.stage = "map"
        return cmd

    def _inspect(self, obs: Observation) -> Command:
        cmd, ok = self._advance(self.runs[-1], obs, "")
        if not ok:
            return cmd
        self.parts_completed += 1
        self.events.append((obs.time_s, f"part {self.part}: route completed"))
        if self.part == self.parts - 1:
            self.stage = "done"
        else:
            self.stage = "settle"
            self._since = obs.time_s
        return cmd

    def _jump(self, obs: Observation) -> Command:
        mission = self.missions[-1]
        cmd = mission.update(obs)
        if not mission.done:
            return cmd
        self._hold = cmd
        if mission.outcome != "succeeded":
            why = mission.refusal.reason if mission.refusal else mission.jump.abort_reason
            self._fail(obs, f"jump from part {self.part} {mission.outcome}: {why}")
            return cmd
        self.events.append((obs.time_s, f"part {self.part}: jumped"))
        self.part += 1
        self.stage = "map"
        return cmd


# --- the twin side: the mapping front end, coverage, the verdict ------------------------------


def _part_view(spec, k: int, pos: np.ndarray, yaw: float):
    """The scene with part k's bars as the scan's extent and the robot's pose as the frame."""
    truth = spec.truth
    part = truth.extras["parts"][k]
    bars = [b for b in truth.bars if b.id in set(part["bars"])]
    surfaces = [
        s for s in truth.steel_surfaces if abs(float(s.offset) - float(part["z_top"])) < 1e-6
    ]
    spawn = {"pos": [float(pos[0]), float(pos[1]), float(part["z_top"])], "yaw": float(yaw)}
    return replace(spec, truth=replace(truth, bars=bars, steel_surfaces=surfaces, spawn=spawn))


def _part_under(spec, twin) -> int:
    """The part whose steel the front foot stands on (nearest in height)."""
    z = float(twin.foot_pose(0)[0][2])
    parts = spec.truth.extras["parts"]
    return min(range(len(parts)), key=lambda k: abs(float(parts[k]["z_top"]) - z))


def _on_part(spec, twin, k: int, foot: int, tol_m: float = 0.01) -> bool:
    """Foot `foot` flat on part k's steel (ground truth)."""
    z_top = float(spec.truth.extras["parts"][k]["z_top"])
    pos, rot = twin.foot_pose(foot)
    if rot[2, 2] < np.cos(np.radians(10)):
        return False
    return any(
        s.contains(pos, tol_m)
        for s in spec.truth.steel_surfaces
        if abs(float(s.offset) - z_top) < 1e-6
    )


def run_bridge_span(options: RunOptions, params: BridgeParams | None = None) -> dict:
    spec = build_bridge(options.seed, params)
    parts = spec.truth.extras["parts"]
    config = replace(fault_config(options), camera_rate_hz=CAMERA_HZ)
    backend = make_backend(options.backend, spec, config)
    twin = backend.twin
    twin.model.opt.ls_iterations = max(int(twin.model.opt.ls_iterations), LINE_SEARCH_ITERATIONS)
    if "extrinsics-off" in options.faults:
        backend.camera.extrinsics_error = extrinsics_error(2.0, 0.01)
    wall0 = time.perf_counter()
    scans = []

    def mapper() -> np.ndarray:
        k = _part_under(spec, twin)
        pos, rot = twin.foot_pose(0)
        yaw = float(np.arctan2(rot[1, 0], rot[0, 0]))
        view = _part_view(spec, k, pos, yaw)
        scans.append(k)
        return structure_cloud(view, seed=options.seed * 16 + len(scans))

    guard = SafetyGuard()
    run = SpanRun(len(parts), mapper, backend.control_period_s, options.seed, guard=guard)
    guarded = Guarded(run, guard)
    tracker = CoverageTracker(backend, spec)
    with session(backend, options, "bridge-span") as recorder:
        from ara_sim.runner import run_loop  # noqa: PLC0415

        stats = run_loop(
            backend, _SpanTracked(guarded, tracker, run, recorder), MAX_TIME_S, recorder
        )
        if recorder is not None:
            for t, text in run.events:
                recorder.log_transition(t, "bridge-span", text)
    safety = backend.safety
    warnings = backend.warnings()
    covered = tracker.seen | tracker.driven
    coverage = tracker.fraction(covered)
    landed = [
        all(_on_part(spec, twin, k + 1, f) for f in (0, 1)) if k + 1 == run.part else True
        for k in range(len(run.missions))
    ]
    jumps_ok = sum(m.outcome == "succeeded" for m in run.missions) if all(landed) else 0
    success = (
        run.succeeded
        and run.parts_completed == len(parts)
        and coverage >= 0.99
        and safety.falls == 0
        and safety.total_violations == 0
        and guard.total == 0
        and warnings == 0
        and not stats.timed_out
    )
    part_bars = [set(p["bars"]) for p in parts]
    return {
        **outcome_header("bridge-span", options, success, safety, guard),
        "jumps_attempted": sum(m.jump is not None for m in run.missions),
        "jumps_succeeded": jumps_ok,
        "refused": sum(m.outcome == "refused" for m in run.missions),
        "coverage": coverage,
        "coverage_seen": tracker.fraction(tracker.seen),
        "coverage_driven": tracker.fraction(tracker.driven),
        "coverage_per_part": [tracker.fraction(covered, bars) for bars in part_bars],
        "parts": len(parts),
        "parts_completed": run.parts_completed,
        "route_length_m": float(sum(p["route"].length for p in run.plans)),
        "plan_length_m": float(sum(p["plan"].length_m for p in run.plans)),
        "legs": sum(len(p["plan"].legs) for p in run.plans),
        "pivots_planned": sum(p["plan"].pivots for p in run.plans),
        "pivots_done": sum(r.pivots_done for r in run.runs),
        "reseats": sum(r.reseats for r in run.runs) + len(run.reseat_runs),
        "remaps": len(run._remapped),
        "driven_m": float(sum(r.driven_m for r in run.runs)),
        "jump_outcomes": [m.outcome for m in run.missions],
        "jump_steps": [len(m.plan.steps) if m.plan else 0 for m in run.missions],
        "outcome": "completed" if run.succeeded else ("stopped" if run.failed else "running"),
        "reason": run.reason,
        "mujoco_warnings": warnings,
        "sim_time_s": stats.sim_time_s,
        "wall_time_s": time.perf_counter() - wall0,
        "timed_out": stats.timed_out,
    }


class _SpanTracked:
    """The guarded span run with the coverage tracker watching each tick; each part's plan and
    the switching decisions handed to the recorder."""

    def __init__(self, controller, tracker: CoverageTracker, run: SpanRun, recorder=None):
        self.controller = controller
        self.tracker = tracker
        self.run = run
        self.recorder = recorder
        self._logged = 0

    @property
    def done(self) -> bool:
        return self.controller.done

    @property
    def wants_depth(self) -> bool:
        return self.run.wants_depth

    def update(self, obs):
        self.tracker.update(obs)
        command = self.controller.update(obs)
        if self.recorder is not None:
            while self._logged < len(self.run.plans):
                planning = self.run.plans[self._logged]
                _record_plan(self.recorder, planning["points"], planning)
                self._logged += 1
            pending = self.run.pending
            if pending is not None:
                self.run.pending = None
                self.recorder.log_perception(pending[0], frame=pending[1])
        return command


@register(
    "bridge-span",
    "inspect a two-part truss span: map each part on arrival, drive its bars, jump the 7 cm splice",
    backends=("sim",),
)
def bridge_span(options: RunOptions) -> dict:
    return run_bridge_span(options)
