"""Sensor model of the ASUS Xtion Pro Live depth camera (structured light, 640 x 480 at 30 Hz).

Applied to a perfect metric depth image (depth along the optical axis, metres):

- range limits: returns outside [min_range_m, max_range_m] are dropped (0 = no return);
- axial noise growing with the square of depth, sigma(z) = noise_coeff * z^2 with
  noise_coeff = 1.425e-3 1/m (Khoshelham & Elberink 2012, for the same PrimeSense sensor family);
- disparity quantisation: depth is computed from disparity d = f b / z in 1/8 pixel steps
  (f = 570 px, baseline b = 0.075 m), so steps grow as z^2 (about 2.9 mm at 1 m);
- missing pixels at depth edges (the projector's shadow and mixed pixels): a pixel whose depth
  jumps by more than `edge_jump_m` to a neighbour is dropped with probability `edge_dropout`;
- random dropout of `dropout` of all pixels (specular steel, IR interference).

`noise_scale` multiplies the noise (a fault case uses x3). Seeded: same rng, same frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class XtionModel:
    width: int = 640
    height: int = 480
    fovy_deg: float = 45.0  # vertical; horizontal follows from square pixels: 58 deg
    rate_hz: float = 30.0
    min_range_m: float = 0.45
    max_range_m: float = 3.5
    noise_coeff: float = 1.425e-3  # sigma = coeff * z^2 [m]
    focal_px: float = 570.0  # for disparity quantisation
    baseline_m: float = 0.075
    subpixel: float = 8.0  # disparity resolution 1/8 px
    edge_jump_m: float = 0.03
    edge_dropout: float = 0.7
    dropout: float = 0.005
    noise_scale: float = 1.0

    @property
    def intrinsics(self) -> tuple[float, float, float, float]:
        """(fx, fy, cx, cy) in pixels of the rendered image."""
        fy = (self.height / 2) / np.tan(np.radians(self.fovy_deg) / 2)
        return fy, fy, (self.width - 1) / 2, (self.height - 1) / 2

    def apply(self, depth: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Return a noisy copy of the perfect depth image (float32, 0 = no return)."""
        perfect = np.asarray(depth, dtype=np.float32)
        jump = self.edge_jump_m
        # depth edges: a jump to a horizontal or vertical neighbour
        dx = np.abs(np.diff(perfect, axis=1)) > jump
        dy = np.abs(np.diff(perfect, axis=0)) > jump
        edges = np.zeros(perfect.shape, dtype=bool)
        edges[:, 1:] |= dx
        edges[:, :-1] |= dx
        edges[1:, :] |= dy
        edges[:-1, :] |= dy
        keep = (perfect >= self.min_range_m) & (perfect <= self.max_range_m)
        u = rng.random(perfect.shape, dtype=np.float32)
        keep &= u >= self.dropout
        keep &= ~(edges & (u < self.dropout + self.edge_dropout * (1 - self.dropout)))
        out = np.zeros_like(perfect)
        z = perfect[keep]
        if self.noise_scale > 0:
            sigma = np.float32(self.noise_scale * self.noise_coeff)
            z = z + rng.standard_normal(z.shape, dtype=np.float32) * sigma * z * z
        fb = np.float32(self.focal_px * self.baseline_m)
        disparity = np.round(fb / np.maximum(z, np.float32(1e-3)) * self.subpixel) / self.subpixel
        z = np.where(disparity > 0, fb / np.maximum(disparity, np.float32(1e-9)), 0.0)
        # the sensor reports nothing outside its range, after noise and quantisation too
        z[(z < self.min_range_m) | (z > self.max_range_m)] = 0.0
        out[keep] = z
        return out

    def with_noise_scale(self, scale: float) -> XtionModel:
        from dataclasses import replace

        return replace(self, noise_scale=scale)


class Backprojector:
    """Depth image to (N, 3) float32 optical-frame points (x right, y down, z forward).

    Pixels with no return (0) are skipped. Row 0 of the image is its top.
    """

    def __init__(self, intrinsics: tuple[float, float, float, float], shape: tuple[int, int]):
        fx, fy, cx, cy = intrinsics
        h, w = shape
        self.shape = shape
        self.rx = ((np.arange(w, dtype=np.float32) - cx) / fx)[None, :].repeat(h, axis=0)
        self.ry = ((np.arange(h, dtype=np.float32) - cy) / fy)[:, None].repeat(w, axis=1)

    def __call__(self, depth: np.ndarray) -> np.ndarray:
        mask = depth > 0
        z = depth[mask]
        out = np.empty((z.size, 3), dtype=np.float32)
        np.multiply(self.rx[mask], z, out=out[:, 0])
        np.multiply(self.ry[mask], z, out=out[:, 1])
        out[:, 2] = z
        return out


class NoiseSource:
    """A seeded stand-in for `np.random.Generator` in the per-frame hot path.

    Normal deviates are drawn from a pool (2**21 values, made once from the generator) at a
    random offset per frame: one frame's noise is still i.i.d. N(0, 1); consecutive frames reuse
    the pool at different offsets. It saves about 2 ms of a 640 x 480 frame.
    """

    def __init__(self, rng: np.random.Generator, pool_size: int = 1 << 21):
        self.rng = rng
        self.pool = rng.standard_normal(pool_size, dtype=np.float32)

    def random(self, shape: tuple[int, ...], dtype=np.float32) -> np.ndarray:
        return self.rng.random(shape, dtype=dtype)

    def standard_normal(self, shape, dtype=np.float32) -> np.ndarray:
        n = int(np.prod(shape))
        if n > self.pool.size:
            return self.rng.standard_normal(shape, dtype=dtype)
        start = int(self.rng.integers(0, self.pool.size - n + 1))
        return self.pool[start : start + n].reshape(shape)


def depth_to_points(depth: np.ndarray, intrinsics: tuple[float, float, float, float]) -> np.ndarray:
    """Back-project a depth image to (N, 3) points in the optical frame (see `Backprojector`)."""
    return Backprojector(intrinsics, depth.shape)(depth)
