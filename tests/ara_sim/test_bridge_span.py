"""The bridge-span scenario, judged on the scene's ground truth.

Truth: the parts' true bars and splice (`scenes.bridge`), the twin's safety monitor, the robot
software's guard. The planning tests check the line-up against the true chord and splice edge;
the jump-step test checks every landing against an exact polygon of the narrow member.
"""

from dataclasses import replace

import numpy as np
import pytest
import shapely

from ara_sim import ConfigError
from ara_sim.backends import make_backend
from ara_sim.camera import structure_cloud
from ara_sim.scenarios import RunOptions, all_scenarios
from ara_sim.scenarios.bridge_parts import SPACING_M, STANDOFF_M, plan_part, reseat_pivot
from ara_sim.scenarios.bridge_span import SpanRun, _part_under, _part_view, run_bridge_span
from ara_sim.scenarios.bridge_splice import SpliceJump, onto_seen
from ara_sim.scenarios.inspect import CAMERA_HZ, WHEEL_AND_ARRAY
from ara_sim.scenarios.jumps import fault_config
from ara_sim.sim_backend import SimBackend, SimConfig
from controllers.arm_ik import ArmIK
from controllers.hardware import Command, FootState, MagnetMode, Observation
from controllers.kinematics import Foot
from controllers.reach import IKReach
from controllers.safety import GuardConfig, Guarded, SafetyGuard
from controllers.steer import RobotPose
from perception.boundary import to_plane_2d
from planners.free_space import FreeSpace
from planners.inspection import Drive, aim_landing
from planners.jump import JumpPlan, Step
from planners.surfaces import FOOT_LENGTH_M, FOOT_WIDTH_M, Surface, foot_pose
from scenes.bridge import BridgeParams, build_bridge
from tests.controllers.test_pivot import _bent_in_line
from tests.planners.feet_replay import pivot_feet


def test_bridge_span_is_registered():
    assert "bridge-span" in all_scenarios()


def test_bridge_parameters_out_of_range_are_one_config_error():
    for params in (
        BridgeParams(step_m=0.3),
        BridgeParams(panels=(1, 3)),
        BridgeParams(panel_length_m=(0.5, 1.0)),
        BridgeParams(splice_gap_m=0.2),
    ):
        with pytest.raises(ConfigError):
            run_bridge_span(RunOptions(seed=0), params)


def _final_feet(plan) -> tuple[np.ndarray, np.ndarray]:
    """Front and rear foot after the plan's last drive (feet SPACING_M apart on its line)."""
    drive = next(a for a in reversed(plan.actions) if isinstance(a, Drive))
    lead = drive.goal
    other = lead - SPACING_M * drive.direction
    return (lead, other) if drive.lead == "front" else (other, lead)


@pytest.mark.parametrize("seed", [0, 2])
def test_the_first_part_ends_lined_up_on_a_chord_facing_the_splice(seed):
    spec = build_bridge(seed)
    truth = spec.truth
    spawn = np.asarray(truth.spawn["pos"], float)
    points = structure_cloud(_part_view(spec, 0, spawn, 0.0), seed=seed)
    planning = plan_part(points, seed, (-SPACING_M, 0.0), last=False)
    front, rear = _final_feet(planning["plan"])
    front_w, rear_w = front + spawn[:2], rear + spawn[:2]
    # facing the next part (+x), in line, on a true chord's centre line
    assert front_w[0] - rear_w[0] == pytest.approx(SPACING_M, abs=1e-6)
    assert abs(front_w[1] - rear_w[1]) < 1e-6
    half = truth.params["width_m"] / 2
    assert min(abs(front_w[1] - half), abs(front_w[1] + half)) < 0.03
    # STANDOFF_M short of the true end of the part's steel
    end = truth.extras["parts"][0]["x_range"][1] + BridgeParams().member_width_m / 2
    assert end - front_w[0] == pytest.approx(STANDOFF_M, abs=0.03)


def _strip_surface(z: float) -> tuple[Surface, shapely.Polygon]:
    """A seen target: a 0.3 m member along x from x = 0.8 to 2.0 at y in [-0.15, 0.15], with a
    0.3 m transverse member across it at its near end (y up to 0.8), height z."""
    steel = shapely.union_all(
        [shapely.box(0.8, -0.15, 2.0, 0.15), shapely.box(0.8, -0.15, 1.1, 0.8)]
    )
    normal = np.array([0.0, 0.0, 1.0])
    origin = np.array([1.0, 0.0, z])
    ring = np.asarray(steel.exterior.coords)
    xy = to_plane_2d(np.c_[ring, np.full(len(ring), z)], origin, normal)
    return Surface(normal, origin, shapely.Polygon(xy), 1000), steel


