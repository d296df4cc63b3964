"""Ground truth of a generated scene: steel surfaces, bars, cross areas, structure graph.

Every scene builder returns one `SceneTruth` beside its MJCF. It is plain data (numbers, lists,
polygons as vertex lists) and round-trips through JSON, so tests and the robot software's
evaluations compare against it without importing the twin.

Conventions: world frame, z up, metres. A flat-bar layout lies in the plane z = `z_top`;
polygons of flat layouts are (x, y) vertex lists, counter-clockwise, not closed.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from shapely.geometry import Point, Polygon


@dataclass(frozen=True)
class SteelSurface:
    """One planar steel face: points x on it satisfy normal . x = offset, inside `outline`.

    `outline` and `holes` are 3-D vertex lists on the plane (world frame).
    """

    name: str
    normal: tuple[float, float, float]
    offset: float
    outline: list[list[float]]
    holes: list[list[list[float]]] = field(default_factory=list)

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return (origin, u, v): an origin on the plane and two in-plane unit axes."""
        n = np.asarray(self.normal, float)
        origin = np.asarray(self.outline[0], float)
        helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        u = np.cross(n, helper)
        u /= np.linalg.norm(u)
        v = np.cross(n, u)
        return origin, u, v

    def polygon_2d(self) -> Polygon:
        """The outline (with holes) in the plane's own (u, v) coordinates."""
        origin, u, v = self.basis()

        def to2d(pts: list[list[float]]) -> list[tuple[float, float]]:
            d = np.asarray(pts, float) - origin
            return list(zip(d @ u, d @ v, strict=True))

        return Polygon(to2d(self.outline), [to2d(h) for h in self.holes])

    def contains(self, point: np.ndarray, tol: float = 1e-3) -> bool:
        """True if `point` (3,) lies on this face: near the plane, inside the outline."""
        p = np.asarray(point, float)
        n = np.asarray(self.normal, float)
        if abs(float(n @ p) - self.offset) > tol:
            return False
        origin, u, v = self.basis()
        d = p - origin
        return bool(self.polygon_2d().covers(Point(float(d @ u), float(d @ v))))


@dataclass(frozen=True)
class Bar:
    """One structural member between two graph nodes: a flat bar's centre line and width.

    `region` is the member's own steel (its rectangle less the cross areas at its ends).
    """

    id: str
    p0: tuple[float, float]
    p1: tuple[float, float]
    width: float
    z_top: float
    region: list[list[float]]

    @property
    def length(self) -> float:
        return float(np.hypot(self.p1[0] - self.p0[0], self.p1[1] - self.p0[1]))


@dataclass(frozen=True)
class CrossArea:
    """A junction where bars meet: its outline and centre (where the graph node sits)."""

    id: str
    centre: tuple[float, float]
    outline: list[list[float]]


@dataclass(frozen=True)
class GraphNode:
    id: str
    pos: tuple[float, float]
    kind: str  # "cross" (a cross area) or "end" (a free bar end)


@dataclass(frozen=True)
class GraphEdge:
    u: str
    v: str
    length: float
    bar: str  # the Bar this edge stands for


@dataclass(frozen=True)
class SceneTruth:
    """Everything a scene knows about itself, for tests and evaluations."""

    shape: str
    seed: int
    params: dict[str, Any]
    steel_surfaces: list[SteelSurface]
    bars: list[Bar] = field(default_factory=list)
    cross_areas: list[CrossArea] = field(default_factory=list)
    nodes: list[GraphNode] = field(default_factory=list)
    edges: list[GraphEdge] = field(default_factory=list)
    spawn: dict[str, Any] = field(default_factory=dict)  # {"pos": [x,y,z], "yaw": rad, ...}
    extras: dict[str, Any] = field(default_factory=dict)  # scene-specific facts (targets, ...)

    def on_steel(self, point: np.ndarray, tol: float = 1e-3) -> bool:
        """True if `point` (3,) lies on any steel face."""
        return any(s.contains(point, tol) for s in self.steel_surfaces)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["graph"] = {"nodes": d.pop("nodes"), "edges": d.pop("edges")}
        return d

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> SceneTruth:
        graph = d.get("graph", {})
        return cls(
            shape=d["shape"],
            seed=int(d["seed"]),
            params=dict(d.get("params", {})),
            steel_surfaces=[_surface(s) for s in d["steel_surfaces"]],
            bars=[
                Bar(b["id"], tuple(b["p0"]), tuple(b["p1"]), b["width"], b["z_top"], b["region"])
                for b in d.get("bars", [])
            ],
            cross_areas=[
                CrossArea(c["id"], tuple(c["centre"]), c["outline"])
                for c in d.get("cross_areas", [])
            ],
            nodes=[GraphNode(n["id"], tuple(n["pos"]), n["kind"]) for n in graph.get("nodes", [])],
            edges=[
                GraphEdge(e["u"], e["v"], e["length"], e["bar"]) for e in graph.get("edges", [])
            ],
            spawn=dict(d.get("spawn", {})),
            extras=dict(d.get("extras", {})),
        )

    @classmethod
    def from_json(cls, text: str) -> SceneTruth:
        return cls.from_dict(json.loads(text))


def _surface(s: dict[str, Any]) -> SteelSurface:
    return SteelSurface(
        s["name"], tuple(s["normal"]), s["offset"], s["outline"], s.get("holes", [])
    )
