"""Inspection scenarios `inspect-cross`, `-k`, `-l`, `-i`, `-t`: walk every bar of a flat layout.

The robot starts on the longest member, at its end (the scene's spawn), and the route ends at
the graph node farthest from that start. The robot software gets the structure map a mapping
front end would give it (top-down Xtion scans of the layout, `ara_sim.camera.structure_cloud`,
in its base frame) and does the rest itself: segmentation (Algorithm 3), the structure graph
(Algorithm 4), the shortest covering route (Algorithm 5), an RRT check of every leg on the
steel (Algorithm 6 inside RRT), then drives the legs and turns by pivot steps
(`planners.inspection`, `controllers.inspection`), every command through the safety guard.

Coverage is measured here, on the twin's ground truth: the bars' true centre lines, sampled
every centimetre; a sample counts once it has been inside a depth frame's valid returns (seen by
the camera: projected into the image, with a return within 3 cm of its true depth) or under the
robot's body (driven over: inside the rectangle from the front foot's front edge to the rear
foot's rear edge, as wide as a foot). `coverage` is the covered fraction of the total true bar
length; `coverage_seen` and `coverage_driven` give the two parts. Success: the run completed its
plan, coverage >= 0.99, no fall, no safety violation (no wheel ever touched anything but
steel), no guard intervention, no MuJoCo warning. A run the guard stops for a second ends there
in a safe hold (`controllers.inspection`), outcome "stopped" with the reason.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ara_sim.backends import make_backend
from ara_sim.camera import structure_cloud
from ara_sim.scenarios import RunOptions, outcome_header, register, session
from ara_sim.scenarios.jumps import fault_config
from controllers.safety import Guarded, SafetyGuard
from perception.cloud import PointCloud
from perception.errors import AraError
from perception.structure import fine_outline, segment_structure
from planners.footprint import Footprint
from planners.free_space import FreeSpace
from planners.graph import build_graph
from planners.inspection import plan_inspection
from planners.route import inspection_route
from planners.rrt import RRTParams, plan_member
from scenes.catalog import build_scene
from scenes.flat_bars import SHAPES

MAX_TIME_S = 600.0
CAMERA_HZ = 5.0
SAMPLE_M = 0.01
SEEN_TOL_M = 0.03
# What must stay over steel: each foot's magnet array (0.18 x 0.09 m, for its hold) and its
# wheels (0.08 m either side of the foot's centre line, at the foot's centre: models/ara.xml),
# not the whole 0.21 x 0.19 m housing: a 0.18 x 0.18 m box per foot, the array's length exactly
# (along the foot the array's ends reach an edge long before the wheels do) and the wheels with
# 1 cm to spare across. A 1 cm margin along the foot too kept the feet 2 cm short of every bar's
# end, which on a short layout driven rear-first into its ends (inspect-l seed 0) was 1.3 % of
# the bar length neither seen nor driven over.
WHEEL_AND_ARRAY = Footprint(
    foot_length_m=0.16, foot_width_m=0.16, wheel_dx_m=0.0, wheel_dy_m=0.08, margin_m=0.01
)


class CoverageTracker:
    """Which true centre-line samples have been seen by the camera or driven over."""

    def __init__(self, backend, spec):
        self.twin = backend.twin
        self.camera = backend.camera
        samples, lengths, heights = [], [], []
        self.bar_of: list[str] = []  # the id of the bar each sample lies on
        for bar in spec.truth.bars:
            a, b = np.asarray(bar.p0, float), np.asarray(bar.p1, float)
            n = max(2, int(np.ceil(np.linalg.norm(b - a) / SAMPLE_M)) + 1)
            f = (np.arange(n) + 0.5) / n  # cell centres: each stands for length / n
            samples.append(a + f[:, None] * (b - a))
            lengths.append(np.full(n, np.linalg.norm(b - a) / n))
            heights.append(np.full(n, bar.z_top))  # a bridge's parts lie at different heights
            self.bar_of.extend([bar.id] * n)
        self.xy = np.concatenate(samples)
        self.weight = np.concatenate(lengths)
        self.points = np.c_[self.xy, np.concatenate(heights)]
        self.z = self.points[:, 2]
        self.seen = np.zeros(len(self.xy), bool)
        self.driven = np.zeros(len(self.xy), bool)
        self.cam_id = self.twin.model.camera("ara/xtion").id

    def update(self, obs) -> None:
        f, _ = self.twin.foot_pose(0)
        r, _ = self.twin.foot_pose(1)
        axis = f[:2] - r[:2]
        span = float(np.linalg.norm(axis))
        if span > 1e-6:
            u = axis / span
            rel = self.xy - r[:2]
            s = rel @ u
            t = rel @ np.array([-u[1], u[0]])
            half_l, half_w = 0.105, 0.095
            # on the steel the feet stand on (a part of another height is not driven over)
            level = np.abs(self.z - min(f[2], r[2])) <= 0.02
            self.driven |= (s >= -half_l) & (s <= span + half_l) & (np.abs(t) <= half_w) & level
        if obs.depth is not None and obs.depth.valid and obs.depth.depth_m is not None:
            self._seen(obs.depth)

    def _seen(self, frame) -> None:
        d = self.twin.data
        rot = d.cam_xmat[self.cam_id].reshape(3, 3) @ np.diag([1.0, -1.0, -1.0])
        pc = (self.points - d.cam_xpos[self.cam_id]) @ rot
        z = pc[:, 2]
        fx, fy, cx, cy = frame.intrinsics
        ok = z > 0.05
        u = np.where(ok, fx * pc[:, 0] / np.where(ok, z, 1) + cx, -1)
        v = np.where(ok, fy * pc[:, 1] / np.where(ok, z, 1) + cy, -1)
        h, w = frame.depth_m.shape
        ui, vi = np.round(u).astype(int), np.round(v).astype(int)
        inside = ok & (ui >= 0) & (ui < w) & (vi >= 0) & (vi < h)
        idx = np.flatnonzero(inside)
        depth = frame.depth_m[vi[idx], ui[idx]]
        hit = (depth > 0) & (np.abs(depth - z[idx]) <= SEEN_TOL_M)
        self.seen[idx[hit]] = True

    def fraction(self, mask: np.ndarray, bars: set[str] | None = None) -> float:
        """The covered share of the true bar length (of the bars `bars` only, if given)."""
        weight = self.weight
        if bars is not None:
            weight = weight * np.isin(np.asarray(self.bar_of), list(bars))
        return float(weight[mask].sum() / weight.sum())


class _Tracked:
    """The guarded robot software, with the twin-side coverage tracker watching each tick and
    its switching decisions handed to the recorder."""

    def __init__(self, controller, tracker: CoverageTracker, run, recorder=None):
        self.controller = controller
        self.tracker = tracker
        self.run = run
        self.recorder = recorder

    @property
    def done(self) -> bool:
        return self.controller.done

    def update(self, obs):
        self.tracker.update(obs)
        command = self.controller.update(obs)
        if self.run.pending is not None:
            decision, frame = self.run.pending
            self.run.pending = None
            if self.recorder is not None:
                self.recorder.log_perception(decision, frame=frame)
        return command


def plan_from_map(points: np.ndarray, seed: int, rear_xy=(-0.5, 0.0)) -> dict:
    """The robot software's planning: segmentation, graph, route, RRT check, manoeuvres."""
    world = map_structure(points, seed)
    graph = world["graph"]
    start = graph.nearest_node(np.asarray(rear_xy))
    end = graph.farthest_node(graph.positions()[start])
    return {**world, **plan_route(world, start, end, seed)}


