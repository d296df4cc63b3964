"""The inch-worm executor's geometry: booking a landed foot flat, and transfers clear of steel."""

import numpy as np
import pytest
from shapely.geometry import Polygon

from controllers.arm_ik import ArmIK, pose_error
from controllers.descent_line import descent_line
from controllers.hardware import Command, MagnetMode
from controllers.inchworm import InchwormJump
from controllers.kinematics import Foot, home_arm
from controllers.poses import _offset, _onto_plane
from controllers.reach import IK_SEEDS, IKReach
from perception.boundary import to_plane_2d
from planners.jump import Refusal, plan_jump
from planners.surfaces import Surface


def _rotation(axis, angle: float) -> np.ndarray:
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def test_a_tilted_foot_is_booked_flat_on_its_plane():
    plane = np.eye(4)
    plane[:3, :3] = _rotation([0, 1, 0], -np.pi / 2)  # a wall facing -x
    plane[:3, 3] = [0.6, 0.0, 0.3]
    pose = np.eye(4)
    pose[:3, :3] = _rotation([1, 1, 0], 0.05) @ plane[:3, :3]  # 3 deg off the wall's normal
    pose[:3, 3] = [0.585, 0.02, 0.41]  # 1.5 cm off the face
    flat = _onto_plane(pose, plane)
    n = plane[:3, 2]
    assert flat[:3, 2] == pytest.approx(n, abs=1e-12)
    assert flat[:3, :3].T @ flat[:3, :3] == pytest.approx(np.eye(3), abs=1e-12)
    # the position is the orthogonal projection: on the face at the same height and across
    assert flat[:3, 3] == pytest.approx([0.6, 0.02, 0.41], abs=1e-12)
    # the heading is the foot's own x axis with its normal component removed
    x = pose[:3, 0] - (pose[:3, 0] @ n) * n
    assert flat[:3, 0] == pytest.approx(x / np.linalg.norm(x), abs=1e-12)


def _plate(normal, origin, corners) -> Surface:
    n, o = np.asarray(normal, float), np.asarray(origin, float)
    return Surface(n, o, Polygon(to_plane_2d(np.asarray(corners, float), o, n)), 1000)


FLOOR_END_M, WALL_X_M, WALL_BOTTOM_M = 0.2, 0.5, 0.1


@pytest.fixture(scope="module")
def wall_plan():
    # a floor ending 0.3 m short of a wall that starts 0.1 m up: the rear foot gathers first
    floor = _plate(
        [0, 0, 1],
        [0, 0, 0],
        [[-1, -0.4, 0], [FLOOR_END_M, -0.4, 0], [FLOOR_END_M, 0.4, 0], [-1, 0.4, 0]],
    )
    x, z0 = WALL_X_M, WALL_BOTTOM_M
    wall = _plate(
        [-1, 0, 0], [x, 0, 0.5], [[x, -0.4, z0], [x, 0.4, z0], [x, 0.4, 1.0], [x, -0.4, 1.0]]
    )
    ik = ArmIK()
    plan = plan_jump(floor, wall, IKReach(ik))
    assert not isinstance(plan, Refusal), plan
    return plan, ik


def _housing_points(pose: np.ndarray) -> np.ndarray:
    """The foot housing's 8 corners (0.21 x 0.19 x 0.112 m above the sole) at `pose`."""
    c = np.array(
        [[sx * 0.105, sy * 0.095, h, 1.0] for sx in (-1, 1) for sy in (-1, 1) for h in (0, 0.112)]
    )
    return (pose @ c.T).T[:, :3]


