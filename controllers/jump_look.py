"""A jump mission that checks the steel its plan assumes beyond view before any magnet changes.

`planners.jump` plans on a target cut off by the image's edge as if it went on out of view
(`JumpConfig.assume_beyond_view_m`): a small plate whose far edge lies just beyond the image's
top edge then looks the same as a wall. `LookingJumpMission` is `JumpMission` with a check of
that assumption where the camera can make one. The region checked is the part of the plan's
landings on the target (the convex hull of its footprints there, margins included) that lies
on assumed steel, not on steel seen:

1. what this frame shows there (`perception.view.evidence`): free space where the plan wants
   steel (returns far behind the plane, or none where it would be well within range) means the
   target ends: the plan is dropped and the target planned on again as seen (not extended),
   refused if too small;
2. else, where a pose along the plan's own drive to P_conv would show at least `look_samples`
   more of the region (the camera's real intrinsics and pose, moved by the drive; the drive's
   poses keep both feet on the known base, the planner checked them), the robot drives there,
   mobile mode, magnets untouched, and checks a frame taken after it stopped: seen to end, the
   target is planned on again from both frames (each outline as seen, the first moved back by
   the distance driven); seen to go on, or still out of view, the plan stands, moved back by
   that distance, and the jump goes on from there (the rest of the drive, then the steps).

Where the assumed region lies above the camera (0.33 m above the base, the image's top edge
7.5 deg below level: most of a wall), no pose in mobile mode sees it: no look, and the plan
stands as `JumpMission` made it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
import shapely
from shapely.geometry import Polygon

from controllers.hardware import Observation
from controllers.jump_mission import JumpMission
from controllers.kinematics import Foot
from controllers.reach import IKReach
from perception.boundary import from_plane_2d, to_plane_2d
from perception.view import Evidence, ViewConfig, depth_image, evidence, region_points, visible
from planners.jump import JumpPlan, Refusal, plan_jump
from planners.surfaces import Surface


@dataclass(frozen=True)
class LookConfig:
    view: ViewConfig = field(default_factory=ViewConfig)
    footprint_margin_m: float = 0.01  # a landing needs this much steel round the foot
    edge_inset_m: float = 0.02  # the region keeps this far inside the assumed outline's sides
    seen_clearance_m: float = 0.005  # and starts this far beyond the outline seen
    look_samples: int = 40  # a look is worth its drive where it shows this many more points
    min_look_m: float = 0.05  # nor where the drive is shorter than this
    drive_step_m: float = 0.02  # the look's drives tried
    free_samples: int = 25  # the target ends: at least this many points free
    free_fraction: float = 0.5  # and at least this share of those observed
    same_plane_deg: float = 5.0  # two frames' targets are one plane within this angle
    same_plane_m: float = 0.03  # and this offset


def _moved(surface: Surface, dx: float) -> Surface:
    """`surface` in the frame of a robot that has driven `dx` straight ahead."""
    return replace(surface, origin=np.asarray(surface.origin, float) - np.array([dx, 0.0, 0.0]))


def _moved_plan(plan: JumpPlan, dx: float) -> JumpPlan:
    """`plan` for a robot that has already driven `dx` of its drive."""

    def back(pose: np.ndarray) -> np.ndarray:
        out = pose.copy()
        out[0, 3] -= dx
        return out

    return replace(
        plan,
        drive_m=max(plan.drive_m - dx, 0.0),
        steps=tuple(replace(s, target=back(s.target)) for s in plan.steps),
        target=_moved(plan.target, dx),
        base=_moved(plan.base, dx) if plan.base is not None else None,
    )


def _filled(outline) -> Polygon:
    """The outline with its holes filled (a hole seen is not steel assumed)."""
    pieces = getattr(outline, "geoms", [outline])
    return shapely.union_all([Polygon(p.exterior) for p in pieces if not p.is_empty])


def assumed_region(plan: JumpPlan, seen: Surface, cfg: LookConfig) -> Polygon:
    """The part of the plan's landings on the target that lies on steel assumed beyond view, in
    `seen`'s plane coordinates (empty where the plan lands on steel seen only)."""
    feet = [seen.footprint(s.target, cfg.footprint_margin_m) for s in plan.steps if s.surface == 1]
    if not feet or plan.target.outline.equals(seen.outline):
        return Polygon()
    hull = shapely.union_all(feet).convex_hull
    assumed = plan.target.outline.buffer(-cfg.edge_inset_m)
    region = hull.intersection(assumed).difference(
        _filled(seen.outline).buffer(cfg.seen_clearance_m)
    )
    return region.buffer(-0.002).buffer(0.002) if not region.is_empty else Polygon()


def _ends(ev: Evidence, cfg: LookConfig) -> bool:
    return ev.free >= cfg.free_samples and ev.free >= cfg.free_fraction * ev.observed


def _depth(frame) -> np.ndarray:
    if frame.depth_m is not None:
        return np.asarray(frame.depth_m, float)
    return depth_image(frame.points_camera_m, frame.intrinsics)