def _footprint(pose: np.ndarray) -> shapely.Polygon:
    """The foot's housing seen from above, along its own axes (a turned foot included)."""
    c, ex, ey = pose[:2, 3], pose[:2, 0], pose[:2, 1]
    hl, hw = FOOT_LENGTH_M / 2, FOOT_WIDTH_M / 2
    return shapely.Polygon([c + a * hl * ex + b * hw * ey for a, b in _CORNERS])


_CORNERS = ((1, 1), (-1, 1), (-1, -1), (1, -1))


def _on(steel: shapely.Polygon, pose: np.ndarray) -> bool:
    return steel.contains(_footprint(pose))


def _pose(x: float, y: float, z: float) -> np.ndarray:
    return foot_pose(np.array([x, y, z]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]))


def test_steps_beyond_the_seen_member_become_steps_along_it():
    """A plan that puts its last foot where the seen member is not (the planner took the
    transverse member's width to continue out of view) lands every foot on the true member,
    ends in line at the mobile spacing and never lands a foot on the member with less than
    2 cm between its housing and the other foot's (a landed foot is up to 1.7 cm off)."""
    z = 0.07
    seen, steel = _strip_surface(z)
    plan = JumpPlan(
        "walk",
        0.64,
        (
            Step("rear", _pose(0.64, 0.205, 0.0), 0),
            Step("front", _pose(0.95, 0.0, z), 1),
            Step("rear", _pose(0.95, 0.205, z), 1),
            Step("front", _pose(1.45, 0.205, z), 1),  # off the member
        ),
        seen,
    )
    assert not _on(steel, plan.steps[-1].target)

    def reach(swing, base, pose):
        return float(np.linalg.norm(base[:2, 3] - pose[:2, 3])) <= 0.55

    out = onto_seen(plan, seen, reach)
    _check_steps(out, steel, reach)


def _check_steps(out, steel: shapely.Polygon, reach) -> None:
    """Every landing on the target wholly on the true `steel`, 2 cm clear of the other foot's
    housing and in reach; both feet end on it in line at the mobile spacing."""
    assert isinstance(out, JumpPlan)
    feet = {"front": _pose(0.64, 0.0, 0.0), "rear": _pose(0.14, 0.0, 0.0)}
    for step in out.steps:
        other = feet["rear" if step.swing == "front" else "front"]
        if step.surface == 1:
            assert _on(steel, step.target)
            assert _footprint(step.target).distance(_footprint(other)) >= 0.02
        assert reach(step.swing, other, step.target)
        feet[step.swing] = step.target
    f, r = feet["front"], feet["rear"]
    assert f[0, 3] - r[0, 3] == pytest.approx(SPACING_M, abs=1e-6)
    assert f[1, 3] == pytest.approx(r[1, 3], abs=1e-6)
    assert np.allclose(f[:3, :3], r[:3, :3]) and f[0, 0] == pytest.approx(1.0)
    assert out.steps[-1].surface == 1 and all(s.surface == 1 for s in out.steps[1:])


def _corner_surface(z: float) -> tuple[Surface, shapely.Polygon]:
    """A seen target at a truss corner a diagonal leaves: a 0.3 m chord along x (y in
    [-0.15, 0.15], x from 0.8 to 2.0), a 0.26 m transverse member across its near end (y down
    to -0.55) and a 0.26 m diagonal from the corner down and ahead at 36 deg, leaving a notch
    between it and the transverse member where a foot beside the front one does not fit."""
    u = np.array([np.cos(np.radians(-36.0)), np.sin(np.radians(-36.0))])
    n = np.array([-u[1], u[0]])
    c0 = np.array([0.93, 0.0])
    diagonal = shapely.Polygon(
        [c0 + 0.13 * n, c0 + 1.2 * u + 0.13 * n, c0 + 1.2 * u - 0.13 * n, c0 - 0.13 * n]
    )
    steel = shapely.union_all(
        [shapely.box(0.8, -0.15, 2.0, 0.15), shapely.box(0.8, -0.55, 1.06, 0.15), diagonal]
    )
    normal = np.array([0.0, 0.0, 1.0])
    origin = np.array([1.0, 0.0, z])
    ring = np.asarray(steel.exterior.coords)
    xy = to_plane_2d(np.c_[ring, np.full(len(ring), z)], origin, normal)
    return Surface(normal, origin, shapely.Polygon(xy), 1000), steel


