"""The switching function of thesis section 3.1: S = S_pa * S_am * S_hc (Eq. 3.1-3.4).

`switching_decision` takes a robot-frame cloud (z up, z = 0 on the surface the robot stands on)
and returns one `SwitchDecision` with every input and intermediate value. It never raises on a
bad cloud: the decision is then S = False with the reason.

Departures from the thesis:

- S_pa (Eq. 3.2) is "RANSAC found a plane that passes the acceptance of `planes.py`", so a cloud
  of clutter gives S_pa False instead of whatever plane RANSAC happened to return;
- the target plane is the largest level plane at base height with room for the foot if there
  is one (the surface the robot is on, continuing ahead; the ground beside a bar can be larger
  in view), else the largest plane;
- S_am uses the safe area check of `area.py` on the outline of `boundary.py` (Algorithm 1's
  points are still computed and reported);
- S_hc (Eq. 3.4) compares heights within `height_tolerance_m` instead of exact equality, and
  also requires the plane to be within `max_tilt_deg` of level (a wall at base height is not a
  surface to drive onto);
- S also requires the corridor from the robot to the foot pose to be continuous steel at base
  height (`corridor.py`), in the whole cloud the camera saw, so a flange beyond a gap at base
  height does not switch the robot to mobile mode.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from perception.area import FOOT_W_L_M, AreaConfig, AreaResult, find_foot_placement
from perception.boundary import from_plane_2d, outline_polygon, slice_boundary, to_plane_2d
from perception.cloud import PointCloud, pass_through, to_robot, voxel_downsample
from perception.corridor import CorridorCheck, corridor_clear
from perception.errors import AraError
from perception.planes import Plane, RansacConfig, detect_planes


@dataclass(frozen=True)
class SwitchConfig:
    """Parameters of the switching decision; lengths in metres."""

    voxel_m: float = 0.005
    depth_range_m: tuple[float, float] = (0.5, 0.72)  # camera-frame pass-through (lab values)
    alpha_s_m: float = 0.01  # Algorithm 1 slice width
    corridor_stride: int = 4  # every n-th camera point is enough for the corridor check
    height_tolerance_m: float = 0.015
    base_height_m: float = 0.0
    max_tilt_deg: float = 10.0
    ransac: RansacConfig = field(default_factory=RansacConfig)
    area: AreaConfig = field(default_factory=AreaConfig)
    seed: int = 0


@dataclass(frozen=True)
class FootPose:
    """A foot pose in the robot base frame: position (3,) [m], orientation (3, 3) whose columns
    are the foot's length axis, width axis and the plane normal."""

    position: np.ndarray
    orientation: np.ndarray

    def to_dict(self) -> dict:
        return {"position": self.position.tolist(), "orientation": self.orientation.tolist()}


@dataclass(frozen=True)
class SwitchDecision:
    """S and its inputs (Eq. 3.1); `reason` says why S is False."""

    plane_available: bool
    area_available: bool
    height_ok: bool
    S: bool
    foot_pose: FootPose | None
    planes: tuple[Plane, ...]
    corridor: CorridorCheck | None
    target_plane: int | None  # index into `planes`
    plane_height_m: float | None  # target plane centroid z in the base frame
    plane_tilt_deg: float | None
    n_points_in: int
    n_points_used: int  # after downsampling
    boundary_points: np.ndarray = field(repr=False)  # Algorithm 1's B_s (M, 3)
    outline: object = field(repr=False, default=None)  # shapely geometry, plane coordinates
    area: AreaResult | None = field(repr=False, default=None)
    reason: str = ""

    def to_dict(self) -> dict:
        return {
            "plane_available": self.plane_available,
            "area_available": self.area_available,
            "height_ok": self.height_ok,
            "S": self.S,
            "foot_pose": None if self.foot_pose is None else self.foot_pose.to_dict(),
            "path_clear": None if self.corridor is None else self.corridor.clear,
            "target_plane": self.target_plane,
            "plane_height_m": self.plane_height_m,
            "plane_tilt_deg": self.plane_tilt_deg,
            "n_points_in": self.n_points_in,
            "n_points_used": self.n_points_used,
            "n_boundary_points": int(len(self.boundary_points)),
            "thesis_area_available": None if self.area is None else self.area.thesis_available,
            "reason": self.reason,
        }


def _refused(reason: str, n_in: int = 0, planes: tuple[Plane, ...] = (), **kw) -> SwitchDecision:
    values = dict(
        plane_available=False,
        area_available=False,
        height_ok=False,
        S=False,
        foot_pose=None,
        planes=planes,
        corridor=None,
        target_plane=None,
        plane_height_m=None,
        plane_tilt_deg=None,
        n_points_in=n_in,
        n_points_used=0,
        boundary_points=np.empty((0, 3)),
        reason=reason,
    )
    values.update(kw)
    return SwitchDecision(**values)


def switching_decision(
    cloud_robot_frame: PointCloud | np.ndarray,
    foot: tuple[float, float] = FOOT_W_L_M,
    config: SwitchConfig | None = None,
    surroundings: np.ndarray | None = None,
) -> SwitchDecision:
    """S for a robot-frame cloud (or an (N, 3) array in that frame); never raises on bad data.

    `surroundings` (M, 3), robot frame: everything the camera saw, for the corridor check
    (default: the cloud itself).
    """
    cfg = config or SwitchConfig()
    try:
        cloud = cloud_robot_frame
        if not isinstance(cloud, PointCloud):
            cloud = PointCloud.from_array(cloud, "robot")
        if cloud.frame != "robot":
            return _refused(f"cloud is in the {cloud.frame} frame, not the robot frame", len(cloud))
        around = (
            cloud.points
            if surroundings is None
            else PointCloud.from_array(surroundings, "robot").points
        )
        return _decide(cloud, foot, cfg, around)
    except AraError as exc:
        return _refused(f"bad input: {exc}")


