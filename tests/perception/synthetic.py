"""Synthetic clouds from exact geometry, with an ASUS Xtion-like sensor model.

Independent of `perception/`: a pinhole ray caster onto horizontal polygons (robot base frame,
z up) and grid samplers. Noise model: axial sigma 1.425e-3 * z^2 m (Khoshelham & Elberink
2012), disparity quantisation (f = 570 px, baseline 7.5 cm, 1/8 px sub-pixel), a little lateral
noise, and missing returns near depth edges and polygon borders.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon

FX_640 = 570.3  # Xtion focal length at 640 x 480 [px]
BASELINE_M = 0.075
SUBPIXEL = 1.0 / 8.0


def axial_sigma_m(depth_m: np.ndarray) -> np.ndarray:
    return 1.425e-3 * np.asarray(depth_m) ** 2


def quantise_depth(depth_m: np.ndarray, fx: float = FX_640) -> np.ndarray:
    """Round depth to the Xtion's disparity steps (1/8 px)."""
    disparity = fx * BASELINE_M / np.maximum(depth_m, 1e-6)
    disparity = np.round(disparity / SUBPIXEL) * SUBPIXEL
    return fx * BASELINE_M / np.maximum(disparity, 1e-9)


def camera_to_base(
    height_m: float = 0.40, pitch_deg: float = 45.0, x_m: float = 0.10
) -> np.ndarray:
    """T_{rb,c}: a camera `height_m` above the base plane at x = `x_m`, looking along +x and
    pitched down by `pitch_deg` (optical frame: x right, y down, z forward)."""
    th = np.radians(pitch_deg)
    zc = np.array([np.cos(th), 0.0, -np.sin(th)])
    xc = np.array([0.0, -1.0, 0.0])
    yc = np.cross(zc, xc)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([xc, yc, zc])
    T[:3, 3] = [x_m, 0.0, height_m]
    return T


@dataclass(frozen=True)
class Surface:
    """A horizontal polygon (base frame x, y) at height z_m."""

    polygon: Polygon
    z_m: float


def render(
    surfaces: list[Surface],
    T_cam: np.ndarray,
    rng: np.random.Generator,
    width: int = 320,
    height: int = 240,
    noise: bool = True,
    edge_dropout_m: float = 0.004,
) -> np.ndarray:
    """Camera-frame points (N, 3) of the surfaces seen by a 58 x 45 deg depth camera."""
    fx = FX_640 * width / 640.0
    fy = fx
    u, v = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    d_c = np.stack(
        [(u.ravel() - width / 2) / fx, (v.ravel() - height / 2) / fy, np.ones(u.size)], axis=1
    )
    R, o = T_cam[:3, :3], T_cam[:3, 3]
    d_b = d_c @ R.T
    best = np.full(u.size, np.inf)
    near_edge = np.zeros(u.size, dtype=bool)
    for s in surfaces:
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (s.z_m - o[2]) / d_b[:, 2]
        ok = np.isfinite(t) & (t > 0) & (t < best)
        hit = o + t[:, None] * d_b
        inside = np.zeros(u.size, dtype=bool)
        inside[ok] = shapely.contains_xy(s.polygon, hit[ok, 0], hit[ok, 1])
        best[inside] = t[inside]
        if noise and edge_dropout_m > 0:
            edge = np.zeros(u.size, dtype=bool)
            edge[inside] = shapely.dwithin(
                s.polygon.boundary, shapely.points(hit[inside, :2]), edge_dropout_m
            )
            near_edge = np.where(inside, edge, near_edge)
    valid = np.isfinite(best)
    if noise:
        valid &= ~(near_edge & (rng.random(u.size) < 0.6))
        valid &= rng.random(u.size) > 0.01
    depth = best[valid]
    rays = d_c[valid]
    if noise:
        depth = quantise_depth(
            depth + rng.normal(0, 1, depth.size) * axial_sigma_m(depth), fx * 640.0 / width
        )
    pts = rays * depth[:, None]
    if noise:
        pts[:, :2] += rng.normal(0, 0.3e-3, (len(pts), 2))
    return pts


def sample_polygon(
    polygon: Polygon,
    z_m: float,
    rng: np.random.Generator,
    spacing_m: float = 0.002,
    noise: bool = True,
    depth_m: float = 0.6,
    edge_dropout_m: float = 0.004,
) -> np.ndarray:
    """Points (N, 3) on `polygon` at height z: a jittered grid seen from `depth_m` away."""
    x0, y0, x1, y1 = polygon.bounds
    gx, gy = np.meshgrid(np.arange(x0, x1, spacing_m), np.arange(y0, y1, spacing_m))
    xy = np.stack([gx.ravel(), gy.ravel()], axis=1)
    xy = xy + rng.uniform(0, spacing_m, 2)
    if noise:
        xy = xy + rng.normal(0, spacing_m * 0.15, xy.shape)
    xy = xy[shapely.contains_xy(polygon, xy[:, 0], xy[:, 1])]
    if noise and edge_dropout_m > 0:
        edge = _near_edge(polygon, xy, edge_dropout_m)
        xy = xy[~(edge & (rng.random(len(xy)) < 0.6))]
    z = np.full(len(xy), float(z_m))
    if noise:
        z = z + rng.normal(0, 1, len(xy)) * axial_sigma_m(depth_m)
        step = depth_m**2 / (FX_640 * BASELINE_M) * SUBPIXEL
        z = np.round(z / step) * step
    return np.column_stack([xy, z])


def _near_edge(polygon: Polygon, xy: np.ndarray, dist_m: float) -> np.ndarray:
    """Which points (N, 2) inside `polygon` lie within `dist_m` of its boundary."""
    out = np.zeros(len(xy), dtype=bool)
    core = polygon.buffer(-dist_m)
    maybe = ~shapely.contains_xy(core, xy[:, 0], xy[:, 1]) if not core.is_empty else ~out
    out[maybe] = shapely.dwithin(polygon.boundary, shapely.points(xy[maybe]), dist_m)
    return out


def structure_xy(
    polygon: Polygon, rng: np.random.Generator, spacing_m: float = 0.025, noise: bool = True
) -> np.ndarray:
    """A downsampled structure cloud projected to the xy plane (N, 2)."""
    return sample_polygon(polygon, 0.0, rng, spacing_m, noise, edge_dropout_m=0.01)[:, :2]