def map_structure(points: np.ndarray, seed: int) -> dict:
    """Segmentation (Algorithm 3), the structure graph (Algorithm 4) and the free space of a
    structure map in the robot's base frame; AraError if it holds no structure."""
    seg, outline, reason, steel_xy = segment_structure(PointCloud(points, "robot"), seed=seed)
    if seg is None:
        raise AraError(f"no structure in the map: {reason}")
    graph = build_graph(seg.clusters, outline)
    steel = fine_outline(steel_xy)
    one_foot = FreeSpace(steel, footprint=replace(WHEEL_AND_ARRAY, foot_offset_m=0.0))
    return {
        "segmentation": seg,
        "graph": graph,
        "steel": steel,
        "free_space": FreeSpace(steel, footprint=WHEEL_AND_ARRAY),
        "feet_ok": lambda f, r: one_foot.valid_pose(*f) and one_foot.valid_pose(*r),
    }


def plan_route(
    world: dict,
    start,
    end,
    seed: int,
    tail=(),
    end_lead: str | None = None,
    centre_legs: bool = False,
    end_past_m: float = 0.3,
    lead_in_first: bool = False,
) -> dict:
    """The route from graph node `start` to `end` (Algorithm 5), then on through the points
    `tail` ((k, 2), not graph nodes), its manoeuvres (`end_lead`, `centre_legs`, `end_past_m`
    and `lead_in_first`: see `planners.inspection.plan_inspection`) and an RRT check of every
    leg."""
    graph, seg, free = world["graph"], world["segmentation"], world["free_space"]
    route = inspection_route(graph, start, end)
    pos = graph.positions()
    route_xy = np.array([pos[n] for n in route.order] + [np.asarray(p, float) for p in tail])
    kinds = [_kind(graph, seg, n) for n in route.order] + ["end"] * len(tail)
    plan = plan_inspection(
        route_xy,
        free,
        kinds,
        end_lead=end_lead,
        centre_legs=centre_legs,
        end_past_m=end_past_m,
        lead_in_first=lead_in_first,
    )
    rrt = [plan_member(free, a, b, RRTParams(seed=seed)) for a, b in plan.legs]
    return {"route": route, "plan": plan, "rrt": rrt}


def _kind(graph, seg, node) -> str:
    """A node's kind, with a cross area's centre told apart from a bar's: "junction"."""
    data = graph.graph.nodes[node]
    kind = data.get("kind", "end")
    clusters = {c.id: c.kind for c in seg.clusters}
    if kind == "centre" and any(clusters.get(c) == "cross" for c in data.get("clusters", ())):
        return "junction"
    return kind