def decide_from_camera(
    points_camera: np.ndarray,
    camera_to_base: np.ndarray,
    foot: tuple[float, float] = FOOT_W_L_M,
    config: SwitchConfig | None = None,
) -> SwitchDecision:
    """A depth frame's cloud (camera frame) to S: pass-through on depth, Eq. 3.3, then S."""
    cfg = config or SwitchConfig()
    try:
        cloud = PointCloud.from_array(points_camera, "camera")
        near = to_robot(pass_through(cloud, 2, *cfg.depth_range_m), camera_to_base)
        around = to_robot(PointCloud(cloud.points[:: cfg.corridor_stride]), camera_to_base)
        return switching_decision(near, foot, cfg, around.points)
    except AraError as exc:
        return _refused(f"bad input: {exc}")


def _decide(
    cloud: PointCloud, foot: tuple[float, float], cfg: SwitchConfig, around: np.ndarray
) -> SwitchDecision:
    n_in = len(cloud)
    if n_in < 3:
        return _refused(f"cloud has {n_in} points (a plane needs 3)", n_in)
    down = voxel_downsample(cloud, cfg.voxel_m)
    planes = tuple(detect_planes(down.points, cfg.ransac, seed=cfg.seed, up=np.array([0, 0, 1.0])))
    if not planes:
        return _refused("no plane in the cloud", n_in, n_points_used=len(down))
    for target in _candidate_planes(planes, cfg):
        plane = planes[target]
        inl = down.points[plane.inliers]
        b_s = slice_boundary(inl, cfg.alpha_s_m)
        xy = to_plane_2d(inl, plane.centroid, plane.normal)
        outline = outline_polygon(xy, _outline_cell(xy, cfg.voxel_m))
        b_xy = to_plane_2d(b_s, plane.centroid, plane.normal) if len(b_s) else np.empty((0, 2))
        area = find_foot_placement(outline, b_xy, np.zeros(2), foot, cfg.area)
        if area.available:
            break
    tilt = _tilt_deg(plane)
    height = float(plane.centroid[2])
    level = tilt <= cfg.max_tilt_deg
    height_ok = abs(height - cfg.base_height_m) <= cfg.height_tolerance_m and level
    pose = None
    if area.placement is not None:
        pose = _pose(area.placement.centre_xy, area.placement.yaw_rad, plane)
    corridor = None
    if pose is not None and height_ok:
        corridor = corridor_clear(
            around, pose.position[:2], foot[0], cfg.base_height_m, cfg.height_tolerance_m
        )
    path_ok = corridor is not None and corridor.clear
    S = bool(area.available and height_ok and path_ok)
    reasons = (
        []
        if S
        else [
            msg
            for bad, msg in (
                (not area.available, "no room for the foot on the plane"),
                (not height_ok, f"plane at z = {height:+.3f} m, tilt {tilt:.1f} deg"),
                (
                    corridor is not None and not corridor.clear,
                    "no continuous surface to the plane (gap or step in the way)",
                ),
            )
            if bad
        ]
    )
    return SwitchDecision(
        True,
        area.available,
        height_ok,
        S,
        pose,
        planes,
        corridor,
        target,
        height,
        tilt,
        n_in,
        len(down),
        b_s,
        outline,
        area,
        "; ".join(reasons),
    )


def _outline_cell(xy: np.ndarray, voxel_m: float) -> float:
    """Raster cell of the outline: the voxel, or 1.5 x the point spacing of a sparser cloud."""
    from scipy.spatial import cKDTree

    sample = xy[:: max(1, len(xy) // 500)]
    spacing = float(np.median(cKDTree(xy).query(sample, k=2)[0][:, 1]))
    return voxel_m if spacing <= 1.5 * voxel_m else 1.5 * spacing


def _tilt_deg(plane: Plane) -> float:
    return float(np.degrees(np.arccos(np.clip(abs(plane.normal[2]), 0.0, 1.0))))


def _candidate_planes(planes: tuple[Plane, ...], cfg: SwitchConfig) -> list[int]:
    """Planes to try, in order: level planes at base height (the surface the robot is on,
    continuing ahead), largest first, then the largest plane of all; the last is reported if
    none has room for the foot."""
    at_base = [
        k
        for k, p in enumerate(planes)
        if _tilt_deg(p) <= cfg.max_tilt_deg
        and abs(float(p.centroid[2]) - cfg.base_height_m) <= cfg.height_tolerance_m
    ]
    return at_base + ([] if 0 in at_base else [0])


def _pose(centre_xy: np.ndarray, yaw: float, plane: Plane) -> FootPose:
    origin = plane.centroid
    pos = from_plane_2d(centre_xy, origin, plane.normal)[0]
    ends = from_plane_2d(np.array([[0.0, 0.0], [np.cos(yaw), np.sin(yaw)]]), origin, plane.normal)
    ex = ends[1] - ends[0]
    ex /= np.linalg.norm(ex)
    ez = plane.normal / np.linalg.norm(plane.normal)
    return FootPose(pos, np.column_stack([ex, np.cross(ez, ex), ez]))