def test_the_first_transfer_keeps_the_foot_out_of_the_floor_and_the_wall(wall_plan):
    plan, ik = wall_plan
    jump = InchwormJump(plan, 0.02, ik)
    step = plan.steps[0]
    assert step.swing == "rear" and step.surface == 0  # the gather along the floor
    # at the end of the drive, the rear foot lifted off the floor as the executor lifts it
    jump.pose[Foot.FRONT][0, 3] = plan.drive_m
    jump.pose[Foot.REAR][0, 3] = plan.drive_m - 0.5
    lift_off = np.linalg.inv(jump.pose[Foot.FRONT]) @ jump.pose[Foot.REAR]
    lifted = ik.reach(home_arm(), Foot.FRONT, _offset(lift_off, jump.cfg.lift_m))
    assert lifted.reachable
    jump._q = lifted.q
    path = jump._plan_transfer()
    assert path
    # the path ends at the transfer pose: the landing pose lifted by the clearance
    end = jump.pose[Foot.FRONT] @ jump.kin.swing_in_base(path[-1], Foot.FRONT)
    goal = _offset(step.target, jump.cfg.clearance_m)
    assert np.abs(end[:3, 3] - goal[:3, 3]).max() < 0.005
    # every pose along it, densely, has the housing above the floor (where over it) and in
    # front of the wall, checked on the exact planes rather than the perceived outlines
    q = jump._q
    for q_next in path:
        for s in np.linspace(0.0, 1.0, 41):
            pose = jump.pose[Foot.FRONT] @ jump.kin.swing_in_base(q + s * (q_next - q), Foot.FRONT)
            pts = _housing_points(pose)
            over_floor = pts[:, 0] <= FLOOR_END_M
            assert np.all(pts[over_floor, 2] > 0.0)
            assert np.all(pts[:, 0] < WALL_X_M)
        q = q_next


def _level_pose(x: float, y: float, z: float = 0.0) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, 3] = [x, y, z]
    return pose


def _walk_plan(steps, base_half_width: float = 0.4):
    from planners.jump import JumpPlan, Step

    w = base_half_width
    base = _plate([0, 0, 1], [0, 0, 0], [[-1, -w, 0], [1.0, -w, 0], [1.0, w, 0], [-1, w, 0]])
    target = _plate(
        [0, 0, 1],
        [1.5, 0, 0.07],
        [[1.0, -0.4, 0.07], [2, -0.4, 0.07], [2, 0.4, 0.07], [1.0, 0.4, 0.07]],
    )
    return JumpPlan("walk", 0.5, tuple(Step(*s) for s in steps), target, base)


@pytest.fixture(scope="module")
def ik():
    return ArmIK()


@pytest.mark.parametrize("drift", [0.012, -0.012])
def test_a_foot_landing_beside_the_other_keeps_the_planned_side_gap(ik, drift):
    # the rear gathers beside the front (0.205 m across, 1.5 cm between the housings), but the
    # front stands `drift` off its planned place: toward the rear's target the gap is kept (the
    # target moves across with the front), away from it the plan's target stands
    plan = _walk_plan([("rear", _level_pose(0.5, 0.205), 0)])
    jump = InchwormJump(plan, 0.02, ik)
    jump.pose[Foot.FRONT] = _level_pose(0.5, drift)
    goal = jump.goal
    expected_y = drift + 0.205 if drift > 0 else 0.205
    assert goal[:3, 3] == pytest.approx([0.5, expected_y, 0.0], abs=1e-9)
    assert goal[:3, :3] == pytest.approx(np.eye(3), abs=1e-12)


def test_a_side_gap_is_not_kept_off_the_steel(ik):
    # the base ends 0.31 m across: the rear moved 1.2 cm farther out would overhang its edge
    plan = _walk_plan([("rear", _level_pose(0.5, 0.205), 0)], base_half_width=0.31)
    jump = InchwormJump(plan, 0.02, ik)
    jump.pose[Foot.FRONT] = _level_pose(0.5, 0.012)
    assert jump.goal[:3, 3] == pytest.approx([0.5, 0.205, 0.0], abs=1e-9)