def run_inspect(shape: str, options: RunOptions) -> dict:
    from controllers.inspection import InspectionRun  # noqa: PLC0415 (robot software)

    spec = build_scene(shape, options.seed)
    config = fault_config(options)
    config = type(config)(**{**config.__dict__, "camera_rate_hz": CAMERA_HZ})
    backend = make_backend(options.backend, spec, config)
    if "extrinsics-off" in options.faults:
        from ara_sim.scenarios.jumps import extrinsics_error  # noqa: PLC0415

        backend.camera.extrinsics_error = extrinsics_error(2.0, 0.01)
    wall0 = time.perf_counter()
    points = structure_cloud(spec, seed=options.seed)
    try:
        planning = plan_from_map(points, options.seed)
    except AraError as exc:  # the robot software found no workable plan: it stays put
        return _no_plan(shape, options, str(exc), time.perf_counter() - wall0)
    plan = planning["plan"]
    plan_wall_s = time.perf_counter() - wall0
    guard = SafetyGuard()
    run = InspectionRun(plan, planning["feet_ok"], backend.control_period_s, guard=guard)
    guarded = Guarded(run, guard)
    tracker = CoverageTracker(backend, spec)
    with session(backend, options, f"inspect-{shape}") as recorder:
        if recorder is not None:
            _record_plan(recorder, points, planning)
        from ara_sim.runner import run_loop  # noqa: PLC0415

        stats = run_loop(backend, _Tracked(guarded, tracker, run, recorder), MAX_TIME_S, recorder)
        if recorder is not None:
            for t, text in run.events:
                recorder.log_transition(t, "inspect", text)
    safety = backend.safety
    warnings = backend.warnings()
    covered = tracker.seen | tracker.driven
    coverage = tracker.fraction(covered)
    success = (
        run.succeeded
        and coverage >= 0.99
        and safety.falls == 0
        and safety.total_violations == 0
        and guarded.guard.total == 0
        and warnings == 0
        and not stats.timed_out
    )
    rrt_ok = sum(p is not None for p in planning["rrt"])
    return {
        **outcome_header(f"inspect-{shape}", options, success, safety, guarded.guard),
        "jumps_attempted": 0,
        "jumps_succeeded": 0,
        "refused": 0,
        "coverage": coverage,
        "coverage_seen": tracker.fraction(tracker.seen),
        "coverage_driven": tracker.fraction(tracker.driven),
        "route_length_m": float(planning["route"].length),
        "legs": len(plan.legs),
        "pivots_planned": plan.pivots,
        "legs_skipped": len(plan.skipped),
        "pivots_done": run.pivots_done,
        "rrt_legs_ok": f"{rrt_ok}/{len(plan.legs)}",
        "driven_m": run.driven_m,
        "switching_checks": len(run.decisions),
        "switching_refusals": run.switching_refusals,
        "outcome": "completed" if run.succeeded else ("stopped" if run.failed else "running"),
        "reason": run.reason,
        "plan_wall_s": plan_wall_s,
        "mujoco_warnings": warnings,
        "sim_time_s": stats.sim_time_s,
        "wall_time_s": time.perf_counter() - wall0,
        "timed_out": stats.timed_out,
    }


def _no_plan(shape: str, options: RunOptions, reason: str, wall_s: float) -> dict:
    return {
        "scenario": f"inspect-{shape}",
        "seed": options.seed,
        "faults": list(options.faults),
        "success": False,
        "falls": 0,
        "safety_violations": 0,
        "violations": {},
        "guard_interventions": {},
        "jumps_attempted": 0,
        "jumps_succeeded": 0,
        "refused": 0,
        "coverage": 0.0,
        "route_length_m": None,
        "outcome": "no plan",
        "reason": reason,
        "mujoco_warnings": 0,
        "sim_time_s": 0.0,
        "wall_time_s": wall_s,
        "timed_out": False,
    }


def _record_plan(recorder, points: np.ndarray, planning: dict) -> None:
    """Navigation layers in the recording (map frame = the base frame at spawn)."""
    twin = recorder.twin if hasattr(recorder, "twin") else None
    if twin is not None:
        pos, rot = twin.foot_pose(0)
        pose = np.eye(4)
        pose[:3, :3], pose[:3, 3] = rot, pos
        recorder.set_navigation_frame(pose)
    recorder.log_structure_cloud(points)
    recorder.log_segmentation(planning["segmentation"])
    recorder.log_graph(planning["graph"])
    recorder.log_route(planning["route"], planning["graph"])
    recorder.log_rrt_paths([p for p in planning["rrt"] if p is not None])


def _register(shape: str) -> None:
    @register(
        f"inspect-{shape}",
        f"perceive, graph, route and drive every bar of a {shape.upper()} flat-bar layout",
    )
    def _run(options: RunOptions) -> dict:
        return run_inspect(shape, options)


for _shape in SHAPES:
    _register(_shape)
del _shape
