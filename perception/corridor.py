"""Drivability of the way to a foot pose: is the surface continuous from the robot to it?

Not in the thesis. Eq. 3.1 switches to mobile mode whenever the plane ahead has room and lies at
base height; a plane at base height beyond a gap (two flanges with open space between them)
passes that test, and the robot would drive into the gap. This check looks at the corridor one
foot wide from the base origin to the foot pose: the visible points in it must lie on the base
plane (within a height tolerance) with no stretch along it longer than `max_gap_m` left empty.
The stretch nearest the robot that the camera cannot see is trusted, as in the thesis.

The gaps are measured in lanes about `lane_m` (1 cm) wide across the corridor, each on its own:
steel missing down one side of the corridor (a bar that jogs sideways) leaves every position
along it filled by the other side's points, and only a lane there sees the hole. A lane as wide
as the foot's edge strip keeps a strip of air narrower than it from hiding under the wheel line
(4 cm lanes passed a 3.5 cm strip of air 55 cm long). Only points on the base plane fill a lane:
the ground seen through a hole, below it, is no steel to drive on. A lane's own unseen near
stretch is trusted only as far as the corridor's (plus one gap): a lane first seen far beyond
the rest starts over air.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CorridorCheck:
    """Result of `corridor_clear`; lengths in metres along the corridor."""

    clear: bool
    n_points: int
    off_plane_fraction: float
    largest_gap_m: float
    seen_from_m: float  # distance of the nearest visible point in the corridor


def corridor_clear(
    points_robot: np.ndarray,
    target_xy: np.ndarray,
    width_m: float,
    base_height_m: float = 0.0,
    height_tolerance_m: float = 0.015,
    max_gap_m: float = 0.05,
    max_off_plane: float = 0.02,
    lane_m: float = 0.01,
) -> CorridorCheck:
    """Whether the corridor of `width_m` from (0, 0) to `target_xy` (2,) is continuous steel."""
    target = np.asarray(target_xy, dtype=np.float64).reshape(2)
    length = float(np.linalg.norm(target))
    if length < 1e-6:
        return CorridorCheck(True, 0, 0.0, 0.0, 0.0)
    d = target / length
    n = np.array([-d[1], d[0]])
    pts = np.asarray(points_robot, dtype=np.float64)
    s = pts[:, :2] @ d
    inside = (s > 0) & (s <= length) & (np.abs(pts[:, :2] @ n) <= width_m / 2)
    if not inside.any():
        return CorridorCheck(False, 0, 0.0, length, length)
    seen_from = float(s[inside].min())
    on_plane = np.abs(pts[inside, 2] - base_height_m) <= height_tolerance_m
    off = float(1.0 - np.mean(on_plane))
    lanes = max(1, round(width_m / lane_m))
    across = (pts[inside, :2] @ n + width_m / 2) / width_m * lanes
    lane = np.minimum(across.astype(int), lanes - 1)[on_plane]
    along = s[inside][on_plane]
    order = np.lexsort((along, lane))
    lane, along = lane[order], along[order]
    # each lane's points from `seen_from` to `length`: the gaps between neighbours in a lane, and
    # each lane's first and last stretch (a lane with no point is one gap the whole way)
    inner = np.diff(along)[np.diff(lane) == 0]
    firsts = np.full(lanes, length)
    lasts = np.full(lanes, seen_from)
    np.minimum.at(firsts, lane, along)
    np.maximum.at(lasts, lane, along)
    largest = float(max(inner.max(initial=0.0), (firsts - seen_from).max(), (length - lasts).max()))
    clear = off <= max_off_plane and largest <= max_gap_m
    return CorridorCheck(clear, int(inside.sum()), off, largest, seen_from)