def test_a_step_out_of_reach_by_millimetres_is_pulled_in_toward_the_other_foot(ik):
    # the front steps to the mobile spacing, 0.5 m ahead of where the rear was planned (the arm
    # straight between the pillars); the rear landed 6 mm short of its target
    plan = _walk_plan([("front", _level_pose(1.5, 0.0, 0.07), 1)])
    jump = InchwormJump(plan, 0.02, ik)
    jump._planned[Foot.REAR] = _level_pose(1.0, 0.0, 0.07)
    jump.pose[Foot.REAR] = _level_pose(0.994, 0.0, 0.07)
    reach = IKReach(ik)
    assert not reach("front", jump.pose[Foot.REAR], plan.steps[0].target)
    goal = jump.goal
    moved = plan.steps[0].target[:3, 3] - goal[:3, 3]
    # along the line to the other foot, on the face, by more than the excess, at most 1.5 cm
    assert moved[1:] == pytest.approx([0.0, 0.0], abs=1e-9)
    assert 0.006 < moved[0] <= jump.cfg.pull_in_m + 1e-9
    assert reach("front", jump.pose[Foot.REAR], goal)


def _foot(mode, gap_m: float, force_n: float):
    from controllers.hardware import FootState

    return FootState(
        mode, gap_m, force_n, (0.0, 0.0), (0.0, 0.0), (1, 0, 0, 0), (0, 0, 0), (0, 0, 9.8)
    )


class _Feet:
    """A scripted pair of feet. The front (the clamped base) reads at contact with 1500 N once
    touched (`base_force_n` overrides its force). The rear (the swinging foot) is at the steel
    only where its pose in the arm's model puts it: before it lifts off, or at or below the
    plane it lifted off (lowered by `face_drop_m`: a tilted base puts the face lower than the
    model does), within `steel_radius_m` of the lift-off along that plane if given (no steel at
    the target then). Touched and at the steel it reads `swing_gap_m` and 1500 N; otherwise an
    array reads `air_gap_m` and no force."""

    def __init__(self):
        self.base_force_n: float | None = None
        self.air_gap_m = 0.01
        self.swing_gap_m = 0.0  # the rear array's gap at the steel (1.6 mm: on an edge)
        self.face_drop_m = 0.0
        self.steel_radius_m: float | None = None

    def swing_at_steel(self, jump, q) -> bool:
        lift_off = jump._lift_off
        if lift_off is None:
            return True
        d = jump._swing_in_base(np.asarray(q, float))[:3, 3] - lift_off[:3, 3]
        normal = lift_off[:3, 2]
        along = float(normal @ d)
        if self.steel_radius_m is not None:
            if np.linalg.norm(d - along * normal) > self.steel_radius_m:
                return False
        return along <= 0.002 - self.face_drop_m

    def observe(self, t: float, cmd, q, jump):
        from controllers.hardware import Observation

        feet = []
        for k, mode in enumerate(cmd.magnet_modes):
            touched = mode is MagnetMode.TOUCHED
            if k == 0:
                force = (self.base_force_n or 1500.0) if touched else 0.0
                gap = 0.0 if touched else self.air_gap_m
            elif touched and self.swing_at_steel(jump, q):
                force, gap = 1500.0, self.swing_gap_m
            else:
                force, gap = 0.0, self.air_gap_m
            feet.append(_foot(mode, gap, force))
        return Observation(t, tuple(q), (0.0,) * 6, tuple(feet))


