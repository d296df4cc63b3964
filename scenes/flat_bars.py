"""Flat-bar layouts of the thesis lab (Fig. 1.2, 5.5): Cross, K, L, I and T shapes.

Steel flat bars (boxes) lie on non-steel ground with their tops coplanar at z = thickness. Each
layout is drawn from a seed within the ranges of `FlatBarParams` (numbers or (low, high)
ranges, as dm_control's arenas take them): bar width 0.25-0.45 m, bar length 0.8-2.5 m,
thickness 10-20 mm, with angles and arm lengths varied per seed.

`layout(shape, seed)` returns the bar rectangles and the exact ground truth (steel outline,
members, cross areas, structure graph); `scenes.world` turns it into MJCF.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from shapely.geometry import Polygon
from shapely.ops import unary_union

from ara_sim import ConfigError
from scenes.truth import Bar, CrossArea, GraphEdge, GraphNode, SceneTruth, SteelSurface

SHAPES = ("cross", "k", "l", "i", "t")
Range = float | tuple[float, float]


@dataclass(frozen=True)
class FlatBarParams:
    """Parameter ranges of a flat-bar layout; a number fixes a value, a pair draws from it."""

    width_m: Range = (0.25, 0.45)
    length_m: Range = (0.8, 2.5)
    thickness_m: Range = (0.010, 0.020)

    def validate(self) -> None:
        for name, lo, hi in (
            ("width_m", 0.2, 1.0),
            ("length_m", 0.5, 6.0),
            ("thickness_m", 0.005, 0.05),
        ):
            value = getattr(self, name)
            lo_v, hi_v = (value, value) if np.isscalar(value) else value
            if not (lo <= lo_v <= hi_v <= hi):
                raise ConfigError(f"{name}={value!r} out of range [{lo}, {hi}]")


@dataclass(frozen=True)
class BarRect:
    """A physical bar: centre line p0 -> p1 and width; `ext0`/`ext1` extend the steel past it."""

    p0: np.ndarray
    p1: np.ndarray
    width: float
    ext0: float = 0.0
    ext1: float = 0.0

    @property
    def direction(self) -> np.ndarray:
        d = self.p1 - self.p0
        return d / np.linalg.norm(d)

    def polygon(self) -> Polygon:
        d = self.direction
        n = np.array([-d[1], d[0]])
        a = self.p0 - d * self.ext0
        b = self.p1 + d * self.ext1
        h = self.width / 2
        return Polygon([a - n * h, b - n * h, b + n * h, a + n * h])

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.p1 - self.p0) + self.ext0 + self.ext1)

    @property
    def centre(self) -> np.ndarray:
        d = self.direction
        return ((self.p0 - d * self.ext0) + (self.p1 + d * self.ext1)) / 2

    @property
    def yaw(self) -> float:
        d = self.direction
        return float(np.arctan2(d[1], d[0]))


def _draw(rng: np.random.Generator, r: Range) -> float:
    return float(r) if np.isscalar(r) else float(rng.uniform(r[0], r[1]))


def _unit(angle: float) -> np.ndarray:
    return np.array([np.cos(angle), np.sin(angle)])


def _bars_for(shape: str, rng: np.random.Generator, p: FlatBarParams) -> list[BarRect]:
    """The bar rectangles of one layout; lengths stay inside p.length_m per bar."""
    lo, hi = (p.length_m, p.length_m) if np.isscalar(p.length_m) else p.length_m

    def arm(min_len: float = 0.5) -> float:  # a half bar, from a junction out to a free end
        return float(rng.uniform(max(lo / 2, min_len), max(hi / 2, min_len)))

    def full() -> float:
        return _draw(rng, p.length_m)

    yaw = float(rng.uniform(-np.pi, np.pi))
    w = _draw(rng, p.width_m)
    o = np.zeros(2)
    if shape == "cross":
        phi = float(rng.uniform(np.radians(60), np.radians(120)))
        da, db = _unit(yaw), _unit(yaw + phi)
        return [
            BarRect(o - da * arm(), o + da * arm(), w),
            BarRect(o - db * arm(), o + db * arm(), _draw(rng, p.width_m)),
        ]
    if shape == "t":
        phi = float(rng.uniform(np.radians(70), np.radians(110)))
        da, db = _unit(yaw), _unit(yaw + phi)
        return [BarRect(o - da * arm(), o + da * arm(), w), BarRect(o, o + db * full(), w)]
    if shape == "l":
        phi = float(rng.uniform(np.radians(70), np.radians(110)))
        da, db = _unit(yaw), _unit(yaw + phi)
        return [
            BarRect(o, o + da * full(), w, ext0=w / 2),
            BarRect(o, o + db * full(), w, ext0=w / 2),
        ]
    if shape == "k":
        da = _unit(yaw)
        side = float(rng.choice([-1.0, 1.0]))
        up = float(rng.uniform(np.radians(35), np.radians(60)))
        down = float(rng.uniform(np.radians(35), np.radians(60)))
        d_up = _unit(yaw + side * up)
        d_dn = _unit(yaw + side * (np.pi - down))
        return [
            BarRect(o - da * arm(), o + da * arm(), w),
            BarRect(o, o + d_up * full(), w),
            BarRect(o, o + d_dn * full(), w),
        ]
    if shape == "i":
        web = full()
        da = _unit(yaw)
        dn = np.array([-da[1], da[0]])
        a, b = o - da * web / 2, o + da * web / 2
        return [
            BarRect(a, b, w),
            BarRect(a - dn * arm(0.45), a + dn * arm(0.45), w),
            BarRect(b - dn * arm(0.45), b + dn * arm(0.45), w),
        ]
    raise ConfigError(f"unknown flat-bar shape {shape!r} (choose from {', '.join(SHAPES)})")


def _segment_intersection(a: BarRect, b: BarRect, tol: float = 1e-6) -> np.ndarray | None:
    """Intersection of two centre lines (end points included, within `tol` metres)."""
    da, db = a.p1 - a.p0, b.p1 - b.p0
    denom = da[0] * db[1] - da[1] * db[0]
    if abs(denom) < 1e-12:
        return None
    w = b.p0 - a.p0
    s = (w[0] * db[1] - w[1] * db[0]) / denom
    t = (w[0] * da[1] - w[1] * da[0]) / denom
    ta, tb = tol / np.linalg.norm(da), tol / np.linalg.norm(db)
    if -ta <= s <= 1 + ta and -tb <= t <= 1 + tb:
        return a.p0 + np.clip(s, 0.0, 1.0) * da
    return None


def layout(
    shape: str, seed: int, params: FlatBarParams | None = None
) -> tuple[list[BarRect], SceneTruth]:
    """Draw a flat-bar layout of `shape` from `seed`: its bars and its exact ground truth."""
    shape = shape.lower()
    if shape not in SHAPES:
        raise ConfigError(f"unknown flat-bar shape {shape!r} (choose from {', '.join(SHAPES)})")
    if not isinstance(seed, int | np.integer) or seed < 0:
        raise ConfigError(f"seed must be a non-negative integer, got {seed!r}")
    params = params or FlatBarParams()
    params.validate()
    rng = np.random.default_rng([int(seed), SHAPES.index(shape)])
    thickness = _draw(rng, params.thickness_m)
    bars = _bars_for(shape, rng, params)
    return bars, truth_from_bars(shape, int(seed), bars, thickness)


def truth_from_bars(
    shape: str,
    seed: int,
    bars: list[BarRect],
    thickness: float,
    z_top: float | None = None,
    node_prefix: str = "n",
    bar_prefix: str = "b",
) -> SceneTruth:
    """Exact ground truth of coplanar flat bars with their tops at `z_top` (default: thickness)."""
    top = thickness if z_top is None else z_top

    # Junctions: where centre lines meet (merged within a few millimetres).
    junctions: list[np.ndarray] = []
    on_bar: list[list[np.ndarray]] = [[b.p0, b.p1] for b in bars]
    for i in range(len(bars)):
        for j in range(i + 1, len(bars)):
            x = _segment_intersection(bars[i], bars[j])
            if x is None:
                continue
            match = next((k for k in junctions if np.linalg.norm(k - x) < 5e-3), None)
            if match is None:
                junctions.append(x)
                match = x
            on_bar[i].append(match)
            on_bar[j].append(match)

    rects = [b.polygon() for b in bars]
    cross_polys = []
    for x in junctions:
        meeting = [
            k for k, pts in enumerate(on_bar) if any(np.linalg.norm(q - x) < 5e-3 for q in pts)
        ]
        pieces = [rects[a].intersection(rects[b]) for a in meeting for b in meeting if a < b]
        cross_polys.append(unary_union(pieces).convex_hull)

    def node_id(pt: np.ndarray, nodes: list[GraphNode]) -> str:
        for n in nodes:
            if np.linalg.norm(np.asarray(n.pos) - pt) < 5e-3:
                return n.id
        kind = "cross" if any(np.linalg.norm(j - pt) < 5e-3 for j in junctions) else "end"
        nodes.append(GraphNode(f"{node_prefix}{len(nodes)}", (float(pt[0]), float(pt[1])), kind))
        return nodes[-1].id

    nodes: list[GraphNode] = []
    for x in junctions:
        node_id(x, nodes)
    truth_bars: list[Bar] = []
    edges: list[GraphEdge] = []
    all_cross = unary_union(cross_polys) if cross_polys else Polygon()
    for k, bar in enumerate(bars):
        d = bar.direction
        pts = sorted(on_bar[k], key=lambda q: float((q - bar.p0) @ d))
        uniq: list[np.ndarray] = []
        for q in pts:
            if not uniq or np.linalg.norm(q - uniq[-1]) > 5e-3:
                uniq.append(q)
        for a, b in zip(uniq[:-1], uniq[1:], strict=True):
            u, v = node_id(a, nodes), node_id(b, nodes)
            # the member's rectangle lies inside its bar's by construction (intersecting the two
            # nearly identical rectangles trips GEOS on their shared edges)
            seg = BarRect(a, b, bar.width).polygon().difference(all_cross)
            polys = [g for g in getattr(seg, "geoms", [seg]) if g.geom_type == "Polygon"]
            region = max(polys, key=lambda g: g.area)
            bar_id = f"{bar_prefix}{len(truth_bars)}"
            truth_bars.append(
                Bar(
                    bar_id,
                    (float(a[0]), float(a[1])),
                    (float(b[0]), float(b[1])),
                    bar.width,
                    top,
                    _ring(region),
                )
            )
            edges.append(GraphEdge(u, v, float(np.linalg.norm(b - a)), bar_id))

    steel = unary_union(rects)
    surface = SteelSurface(
        name=("bars_top" if bar_prefix == "b" else f"{bar_prefix}bars_top"),
        normal=(0.0, 0.0, 1.0),
        offset=top,
        outline=[[x, y, top] for x, y in _ring(steel)],
        holes=[[[x, y, top] for x, y in list(h.coords)[:-1]] for h in steel.interiors],
    )
    crosses = [
        CrossArea(f"c{i}", (float(junctions[i][0]), float(junctions[i][1])), _ring(poly))
        for i, poly in enumerate(cross_polys)
    ]
    # Spawn: mobile mode on the longest member, facing along it, centred on the bar.
    longest = max(truth_bars, key=lambda b: b.length)
    a, b = np.asarray(longest.p0), np.asarray(longest.p1)
    spawn_end = (
        a
        if next(n for n in nodes if n.id == edges[truth_bars.index(longest)].u).kind == "end"
        else b
    )
    other = b if spawn_end is a else a
    heading = (other - spawn_end) / np.linalg.norm(other - spawn_end)
    spawn_xy = spawn_end + heading * min(0.65, longest.length - 0.1)
    truth = SceneTruth(
        shape=shape,
        seed=int(seed),
        params={
            "thickness_m": thickness,
            "widths_m": [b.width for b in bars],
            "lengths_m": [b.length for b in bars],
        },
        steel_surfaces=[surface],
        bars=truth_bars,
        cross_areas=crosses,
        nodes=nodes,
        edges=edges,
        spawn={
            "pos": [float(spawn_xy[0]), float(spawn_xy[1]), top],
            "yaw": float(np.arctan2(heading[1], heading[0])),
        },
    )
    return truth


def _ring(poly: Polygon) -> list[list[float]]:
    """Exterior of a polygon as a CCW vertex list without the closing vertex."""
    from shapely.geometry.polygon import orient

    ext = orient(poly, 1.0).exterior
    return [[float(x), float(y)] for x, y in list(ext.coords)[:-1]]
