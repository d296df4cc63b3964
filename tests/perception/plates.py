"""Random steel plates for boundary and area tests (exact shapely polygons, seeded)."""

from __future__ import annotations

import numpy as np
from shapely import affinity
from shapely.geometry import Point, Polygon, box

KINDS = ("rectangle", "strip", "l_plate", "small_hole", "large_hole", "notch")


def random_plate(rng: np.random.Generator, kind: str) -> Polygon:
    """A plate of `kind`, rotated and shifted at random, near the origin."""
    if kind == "rectangle":
        poly = box(0, 0, rng.uniform(0.12, 0.6), rng.uniform(0.12, 0.6))
    elif kind == "strip":  # narrower than the foot's width
        poly = box(0, 0, rng.uniform(0.3, 0.8), rng.uniform(0.06, 0.185))
    elif kind == "l_plate":
        a, b = rng.uniform(0.25, 0.6, 2)
        wa, wb = rng.uniform(0.12, 0.32, 2)
        poly = box(0, 0, a, wa).union(box(0, 0, wb, b))
    elif kind in ("small_hole", "large_hole"):
        w, h = rng.uniform(0.25, 0.6, 2)
        r = rng.uniform(0.01, 0.03) if kind == "small_hole" else rng.uniform(0.05, 0.15)
        centre = Point(rng.uniform(0.3, 0.7) * w, rng.uniform(0.3, 0.7) * h)
        poly = box(0, 0, w, h).difference(centre.buffer(r, quad_segs=16))
    elif kind == "notch":
        w, h = rng.uniform(0.22, 0.6, 2)
        nw, nd = rng.uniform(0.03, 0.15), rng.uniform(0.03, min(0.2, 0.8 * h))
        x0 = rng.uniform(0.0, w - nw)
        poly = box(0, 0, w, h).difference(box(x0, h - nd, x0 + nw, h + 0.01))
    else:
        raise ValueError(kind)
    poly = affinity.rotate(poly, rng.uniform(0, 360), origin="centroid")
    c = poly.centroid
    return affinity.translate(poly, -c.x + rng.uniform(-0.1, 0.1), -c.y + rng.uniform(-0.1, 0.1))


def plates(n: int, seed: int = 0) -> list[tuple[str, Polygon]]:
    rng = np.random.default_rng(seed)
    return [(KINDS[i % len(KINDS)], random_plate(rng, KINDS[i % len(KINDS)])) for i in range(n)]


def as_polygon(poly) -> Polygon:
    return poly if isinstance(poly, Polygon) else max(poly.geoms, key=lambda g: g.area)