def _peel_run(ik, peel_at, swing_gap_m: float = 0.0, face_drop_m: float = 0.0, steel_radius_m=None):
    """Run a one-step walk plan (the rear foot steps 0.1 m on the same plane) through scripted
    feet; the front (the clamped base) starts losing its grip in phase `peel_at` (a phase's
    name, or a test of the jump). Returns the jump, its commands from the peel on, the end
    time and the rear foot's last joint positions."""
    from dataclasses import replace

    plan = replace(_walk_plan([("rear", _level_pose(-0.4, 0.0), 0)]), drive_m=0.0)
    jump = InchwormJump(plan, 0.02, ik)
    feet = _Feet()
    feet.steel_radius_m = steel_radius_m
    q = np.array(home_arm(), float)
    cmd = Command(magnet_modes=(MagnetMode.UNTOUCHED, MagnetMode.UNTOUCHED))
    commands, peeled = [], None
    due = (lambda j: j.phase.value == peel_at) if isinstance(peel_at, str) else peel_at
    for k in range(3000):
        if peeled is None and due(jump):
            feet.base_force_n = 100.0  # far below its clamping force: peeling
            feet.swing_gap_m = swing_gap_m
            feet.face_drop_m = face_drop_m
            peeled = k
        cmd = jump.update(feet.observe(k * 0.02, cmd, q, jump))
        commands.append(cmd)
        if cmd.joint_target_rad is not None:
            q = np.array(cmd.joint_target_rad)
        if jump.done:
            break
    assert peeled is not None, "the peel never started"
    return jump, commands[peeled:], k * 0.02, q


def _off_lift_off(jump, q) -> tuple[float, float]:
    """The swing foot's offset from where it lifted off: (along the face's normal, across)."""
    d = jump._swing_in_base(np.asarray(q, float))[:3, 3] - jump._lift_off[:3, 3]
    normal = jump._lift_off[:3, 2]
    along = float(normal @ d)
    return along, float(np.linalg.norm(d - along * normal))


def test_a_foot_set_down_that_never_confirms_still_ends_the_jump(ik):
    # touched again on an edge (1.6 mm, over the 1.2 mm a confirmation needs): the jump stops
    # within the confirmation timeout, both arrays touched, instead of waiting on forever
    from controllers.hardware import MagnetMode as M

    jump, commands, t_end, q = _peel_run(ik, "lift", swing_gap_m=0.0016)
    assert jump.done and jump.aborted
    assert commands[-1].magnet_modes == (M.TOUCHED, M.TOUCHED)
    assert t_end < 10.0
    along, across = _off_lift_off(jump, q)
    assert across < 0.005 and -0.01 < along < 0.003  # set down where it lifted off


@pytest.mark.parametrize("peel_at", ["lift", "transfer"])
@pytest.mark.parametrize("face_drop_m", [0.0, 0.034])
def test_a_peel_sets_the_swing_foot_down_again_before_stopping(ik, peel_at, face_drop_m):
    # issue 5's rule for a jump that cannot go on: nothing is let go, and the jump does not
    # stop with the swinging foot released in the air: it is set down on the steel and touched
    # first, also where the tilting base has put the face 34 mm below the arm's model of it
    # (jump-random seed 1520210533 had stopped with the foot that far up, holding nothing)
    from controllers.hardware import MagnetMode as M

    jump, commands, _, q = _peel_run(ik, peel_at, face_drop_m=face_drop_m)
    assert jump.done and jump.aborted and "grip" in jump.abort_reason
    last = commands[-1].magnet_modes
    assert last == (M.TOUCHED, M.TOUCHED), last
    assert "clamped" in jump.events[-1][1], jump.events[-1]
    along, across = _off_lift_off(jump, q)
    assert across < 0.005 and -face_drop_m - 0.01 < along <= 0.002 - face_drop_m
    # from the peel on, the base array stays touched and is never the only one let go
    assert all(c.magnet_modes[0] is M.TOUCHED for c in commands)


def test_a_peel_after_the_foot_is_set_down_again_keeps_it_touched(ik):
    # no steel at the target: the touch-down never comes, the foot goes back and is set down
    # where it lifted off; the base starts to peel while that foot is pressed on: the array at
    # the steel is the hold then, and it is never released
    from controllers.hardware import MagnetMode as M

    def set_down(jump) -> bool:
        return jump.phase.value == "return" and jump._return_stage == 2

    jump, commands, _, q = _peel_run(ik, set_down, steel_radius_m=0.05)
    assert jump.done and jump.aborted
    assert "touch-down" in jump.abort_reason, jump.abort_reason  # the first cause, kept
    assert all(c.magnet_modes == (M.TOUCHED, M.TOUCHED) for c in commands), {
        c.magnet_modes for c in commands
    }
    along, across = _off_lift_off(jump, q)
    assert across < 0.005 and along <= 0.002


