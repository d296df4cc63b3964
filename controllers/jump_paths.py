"""The inch-worm jump's carry (`controllers.inchworm`): its path in joint space and the
checks that keep it clear of the steel and of the other foot.

The carry to the transfer pose above the target moves in joint space: the joints that land the
foot are solved before it moves (from the current joints and the planner's seeds), with the
descent line above the target on their branch (`controllers.descent_line`: joints for the foot
every few millimetres along the target's normal, each solved from the last); the carry ends at
the line's top, and the approach and the descent follow the line in joint space (tracked with
the IK tick by tick, the descent onto a target tilted 11-23 deg drifted onto another branch and
stalled at a singular arm 3 cm above the face). The straight joint path to the line's top,
through a via pose if need be, or one found by a seeded RRT-connect
(`controllers.joint_search`), is checked to keep the foot 2.5 cm out of the known steel (base
and target), above the lowest known steel, and clear of the other foot
(`controllers.steel_clearance`); only if none is found do the carry, approach and descent track
Cartesian poses with the IK, through a via pose kept clear of the target plane. A foot lifted
beside a higher surface (within the path check's margin round a step's edge) lifts on before its
carry is planned.
"""

from __future__ import annotations

import numpy as np

from controllers.descent_line import LinePoint, descent_line
from controllers.joint_search import rrt_connect, shortcut
from controllers.poses import _interp, _offset
from controllers.reach import IK_SEEDS
from controllers.steel_clearance import FOOT_POINTS, feet_apart
from planners.surfaces import FOOT_LENGTH_M


class CarryPaths:
    """Plans the carry and checks its path, mixed into `controllers.inchworm.InchwormJump`
    (sets its `_line` and `_clear_m`; reads the feet's poses, the joints and the known steel)."""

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

    def _surface_clearance(self, pose: np.ndarray) -> float:
        """How far [m] the swing foot's housing at `pose` (base frame) is out of the known
        steel and above its lowest point (`KnownSteel.clearance`); negative where not."""
        return self._steel.clearance(self.pose[self.swing.other] @ pose)

    def _feet_apart(self, pose: np.ndarray) -> bool:
        """The swing foot at `pose` (base frame) keeps `feet_margin_m` from the base foot."""
        return feet_apart(pose, self.cfg.feet_margin_m)