def test_a_rear_foot_beside_the_front_at_a_diagonal_corner_lands_on_the_steel():
    """At a corner a diagonal leaves, with the chord's outer side off the steel, the rear foot
    beside the front one has only the 26 cm transverse member and the junction past the
    notch (a foot along the heading beside the front does not fit with the walk gait's 3 cm
    landing margin): the steps land every foot on the true steel with 2 cm between housings,
    and end in line on the chord, with the robot's IK as the reach."""
    z = 0.07
    seen, steel = _corner_surface(z)
    assert not seen.foot_fits(_pose(0.93, -0.235, z), 0.03)
    plan = JumpPlan(
        "walk",
        0.64,
        (
            Step("rear", _pose(0.64, -0.205, 0.0), 0),
            Step("front", _pose(0.93, 0.0, z), 1),
            Step("rear", _pose(0.93, -0.205, z), 1),  # off: over the notch
            Step("front", _pose(1.43, -0.205, z), 1),
        ),
        seen,
    )
    reach = IKReach(ArmIK())
    out = onto_seen(plan, seen, reach)
    _check_steps(out, steel, reach)


SPAN = BridgeParams(panels=(2, 2), panel_length_m=(1.2, 1.3))  # one panel a part


@pytest.mark.slow
def test_bridge_span_completes_every_part():
    """A seeded span of one panel a part: both parts' routes completed, the splice jumped onto
    the second part's steel (truth: both feet on it), every true bar covered, no fall, no wheel
    off the steel, no guard intervention."""
    out = run_bridge_span(RunOptions(seed=1), SPAN)
    assert out["falls"] == 0
    assert out["safety_violations"] == 0, out["violations"]
    assert out["jumps_attempted"] == out["jumps_succeeded"] == 1, out["reason"]
    assert out["outcome"] == "completed", out["reason"]
    assert out["parts_completed"] == out["parts"] == 2
    assert out["coverage"] >= 0.99
    assert min(out["coverage_per_part"]) >= 0.99
    assert out["guard_interventions"] == {}
    assert out["mujoco_warnings"] == 0
    assert out["success"] is True


def test_a_foot_a_jump_set_over_a_chords_edge_is_reseated_onto_its_middle():
    """A front foot 8 cm off a 0.3 m chord's middle (its footprint over the edge): the re-seat
    swings it about the rear foot onto the chord's true middle, where its whole footprint is on
    the steel; feet on the steel get no re-seat, unless straight after a jump (the rear foot
    then lands in the mobile spacing on the chord's middle)."""
    steel = shapely.box(-1.0, -0.15, 1.5, 0.15)
    one_foot = FreeSpace(steel, footprint=replace(WHEEL_AND_ARRAY, foot_offset_m=0.0))

    def feet_ok(f, r):
        return one_foot.valid_pose(*f) and one_foot.valid_pose(*r)

    yaw = np.radians(4.0)
    front = np.array([0.0, 0.08, yaw])
    rear = np.array([-0.5 * np.cos(yaw), 0.08 - 0.5 * np.sin(yaw), yaw])
    assert not feet_ok(front, front) and feet_ok(rear, rear)
    pivot = reseat_pivot(steel, feet_ok, front, rear)
    assert pivot is not None and pivot.base == "rear"
    assert abs(float(pivot.line_origin[1])) < 0.01  # the chord's middle (truth: y = 0)
    to = aim_landing(pivot.at, pivot.line_origin, pivot.line_direction, front[:2] - rear[:2], 0.5)
    landing = pivot.at + 0.5 * to
    pose = foot_pose(np.r_[landing, 0.0], np.r_[to, 0.0], np.array([0.0, 0.0, 1.0]))
    assert steel.contains(_footprint(pose).buffer(0.03))
    centred = np.array([0.0, 0.0, 0.0]), np.array([-0.48, 0.0, 0.0])
    assert reseat_pivot(steel, feet_ok, *centred) is None
    # straight after a jump the rear foot is set down all the same: in line on the chord
    again = reseat_pivot(steel, feet_ok, *centred, always=True)
    assert again is not None and again.base == "front"
    to = aim_landing(again.at, again.line_origin, again.line_direction, np.array([-1.0, 0.0]))
    assert again.at + 0.5 * to == pytest.approx([-0.5, 0.0], abs=1e-6)