def _merged(old: Surface, new: Surface | None, cfg: LookConfig) -> Surface:
    """`old`'s outline joined with `new`'s where both are one plane (in `old`'s coordinates);
    the piece that holds most of `old` if they do not touch. Not open: seen to end."""
    outline = old.outline
    if new is not None and not new.outline.is_empty:
        angle = old.angle_to(new)
        offset = abs(float((np.asarray(new.origin) - old.origin) @ old.normal))
        if angle <= cfg.same_plane_deg and offset <= cfg.same_plane_m:
            pieces = []
            for piece in getattr(new.outline, "geoms", [new.outline]):
                ring = from_plane_2d(np.asarray(piece.exterior.coords), new.origin, new.normal)
                pieces.append(Polygon(to_plane_2d(ring, old.origin, old.normal)).buffer(0))
            joined = shapely.union_all([outline, *pieces]).buffer(0)
            if joined.geom_type != "Polygon":
                joined = max(joined.geoms, key=lambda g: g.intersection(outline).area)
            outline = joined
    return Surface(old.normal, old.origin, outline, old.n_points, None)


class LookingJumpMission(JumpMission):
    """`JumpMission` whose plan's assumed steel is checked (and looked at) first; `look_verdict`
    and `look_m` report what the check found and how far it drove for it."""

    def __init__(self, *args, look: LookConfig | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self.look_cfg = look or LookConfig()
        self.look_verdict = ""  # "" (nothing assumed), "out of view", "seen to go on", ...
        self.look_m = 0.0
        self.look_wall_s = 0.0  # the checks' own computation (part of `plan_wall_s`)
        self._checked = False
        self._perceived: tuple[Surface | None, Surface | None] = (None, None)
        self._pending: tuple[JumpPlan, Surface, Surface, np.ndarray] | None = None

    def _perceive(self, frame):
        self._perceived = super()._perceive(frame)
        return self._perceived

    def _plan(self, obs: Observation) -> None:
        if self._pending is not None:
            self._after_look(obs.depth)
            return
        super()._plan(obs)
        if self.plan is not None and not self._checked:
            self._checked = True
            self._check(obs.depth)

    def _check(self, frame) -> None:
        """The plan's assumed steel against this frame; a look planned where one would show
        more of it."""
        start = time.perf_counter()
        cfg = self.look_cfg
        base, seen = self._perceived
        plan = self.plan
        region = assumed_region(plan, seen, cfg)
        if region.is_empty:
            self.look_wall_s += time.perf_counter() - start
            return
        points = region_points(region, seen.origin, seen.normal, cfg.view.spacing_m)
        here = evidence(
            points, seen.normal, frame.camera_to_base, frame.intrinsics, _depth(frame), cfg.view
        )
        if _ends(here, cfg):
            self.look_verdict = "seen to end"
            self.look_wall_s += time.perf_counter() - start
            self._replan(base, _merged(seen, None, cfg))
            return
        drive, gain = self._best_look(points, seen.normal, frame, plan.drive_m)
        if drive >= cfg.min_look_m and gain >= cfg.look_samples:
            self._pending = (plan, base, seen, points)
            self.plan = None
            self._look = replace(plan, gait="look", drive_m=drive, steps=())
            self._looked_at = None  # the frame to check is one taken after this drive
            self.look_verdict = "looking"
        else:  # no look shows more: the plan stands on what this frame shows
            self.look_verdict = "seen to go on" if here.supported else "out of view"
        self.look_wall_s += time.perf_counter() - start

    def _best_look(
        self, points: np.ndarray, normal: np.ndarray, frame, drive_max: float
    ) -> tuple[float, int]:
        """The drive (along the plan's) whose view shows most of `points`, and how many more
        it shows than this frame does."""
        cfg = self.look_cfg
        t = np.asarray(frame.camera_to_base, float)

        def seen_from(d: float) -> int:
            moved = t.copy()
            moved[0, 3] += d
            mask = visible(points, normal, moved, frame.intrinsics, cfg.view)[0]
            return int(mask.sum())

        now = seen_from(0.0)
        drives = np.arange(cfg.min_look_m, drive_max + 1e-9, cfg.drive_step_m)
        if len(drives) == 0:
            return 0.0, 0
        counts = [seen_from(float(d)) for d in drives]
        k = int(np.argmax(counts))
        return float(drives[k]), counts[k] - now

    def _after_look(self, frame) -> None:
        """The frame after a look's drive: the plan stands (moved back by the drive) unless the
        frame shows the assumed steel is not there."""
        start = time.perf_counter()
        cfg = self.look_cfg
        plan, base, seen, points = self._pending
        self._pending = None
        if len(frame.points_camera_m) < 100:  # a blank frame shows nothing either way
            self.look_verdict = "blind after a look"
            self.refusal = Refusal("the depth frame after the closer look holds almost no points")
            return
        driven = float(self.looking.pose[Foot.FRONT][0, 3])
        self.look_m = driven
        points = points - np.array([driven, 0.0, 0.0])
        now = evidence(
            points, seen.normal, frame.camera_to_base, frame.intrinsics, _depth(frame), cfg.view
        )
        self.look_wall_s += time.perf_counter() - start
        if not _ends(now, cfg):
            self.look_verdict = "seen to go on" if now.supported else "out of view after a look"
            self.plan = _moved_plan(plan, driven)
            return
        self.look_verdict = "seen to end"
        base_now, target_now = self._perceive(frame)
        target = _merged(_moved(seen, driven), target_now, cfg)
        base = _moved(base, driven) if base is not None else base_now
        if base_now is not None and base is not base_now:
            base = replace(_merged(base, base_now, cfg), open_direction=base.open_direction)
        self._replan(base, target)

    def _replan(self, base: Surface | None, target: Surface) -> None:
        """Plan again on `target` as seen (not assumed to go on out of view)."""
        self.plan = None
        result = plan_jump(base, target, IKReach(self.ik, self.config.approach_m))
        if isinstance(result, Refusal):
            self.refusal = Refusal(f"{result.reason} (the target seen to end short of the plan)")
        else:
            self.plan = result
