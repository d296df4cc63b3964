"""What the depth camera can see of a planar region, and what a depth image says about it.

Not a thesis algorithm: the thesis plans on the surfaces in one frame. A jump planner that
assumes a surface cut off by the image's edge goes on out of view (`planners.jump`) needs to
know where that assumption can be checked, and to check it: `visible` projects points of the
region (robot frame) through the camera's pinhole (its intrinsics and pose, as a `DepthFrame`
carries them) and keeps those inside the image, in front of the camera, facing it and within
the depths the sensor returns; `evidence` compares each visible point's depth with the depth
image at its pixel. A return at the plane's depth supports the surface there; a return far
behind it, or none where the plane would be well within range, is free space: the surface is
not there. A return in front of it hides it (neither).

Units: metres, pixels; points (N, 3) in the robot base frame; `camera_to_base` (4, 4) takes
optical-frame coordinates (x right, y down, z forward) to the base frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon

from perception.boundary import from_plane_2d


@dataclass(frozen=True)
class ViewConfig:
    min_depth_m: float = 0.45  # the Xtion's nearest return (depth along the optical axis)
    max_depth_m: float = 2.0  # the farthest depth trusted for planes (as `surfaces_from_cloud`)
    depth_margin_m: float = 0.02  # a point counts as in range this far inside the limits
    edge_px: float = 4.0  # and this far inside the image's border
    tolerance_m: float = 0.03  # a return this near the plane's depth supports it
    spacing_m: float = 0.005  # region samples on this grid


@dataclass(frozen=True)
class Evidence:
    """Counts of visible region points by what the depth image shows at them."""

    supported: int  # a return at the plane's depth
    free: int  # a return far behind the plane, or none: the surface is not there
    hidden: int  # a return in front of the plane: something else in the way

    @property
    def observed(self) -> int:
        return self.supported + self.free


def region_points(
    region: Polygon, origin: np.ndarray, normal: np.ndarray, spacing_m: float
) -> np.ndarray:
    """Points (N, 3) on a grid of `spacing_m` inside `region` (plane coordinates about
    `origin`, `perception.boundary.plane_basis` axes of `normal`)."""
    if region.is_empty:
        return np.zeros((0, 3))
    x0, y0, x1, y1 = region.bounds
    xs = np.arange(x0 + spacing_m / 2, x1, spacing_m)
    ys = np.arange(y0 + spacing_m / 2, y1, spacing_m)
    gx, gy = (g.ravel() for g in np.meshgrid(xs, ys))
    inside = shapely.contains_xy(region, gx, gy)
    return from_plane_2d(np.column_stack([gx[inside], gy[inside]]), origin, normal)


def image_shape(intrinsics: tuple[float, float, float, float]) -> tuple[int, int]:
    """(height, width) [px] of an image whose principal point is its centre."""
    _, _, cx, cy = intrinsics
    return int(round(2 * cy + 1)), int(round(2 * cx + 1))


def visible(
    points: np.ndarray,
    normal: np.ndarray,
    camera_to_base: np.ndarray,
    intrinsics: tuple[float, float, float, float],
    config: ViewConfig | None = None,
    shape: tuple[int, int] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Which `points` (on a plane of unit `normal`) the camera sees: (mask (N,), column (N,),
    row (N,) [px, rounded], depth (N,) [m]); column, row and depth are valid where masked."""
    cfg = config or ViewConfig()
    fx, fy, cx, cy = intrinsics
    h, w = shape or image_shape(intrinsics)
    rot, pos = camera_to_base[:3, :3], camera_to_base[:3, 3]
    cam = (np.asarray(points, float) - pos) @ rot
    z = cam[:, 2]
    safe = np.where(z > 1e-6, z, 1.0)
    u = fx * cam[:, 0] / safe + cx
    v = fy * cam[:, 1] / safe + cy
    m = cfg.edge_px
    mask = (
        (z >= cfg.min_depth_m + cfg.depth_margin_m)
        & (z <= cfg.max_depth_m - cfg.depth_margin_m)
        & (u >= m)
        & (u <= w - 1 - m)
        & (v >= m)
        & (v <= h - 1 - m)
        & ((pos - points) @ np.asarray(normal, float) > 0.0)  # the plane faces the camera
    )
    col = np.clip(np.rint(u), 0, w - 1).astype(int)
    row = np.clip(np.rint(v), 0, h - 1).astype(int)
    return mask, col, row, z


def depth_image(
    points_camera_m: np.ndarray,
    intrinsics: tuple[float, float, float, float],
    shape: tuple[int, int] | None = None,
) -> np.ndarray:
    """The depth image (H, W) [m, 0 = no return] a frame's optical-frame cloud came from (each
    point back on its pixel), for a frame that carries no image."""
    fx, fy, cx, cy = intrinsics
    h, w = shape or image_shape(intrinsics)
    image = np.zeros((h, w))
    pts = np.asarray(points_camera_m, float)
    pts = pts[pts[:, 2] > 1e-6]
    u = np.rint(fx * pts[:, 0] / pts[:, 2] + cx).astype(int)
    v = np.rint(fy * pts[:, 1] / pts[:, 2] + cy).astype(int)
    ok = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    image[v[ok], u[ok]] = pts[ok, 2]
    return image


def evidence(
    points: np.ndarray,
    normal: np.ndarray,
    camera_to_base: np.ndarray,
    intrinsics: tuple[float, float, float, float],
    depth_m: np.ndarray,
    config: ViewConfig | None = None,
) -> Evidence:
    """What the depth image (H, W) [m, 0 = no return] shows at the visible `points`."""
    cfg = config or ViewConfig()
    mask, col, row, z = visible(points, normal, camera_to_base, intrinsics, cfg, depth_m.shape)
    measured = depth_m[row[mask], col[mask]]
    expected = z[mask]
    returned = measured > 0.0
    supported = returned & (np.abs(measured - expected) <= cfg.tolerance_m)
    free = ~returned | (measured > expected + cfg.tolerance_m)
    hidden = returned & (measured < expected - cfg.tolerance_m)
    return Evidence(int(supported.sum()), int(free.sum()), int(hidden.sum()))