def _housing_reach_x(centre: np.ndarray, yaws: np.ndarray) -> float:
    """The largest x any corner of a foot's housing (FOOT_LENGTH_M x FOOT_WIDTH_M) centred at
    `centre` reaches over the yaws it turns through."""
    hl, hw = FOOT_LENGTH_M / 2, FOOT_WIDTH_M / 2
    reach = [centre[0] + a * hl * np.cos(t) - b * hw * np.sin(t) for t in yaws for a, b in _CORNERS]
    return float(max(reach))


def test_a_pivot_at_the_splice_end_turns_its_foot_clear_of_the_next_part():
    """A drive up a 26 cm transverse member at the splice end onto the chord, then a pivot
    about the front foot swinging the rear onto the chord: turning the front foot back in
    line there sweeps its housing past the steel's end (where the next part begins). The plan
    moves drive and pivot back so the housing never reaches past the end less the clearance
    while it turns (checked corner by corner over the turn), every foot still wholly on the
    steel (exact polygons) before and after the swing; a pivot far from the end is kept."""
    from ara_sim.scenarios.bridge_parts import SWEEP_CLEAR_M, _clear_of_splice
    from planners.inspection import InspectionPlan, Pivot

    end = 1.0
    steel = shapely.union_all(
        [shapely.box(-1.5, -0.15, end, 0.15), shapely.box(end - 0.26, -0.8, end, 0.15)]
    )
    free = FreeSpace(steel, footprint=replace(WHEEL_AND_ARRAY, foot_offset_m=0.0))

    def feet_ok(f, r):
        return free.valid_pose(*f) and free.valid_pose(*r)

    x_member = end - 0.13
    up = Drive("front", np.array([x_member, -0.6]), np.array([0.0, 1.0]), 0.6)
    turn = Pivot("front", -np.pi / 2, up.goal.copy(), np.array([0.0, 0.0]), np.array([-1.0, 0.0]))
    back = Drive("rear", up.goal - [SPACING_M, 0.0], np.array([-1.0, 0.0]), 0.3)
    far = Drive("front", np.array([-1.4, 0.0]), np.array([1.0, 0.0]), 0.5)
    far_turn = Pivot("front", 0.3, far.goal.copy())
    plan = InspectionPlan((), (far, far_turn, up, turn, back), 2.0)
    # the turn where it was planned: the housing's corners pass the steel's end
    yaws = np.linspace(np.pi / 2, 0.0, 91)
    assert _housing_reach_x(turn.at, yaws) > end
    out = _clear_of_splice(plan, feet_ok, end)
    moved_up, moved_turn = out.actions[2], out.actions[3]
    assert _housing_reach_x(moved_turn.at, yaws) <= end - SWEEP_CLEAR_M + 1e-9
    assert np.allclose(moved_up.goal, moved_turn.at)  # the drive ends where the pivot is
    assert moved_up.direction == pytest.approx(up.direction) and moved_up.lead == "front"
    # the feet on the steel, truth polygons: on the member before, on the chord after
    front = moved_up.goal
    rear = front - SPACING_M * moved_up.direction
    swung = front + np.array([-SPACING_M, 0.0])
    for centre, heading in ((front, (0.0, 1.0)), (rear, (0.0, 1.0)), (swung, (1.0, 0.0))):
        pose = foot_pose(np.r_[centre, 0.0], np.r_[heading, 0.0], np.array([0.0, 0.0, 1.0]))
        box = replace(WHEEL_AND_ARRAY, foot_offset_m=0.0)
        hl, hw = box.half_extents
        ex, ey = pose[:2, 0], pose[:2, 1]
        corners = [centre + a * hl * ex + b * hw * ey for a, b in _CORNERS]
        assert steel.contains(shapely.Polygon(corners))
    # the pivot far from the end and everything after the moved one are as planned
    assert out.actions[0] is far and out.actions[1] is far_turn and out.actions[4] is back


def _still_obs(q) -> Observation:
    foot = FootState(
        MagnetMode.UNTOUCHED, 0.001, 0.0, (0.0, 0.0), (0.0, 0.0), (1, 0, 0, 0), (0, 0, 0), (0, 0, 0)
    )
    return Observation(0.0, tuple(q), (0.0,) * 6, (foot, foot))


