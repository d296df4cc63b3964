"""How far a foot is from the steel the robot knows, and from the other foot: a carry's checks.

A carry's path (`controllers.jump_paths`) is checked at sampled poses of the swinging foot: its
housing, sampled at its corners, edge midpoints and face centres, must stay out of the known
steel (the base surface and the target, each a solid below its face within its outline, 5 cm
more all round), above the lowest known steel, and clear of the other foot's housing and the
pillar on it.

Below the lowest point of the steel the robot knows (along the perception frame's z, the
base's normal) lies space it has not seen: the ground under a gap, or whatever holds the
plates. A carry that swung the foot down through the gap between the start slab and a wall
touched the ground with a wheel there (jump-random seed 1027734860, 111 ticks).
"""

from __future__ import annotations

import numpy as np
import shapely

from controllers.kinematics import invert
from controllers.robot import RobotGeometry
from perception.boundary import from_plane_2d, plane_basis

_GEO = RobotGeometry()
FOOT_HALF = np.array([_GEO.foot_length_m, _GEO.foot_width_m, _GEO.foot_height_m]) / 2
FOOT_CENTRE = np.array([0.0, 0.0, FOOT_HALF[2]])  # the housing's centre in the foot frame
_CUBE = np.stack(np.meshgrid([-1, 0, 1], [-1, 0, 1], [-1, 0, 1]), -1).reshape(-1, 3)
_CUBE = _CUBE[np.any(_CUBE != 0, axis=1)]
# the housing's sample points (homogeneous, foot frame)
FOOT_POINTS = np.array([[*(FOOT_CENTRE + FOOT_HALF * c), 1.0] for c in _CUBE])
# the base foot's keep-out box: its housing and the pillar on it, up to the first joint
_PILLAR_TOP_M = _GEO.foot_height_m + 0.02 + _GEO.arm_offsets_m[0]
_KEEP_OUT_HALF = np.array([FOOT_HALF[0], FOOT_HALF[1], _PILLAR_TOP_M / 2])
_KEEP_OUT_CENTRE = np.array([0.0, 0.0, _PILLAR_TOP_M / 2])
_KEEP_OUT_POINTS = np.array([[*(_KEEP_OUT_CENTRE + _KEEP_OUT_HALF * c), 1.0] for c in _CUBE])
GROW_M = 0.05  # each known surface's outline is grown this much all round


class KnownSteel:
    """The known surfaces (`planners.surfaces.Surface`, perception frame) as solids; their
    grown outlines and the lowest point are made once (a path check asks thousands of times)."""

    def __init__(self, surfaces):
        self.surfaces = [s for s in surfaces if s is not None and not s.outline.is_empty]
        self._solids = []
        for s in self.surfaces:
            grown = s.outline.buffer(GROW_M)
            shapely.prepare(grown)
            self._solids.append((s, grown, *plane_basis(s.normal)))
        zs = [
            float(from_plane_2d(np.asarray(part.exterior.coords), s.origin, s.normal)[:, 2].min())
            for s in self.surfaces
            for part in getattr(s.outline, "geoms", [s.outline])
        ]
        self.floor_z = min(zs) if zs else -np.inf  # the lowest known steel [m], frame z

    def clearance(self, foot_pose: np.ndarray) -> float:
        """How far [m] the housing of a foot at `foot_pose` (4, 4; perception frame) is out of
        the solids and above the lowest known steel; negative where it is inside, or below."""
        pts = (foot_pose @ FOOT_POINTS.T).T[:, :3]
        clearance = float(pts[:, 2].min()) - self.floor_z
        for surface, grown, u, v in self._solids:
            d = pts - surface.origin
            depth = d @ surface.normal
            over = shapely.contains_xy(grown, d @ u, d @ v)  # in-plane, as `to_plane_2d`
            if over.any():
                clearance = min(clearance, float(depth[over].min()))
        return clearance


def feet_apart(pose: np.ndarray, gap_m: float) -> bool:
    """The housing of a foot at `pose` (4, 4; the other foot's frame) and the other foot's
    housing and pillar are at least `gap_m` apart (sampled points of each in the other)."""
    pts = (pose @ FOOT_POINTS.T).T[:, :3]
    if np.all(np.abs(pts - _KEEP_OUT_CENTRE) < _KEEP_OUT_HALF + gap_m, axis=1).any():
        return False
    back = (invert(pose) @ _KEEP_OUT_POINTS.T).T[:, :3]
    return not np.all(np.abs(back - FOOT_CENTRE) < FOOT_HALF + gap_m, axis=1).any()