def test_every_joint_target_the_jump_sends_is_inside_the_guards_ranges(ik):
    # a phase that holds the joints it measured can read one a hair past its limit: the jump
    # must not send it (the guard would clip it and count a violation)
    from dataclasses import replace

    from controllers.safety import SafetyGuard

    plan = replace(_walk_plan([("rear", _level_pose(-0.4, 0.0), 0)]), drive_m=0.0)
    jump = InchwormJump(plan, 0.02, ik)
    guard = SafetyGuard()
    lo, hi = (np.array(b) for b in guard._joint_limits())
    rng = np.random.default_rng(5)
    for _ in range(50):
        q = rng.uniform(lo - 0.01, hi + 0.01)
        sent = np.array(jump._cmd(q).joint_target_rad)
        assert np.all(sent >= lo) and np.all(sent <= hi)
        inside = (q >= lo) & (q <= hi)
        assert np.array_equal(sent[inside], q[inside])  # targets inside are sent unchanged


def test_a_descent_line_short_of_the_approach_height_still_ends_a_transfer(ik):
    # the front foot onto a 28.6 deg slope 0.49 m ahead of the rear, the arm near its full
    # stretch (jump-random seed 1929090133): on every branch that lands it, the line along the
    # slope's normal ends 2-3 cm up (the arm turns singular), short of the 5 cm approach
    # height; the transfer ends at the line's top instead of falling back to Cartesian tracking
    from planners.jump import JumpPlan, Step
    from planners.surfaces import foot_pose

    n = np.array([-0.476, 0.0, 0.88]) / np.linalg.norm([-0.476, 0.0, 0.88])
    up = np.array([0.0, 0.0, 1.0]) - n[2] * n
    up /= np.linalg.norm(up)
    side = np.cross(n, up)
    p = np.array([0.49, 0.0, 0.06])
    slope = _plate(
        n, p, [p + 0.5 * up + 0.4 * side, p - 0.3 * up + 0.4 * side, p - 0.3 * up - 0.4 * side]
    )
    floor = _plate([0, 0, 1], [0, 0, 0], [[-1, -0.4, 0], [0.3, -0.4, 0], [0.3, 0.4, 0]])
    target = foot_pose(p, up, n)
    jump = InchwormJump(JumpPlan("cross", 0.0, (Step("front", target, 1),), slope, floor), 0.02, ik)
    jump.pose[Foot.REAR] = np.eye(4)
    height, lines = jump._transfer_ends(home_arm(), target)
    assert jump.cfg.min_transfer_m <= height < jump.cfg.approach_m
    assert lines
    for line in lines:
        heights = [pt.height_m for pt in line]
        assert heights[0] == pytest.approx(height) and heights[-1] < 0.0
        assert all(a > b for a, b in zip(heights[:-1], heights[1:], strict=False))
        for pt in line:  # each point's joints put the foot on the normal above the target
            assert ik.kin.within_limits(pt.q)
            dp, dr = pose_error(ik.kin.swing_in_base(pt.q, Foot.REAR), _offset(target, pt.height_m))
            assert dp < 0.004 and dr < 0.03
    # and no line from any landing on the target reaches the approach height
    for seed in IK_SEEDS:
        land = ik.reach(home_arm() + seed, Foot.REAR, target)
        if land.reachable:
            line = descent_line(ik, Foot.REAR, target, land.q, jump.cfg.clearance_m, 0.02)
            assert line[0].height_m < jump.cfg.approach_m