def test_the_splice_jump_sends_no_joint_target_past_the_guards_limits(monkeypatch):
    """The jump holds the joints it measured, a hair past a limit where the IK had driven a
    joint to it (seed 1: joint 3 at -2.97006): the splice mission's command reaches the safety
    guard inside its ranges (truth: the guard's own limits, no intervention), each joint past
    a limit put on it and every other target sent as it was."""
    from ara_sim.scenarios.bridge_splice import SpliceJump
    from controllers.jump_mission import JumpMission

    lo, hi = (np.array(b) for b in zip(*GuardConfig().joint_range, strict=True))
    rng = np.random.default_rng(1)
    mission = SpliceJump(0.02)
    for _ in range(50):
        q = rng.uniform(lo, hi)
        below, above = rng.random(6) < 0.15, rng.random(6) < 0.15
        above &= ~below
        q[below] = lo[below] - rng.uniform(1e-6, 1e-3, int(below.sum()))
        q[above] = hi[above] + rng.uniform(1e-6, 1e-3, int(above.sum()))
        sent = Command(joint_target_rad=tuple(q))
        monkeypatch.setattr(JumpMission, "update", lambda self, obs, sent=sent: sent)
        guard = SafetyGuard()
        out = guard.filter(_still_obs(np.clip(q, lo, hi)), mission.update(_still_obs(q)))
        assert guard.total == 0
        got = np.asarray(out.joint_target_rad)
        inside = ~(below | above)
        assert np.all(got[inside] == q[inside])
        assert np.all(got[below] == lo[below]) and np.all(got[above] == hi[above])
    held = Command()  # no joint targets: passed on as it is
    monkeypatch.setattr(JumpMission, "update", lambda self, obs: held)
    assert mission.update(_still_obs(np.zeros(6))) is held


def _true_steel(truth, z_top: float) -> shapely.Geometry:
    """The true steel at height `z_top`, seen from above (the scene's level steel faces)."""
    faces = [
        shapely.Polygon([p[:2] for p in s.outline], [[p[:2] for p in h] for h in s.holes])
        for s in truth.steel_surfaces
        if abs(float(s.offset) - z_top) < 1e-6
    ]
    return shapely.union_all(faces)


def _foot_on(steel, pos: np.ndarray, rot: np.ndarray) -> bool:
    """The foot's magnet array (0.18 x 0.09 m) and both wheels' contact points (8 cm either side
    of its centre, `models/ara.xml`) on `steel`, at the foot's true pose."""
    c, ex, ey = pos[:2], rot[:2, 0], rot[:2, 1]
    array = shapely.Polygon([c + a * 0.09 * ex + b * 0.045 * ey for a, b in _CORNERS])
    wheels = [shapely.Point(*(c + s * 0.08 * ey)) for s in (1.0, -1.0)]
    return steel.contains(array) and all(steel.contains(w) for w in wheels)


