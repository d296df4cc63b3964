"""A jump mission: look, plan, then jump (or refuse) — the robot software end to end.

On the first valid depth frame the mission builds the surfaces in view (`planners.jump`), picks
the target ahead, plans the step sequence with the IK as its reach test, and either refuses
(with the reason, before any magnet changes) or runs `InchwormJump`. It never acts on a frame
flagged invalid, and holds still (mobile mode, wheels stopped) until it has a plan. A narrow
target cut off by the image's edge is looked at again from closer first (`_closer_look`): the
robot drives toward it, magnets untouched, and plans on a frame taken after it stopped.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import shapely

from controllers.arm_ik import ArmIK
from controllers.hardware import Command, MagnetMode, Observation
from controllers.inchworm import InchwormJump
from controllers.jump_config import JumpConfig
from controllers.reach import IKReach
from perception.boundary import from_plane_2d
from perception.planes import RansacConfig
from planners.jump import JumpConfig as PlanConfig
from planners.jump import JumpPlan, Refusal, plan_jump
from planners.surfaces import (
    Surface,
    choose_target,
    split_base,
    surfaces_from_cloud,
)

HOLD = Command(magnet_modes=(MagnetMode.UNTOUCHED, MagnetMode.UNTOUCHED))


class JumpMission:
    def __init__(
        self,
        control_period_s: float,
        config: JumpConfig | None = None,
        seed: int = 0,
        max_wait_s: float = 2.0,
    ):
        self.dt = control_period_s
        self.config = config or JumpConfig()
        self.seed = seed
        self.max_wait_s = max_wait_s
        self.ik = ArmIK()
        self.config_jump = PlanConfig()  # the planner's (its mobile spacing and margins)
        # RANSAC (inlier band [m], inliers' largest RMS over the band) tried in turn until a
        # target turns up: a noisier depth frame spreads a plane's points beyond the tight band
        # (its fit then fails and no plane at all is found); a target seen far off (1-2 m, its
        # depth noise growing with range squared) spreads within the band, so its inliers'
        # RMS passes 0.4 of it (a plane then counts as clutter) but stays clear of the 0.58 of
        # points strewn evenly through the band
        self.ransac_bands_m = ((0.005, 0.4), (0.008, 0.4), (0.005, 0.45))
        self.plan: JumpPlan | None = None
        self.refusal: Refusal | None = None
        self.jump: InchwormJump | None = None
        self.plan_wall_s = 0.0  # perception and planning of the frames planned on (one, or two)
        self.perception_wall_s = 0.0  # of which: the surfaces from the cloud
        self.frames_rejected = 0
        self._t0: float | None = None
        # a closer look: the drive toward a target whose rest was assumed beyond view
        self.look_range_m = 0.6  # the camera comes this close to the target's near edge
        self.min_look_m = 0.1  # a look closer than this is not worth the drive
        self.looking: InchwormJump | None = None
        self.looked_closer_m = 0.0  # the closer look's drive, if one was taken
        self._look: JumpPlan | None = None  # set by `_plan`: drive (no steps), look again
        self._looked_at: float | None = None  # when the closer look's drive stopped

    @property
    def done(self) -> bool:
        return self.refusal is not None or (self.jump is not None and self.jump.done)

    @property
    def wants_depth(self) -> bool:
        """Frames are looked at until the jump is planned; the jump itself runs blind, and
        so does a drive for a closer look."""
        driving = self.looking is not None and not self.looking.done
        return self.jump is None and self.refusal is None and not driving

    def update(self, obs: Observation) -> Command:
        if self._t0 is None:
            self._t0 = obs.time_s
        if self.jump is not None:
            return self.jump.update(obs)
        if self.looking is not None:
            if not self.looking.done:
                return self.looking.update(obs)
            if self._looked_at is None:
                self._looked_at = self._t0 = obs.time_s
        if obs.depth is None:
            if obs.time_s - self._t0 > self.max_wait_s:
                self.refusal = Refusal("no depth frame arrived")
            return HOLD
        if not obs.depth.valid:
            self.frames_rejected += 1
            return HOLD
        if self._looked_at is not None and obs.depth.stamp_s <= self._looked_at:
            return HOLD  # taken while driving
        start = time.perf_counter()
        self._plan(obs)
        self.plan_wall_s += time.perf_counter() - start
        if self.plan is not None:
            self.jump = InchwormJump(self.plan, self.dt, self.ik, self.config)
        elif self._look is not None:
            self.looking = InchwormJump(self._look, self.dt, self.ik, self.config)
            self._look = None
        return HOLD

    def _closer_look(self, target: Surface, plan: JumpPlan, camera_x: float) -> float:
        """How far to drive for a closer look before jumping (0: jump now).

        A target cut off by the image's top edge is planned on as if it continued out of view
        (`planners.jump`). Where the part seen is narrower than the robot's mobile spacing in
        every direction, the plan stands almost wholly on that assumption, and a small plate
        whose far edge lies just beyond the image looks the same as a large one. Before any
        magnet changes the robot then drives toward it, stopping with the camera
        `look_range_m` from its near edge (nearer, its upper part comes into view), and plans
        again from there, once. (A wide target cut off by the image, a wall, is not looked at
        again: from closer its lower part falls into the camera's blind zone.)
        """
        if self.looking is not None or target.open_direction is None:
            return 0.0
        rect = np.asarray(shapely.minimum_rotated_rectangle(target.outline).exterior.coords)
        longest = float(np.linalg.norm(np.diff(rect[:3], axis=0), axis=1).max())
        if longest >= self.config_jump.spacing_m:
            return 0.0
        near_x = float(from_plane_2d(rect, target.origin, target.normal)[:, 0].min())
        look = min(plan.drive_m, near_x - camera_x - self.look_range_m)
        return look if look >= self.min_look_m else 0.0

    def _pick(self, surfaces: list[Surface]) -> tuple[Surface | None, Surface | None]:
        """The base and the target among the surfaces seen (None where there is none)."""
        base, others = split_base(surfaces)
        return base, choose_target(others)

    def _perceive(self, frame) -> tuple[Surface | None, Surface | None]:
        """The base and the target in a depth frame (`_pick`), the RANSAC bands tried in turn
        until both are found."""
        t = frame.camera_to_base
        points = np.asarray(frame.points_camera_m, float) @ t[:3, :3].T + t[:3, 3]
        start = time.perf_counter()
        base = target = None
        for band_m, rms_ratio in self.ransac_bands_m:
            ransac = RansacConfig(
                distance_threshold_m=band_m,
                min_fraction=0.03,
                max_planes=4,
                max_rms_ratio=rms_ratio,
            )
            surfaces = surfaces_from_cloud(
                points, t, seed=self.seed, intrinsics=frame.intrinsics, ransac=ransac
            )
            base, target = self._pick(surfaces)
            if base is not None and target is not None:
                break
        self.perception_wall_s += time.perf_counter() - start
        return base, target

    def _plan(self, obs: Observation) -> None:
        frame = obs.depth
        if len(frame.points_camera_m) < 100:
            self.refusal = Refusal("the depth frame holds almost no points")
            return
        base, target = self._perceive(frame)
        if target is None:
            self.refusal = Refusal("no steel surface ahead within reach height")
            return
        result = plan_jump(base, target, IKReach(self.ik, self.config.approach_m))
        if isinstance(result, Refusal):
            self.refusal = result
            return
        look = self._closer_look(target, result, float(frame.camera_to_base[0, 3]))
        if look > 0.0:
            self.looked_closer_m = look
            self._look = replace(result, gait="look", drive_m=look, steps=())
        else:
            self.plan = result

    @property
    def outcome(self) -> str:
        if self.refusal is not None:
            return "refused"
        if self.jump is None:
            return "looking" if self.looking is not None else "waiting"
        if self.jump.succeeded:
            return "succeeded"
        return "aborted" if self.jump.aborted else "running"