# jump-random seed 935298437's step 3 as measured at its lift-off: the front foot clamped on a
# steep wall, the rear lifting off the slab, the arm stretched
_STRETCHED_LIFT_OFF = [-0.84374, 1.83275, -0.40477, -0.88396, -0.89542, 1.15805]


def _lift_run(ik, q0) -> tuple[InchwormJump, float, np.ndarray]:
    """The rear foot's lift from joints `q0` (the front clamped), the servos following every
    command exactly; the carry after it is not planned (the lift's end is what is measured).
    Returns the jump, the lift's duration [s] and the joints it ended at."""
    from dataclasses import replace

    from controllers.hardware import Observation
    from controllers.jump_config import Phase

    plan = replace(_walk_plan([("rear", _level_pose(-0.4, 0.0), 0)]), drive_m=0.0)
    jump = InchwormJump(plan, 0.02, ik)
    jump._plan_transfer = list  # no joint-space carry: the Cartesian one, not run here
    jump._via_pose = lambda: jump._swing_in_base(jump._q)
    jump._surface_clearance = lambda pose: 1.0  # no surface beside the foot
    jump.phase, jump._t0, jump._clamp_force = Phase.RELEASE, 0.0, 1500.0
    jump.modes = [MagnetMode.TOUCHED, MagnetMode.RELEASED]
    q, t = np.array(q0, float), 1.0  # the release's waits are over
    t_lift = None
    while t < 30.0:
        feet = (_foot(MagnetMode.TOUCHED, 0.0, 1500.0), _foot(MagnetMode.RELEASED, 0.01, 0.0))
        cmd = jump.update(Observation(t, tuple(q), (0.0,) * 6, feet))
        q = np.array(cmd.joint_target_rad)
        if jump.phase is Phase.LIFT and t_lift is None:
            t_lift = t
        elif jump.phase is not Phase.LIFT:
            break
        t += 0.02
    assert t_lift is not None and jump.phase is Phase.TRANSFER, jump.phase
    return jump, t - t_lift, q


def test_a_lift_beyond_the_stretched_arms_reach_ends_where_it_can_go():
    # the 6 cm lift pose with the lift-off's orientation is out of this arm's reach: the IK
    # run to convergence from every seed stays more than the 4 mm a segment ends within
    ik = ArmIK()
    q0 = np.array(_STRETCHED_LIFT_OFF)
    lift_off = ik.kin.swing_in_base(q0, Foot.FRONT)
    full = _offset(lift_off, 0.06)
    for seed in IK_SEEDS:
        assert not ik.reach(q0 + seed, Foot.FRONT, full).reachable
    # main's lift waited out its 12 s timeout 39 mm up, 3.0 mm off its reference; it now goes
    # as high as the arm reaches on the lift line and ends there
    jump, duration, q = _lift_run(ik, q0)
    assert duration < 3.0, duration
    assert duration < jump.cfg.segment_timeout_s / 4
    # measured by forward kinematics: up along the lift-off's normal, on its line, unturned
    end = ik.kin.swing_in_base(q, Foot.FRONT)
    d = end[:3, 3] - lift_off[:3, 3]
    along = float(lift_off[:3, 2] @ d)
    across = float(np.linalg.norm(d - along * lift_off[:3, 2]))
    _, turned = pose_error(end, lift_off)
    assert 0.03 < along < 0.06 and across < 0.004 and turned < 0.03, (along, across, turned)


def test_a_lift_within_reach_goes_its_full_height():
    ik = ArmIK()
    q0 = np.array(home_arm(), float)
    lift_off = ik.kin.swing_in_base(q0, Foot.FRONT)
    jump, duration, q = _lift_run(ik, q0)
    end = ik.kin.swing_in_base(q, Foot.FRONT)
    d = end[:3, 3] - lift_off[:3, 3]
    along = float(lift_off[:3, 2] @ d)
    assert along == pytest.approx(jump.cfg.lift_m, abs=0.004)
    assert duration < 2.0