@pytest.mark.slow
def test_after_a_jump_the_robot_is_set_in_line_on_the_span_and_drives_its_first_member():
    """The robot as a splice jump leaves it on the default span (seed 0): front foot on the
    next part's chord 53 cm in, 2 cm off its centre line, the rear at the part's very edge in
    line behind it, the arm bent (joints 3 and 4 at +-0.6 rad, joints 1 and 6 about 10 deg off
    zero). The part's first look sets the rear foot down again in the mobile pose (a re-seat:
    before, the straightened arm swung it 8 cm across the chord and the robot ended 6 deg off
    the span). Truth: once re-seated, both feet and the arm face along the span's axis within
    3 deg with every foot on the part's true steel (array and wheels); the route's first pivot
    and the drive after it are made with no edge-guard stop, no guard intervention, no fall."""
    spec = build_bridge(0)
    truth = spec.truth
    part = truth.extras["parts"][1]
    chord_y = float(truth.spawn["pos"][1])  # the chord the robot started on and lined up on
    x0 = float(part["x_range"][0])
    spawn = {"pos": [x0 + 0.53, chord_y - 0.02, float(part["z_top"])], "yaw": 0.0}
    spec = replace(spec, truth=replace(truth, spawn=spawn))
    backend = SimBackend(spec, SimConfig(seed=0))
    backend.configure()
    backend.activate()
    twin = backend.twin
    twin.reset(_bent_in_line())
    steel = _true_steel(truth, float(part["z_top"]))

    def yaw_of(k: int) -> float:
        rot = twin.foot_pose(k)[1]
        return float(np.degrees(np.arctan2(rot[1, 0], rot[0, 0])))

    scans = []

    def mapper() -> np.ndarray:  # as the scenario's: top-down scans of the part, seeded in turn
        pos, rot = twin.foot_pose(0)
        yaw = float(np.arctan2(rot[1, 0], rot[0, 0]))
        scans.append(pos)
        return structure_cloud(_part_view(spec, _part_under(spec, twin), pos, yaw), 1 + len(scans))

    assert all(_foot_on(steel, *twin.foot_pose(k)) for k in (0, 1))  # the jump's landing
    guard = SafetyGuard(strict=True)
    run = SpanRun(2, mapper, backend.control_period_s, seed=0, guard=guard)
    run.part = 1
    guarded = Guarded(run, guard)
    obs = backend.read()
    seated = None  # the feet's true yaws and the arm's heading once the re-seat is done
    for _ in range(int(120.0 / backend.control_period_s)):
        if run.done or (run.stage == "inspect" and _past_first_turn(run.runs[-1])):
            break
        backend.write(guarded.update(obs))
        obs = backend.read()
        if seated is None and run.stage == "inspect":
            f, r = twin.foot_pose(0)[0], twin.foot_pose(1)[0]
            arm = float(np.degrees(np.arctan2(f[1] - r[1], f[0] - r[0])))
            seated = (yaw_of(0), yaw_of(1), arm)
            assert all(_foot_on(steel, *twin.foot_pose(k)) for k in (0, 1))
    assert not run.failed, run.reason
    assert len(run.reseat_runs) >= 1
    assert seated is not None and max(abs(a) for a in seated) < 3.0, seated
    inspection = run.runs[-1]
    assert _past_first_turn(inspection), inspection.events[-3:]
    assert all(_foot_on(steel, *twin.foot_pose(k)) for k in (0, 1))
    assert backend.safety.falls == 0 and backend.safety.total_violations == 0
    assert guard.total == 0


def _past_first_turn(inspection) -> bool:
    """The run has made its first pivot and the drive after it (the part's first member)."""
    actions = inspection.plan.actions
    first = next((i for i, a in enumerate(actions) if not isinstance(a, Drive)), None)
    drive = next(
        (
            i
            for i, a in enumerate(actions)
            if isinstance(a, Drive) and first is not None and i > first
        ),
        None,
    )
    return drive is not None and inspection.index > drive


def test_a_map_no_route_plans_on_is_scanned_again_a_few_times_then_the_run_stops():
    """A scan with no structure in it (AraError from the planning) is taken again from where
    the robot stands, at most MAX_REMAPS times: a good scan after it is planned on (the run
    goes on to inspect), and a part that never yields a plan stops the run, holding still with
    the planner's reason."""
    from ara_sim.scenarios.bridge_span import MAX_REMAPS

    spec = build_bridge(0)
    spawn = np.asarray(spec.truth.spawn["pos"], float)
    good = structure_cloud(_part_view(spec, 0, spawn, 0.0), seed=0)
    obs = _still_obs(np.zeros(6))
    for bad in range(MAX_REMAPS + 2):
        calls = []

        def mapper(bad=bad, calls=calls):
            calls.append(1)
            return np.zeros((0, 3)) if len(calls) <= bad else good

        run = SpanRun(2, mapper, 0.02)
        for _ in range(MAX_REMAPS + 3):
            run.update(obs)
        if bad <= MAX_REMAPS:
            assert run.stage == "inspect" and not run.failed
            assert len(calls) == bad + 1
        else:
            assert run.failed and "no structure in the map" in run.reason
            assert len(calls) == MAX_REMAPS + 1


def test_every_drive_of_seed_8s_first_part_starts_with_both_feet_on_its_members_centre_line():
    """Seed 8's first part, planned on its scan from where the robot settles: at the truss
    corner the rear foot stopped 13 cm short of the node and the swing landed the robot 9.6 cm
    off the diagonal beyond (the edge guard then stopped the drive along it 0.24 m short of
    its goal). Truth: the part's true bars; replayed from the plan's actions alone, both feet
    stand within 4 cm of the true centre line of the member each drive runs along (0.18 m of
    wheels and array on a 0.26 m member) when the drive begins."""
    seed = 8
    spec = build_bridge(seed)
    config = replace(fault_config(RunOptions(seed=seed)), camera_rate_hz=CAMERA_HZ)
    backend = make_backend(None, spec, config)  # as the scenario starts
    obs = backend.read()
    pos, rot = backend.twin.foot_pose(0)
    yaw = float(np.arctan2(rot[1, 0], rot[0, 0]))
    pose = RobotPose()
    pose.update(obs)
    points = structure_cloud(_part_view(spec, 0, pos, yaw), seed=seed * 16 + 1)
    plan = plan_part(points, seed, pose.foot(Foot.REAR)[:2], last=False)["plan"]
    c, s = np.cos(yaw), np.sin(yaw)
    rot2 = np.array([[c, -s], [s, c]])
    part = set(spec.truth.extras["parts"][0]["bars"])
    bars = [
        (np.asarray(b.p0, float), np.asarray(b.p1, float)) for b in spec.truth.bars if b.id in part
    ]

    def off(line, p) -> float:  # a map-frame point's distance from a true bar's centre line
        p0, p1 = line
        u = (p1 - p0) / np.linalg.norm(p1 - p0)
        r = pos[:2] + rot2 @ p - p0
        return abs(float(u[0] * r[1] - u[1] * r[0]))

    feet = {"front": np.zeros(2), "rear": pose.foot(Foot.REAR)[:2].copy()}
    drives = 0
    for k, a in enumerate(plan.actions):
        if isinstance(a, Drive):
            d = rot2 @ a.direction
            along = [
                b
                for b in bars
                if abs(float(d @ (b[1] - b[0]))) > 0.99 * np.linalg.norm(b[1] - b[0])
            ]
            member = min(along, key=lambda b: off(b, a.goal))
            for name in ("front", "rear"):
                assert off(member, feet[name]) < 0.04, f"{name} foot before action {k}"
            lead, other = a.lead, "rear" if a.lead == "front" else "front"
            feet[lead] = a.goal
            feet[other] = a.goal - SPACING_M * a.direction
            drives += 1
        else:
            pivot_feet(feet, a)
    assert drives >= 20


def _level_surface(steel: shapely.Polygon, z: float) -> Surface:
    """A level seen surface at height z whose outline is `steel` (base frame x, y)."""
    normal, origin = np.array([0.0, 0.0, 1.0]), np.array([*steel.centroid.coords[0], z])
    ring = np.asarray(steel.exterior.coords)
    xy = to_plane_2d(np.c_[ring, np.full(len(ring), z)], origin, normal)
    return Surface(normal, origin, shapely.Polygon(xy), 1000)


def test_the_splice_target_is_the_next_part_not_the_ground_seen_through_the_gap():
    """Bridge-span seed 2 at its line-up: besides the member the robot stands on (z = 0, its
    end 0.77 m ahead) and the next part 7 cm up beyond the 2 cm splice gap, the frame held a
    plane 6 mm down (the ground beside the chord and the end of the part's transverse member
    beside it) whose sliver seen through the gap reached into the robot's foot-wide path 5 mm
    nearer than the next part; it was taken as the target, no foot fitted on it along the
    path, and the jump was refused. Truth: the surfaces as built here; the target is the next
    part's, the one a foot fits on ahead of the robot."""
    base = _level_surface(shapely.box(-0.3, -0.13, 0.77, 0.13), 0.003)
    ground = _level_surface(
        shapely.union_all(
            [shapely.box(0.42, -0.93, 2.06, -0.13), shapely.box(0.781, -0.14, 0.801, -0.029)]
        ),
        -0.006,
    )
    part = _level_surface(shapely.box(0.786, -0.138, 2.006, 0.802), 0.078)
    mission = SpliceJump(0.02, base_end_m=STANDOFF_M - 0.01)
    picked_base, target = mission._pick([ground, base, part])
    assert picked_base is not None and abs(float(picked_base.origin[2]) - 0.003) < 1e-9
    assert target is part
    ahead = _pose(1.2, 0.0, 0.078)
    assert target.foot_fits(ahead, 0.03)
    # a span with no step: the level surface ahead is the target all the same
    flat = _level_surface(shapely.box(0.79, -0.138, 2.006, 0.802), 0.0)
    assert mission._pick([base, flat])[1] is flat
