"""The structure graph of a segmented steel structure: Algorithm 4 of the thesis.

Steps (thesis line numbers): cluster centres (3); neighbour matrix, two clusters being
neighbours when their points come within `touch_m` of each other along a border (4); the
border points between neighbours and their middle points (5-6); vertices = centres and border
middles (7); edges centre - border middle - centre for every neighbour pair (8); a PCA
feature line through each bar cluster (9) and its intersections with the cluster's extent (10);
an intersection farther than `d_min_m` from every vertex becomes a vertex joined to its cluster
centre (11-19).

Departures from the thesis:
- Every edge is checked against the steel outline (the thesis's Cross and T graphs had edges
  leaving the steel, Fig. 5.5). An edge that leaves it is re-routed through one cluster point
  (the shortest two-leg detour on steel) or, failing that, dropped and listed in `dropped`.
- Feature lines are fitted to bar clusters only: a cross area has no axis. A bar cluster that
  is not elongated (a short, wide arm, whose PCA axis can lie across it) takes the direction
  from the middle of its borders through its centre instead.
- Neighbours must share a border at least `border_min_m` long (a corner contact between two
  arms of a cross is not a border: its edges would cross open space), and the contact distance
  grows with the cloud's point spacing (three median neighbour gaps at least).
- Two bars that both border one cross area get no border vertex of their own: their contact
  is the wedge beside the junction (a strip segmentation's bars touch there), its middle lies
  off the steel or in the gap between the bars that the outline's closing fills, and the
  junction already joins them. Bars with no common cross area (one bar split in two) keep it.
- The line's intersection with the boundary is taken at the `end_quantile` quantiles of the
  cluster's points along the line (within a band around it), robust to noise and stray points.
- Lines 12-18 read "add if farther than d_min from V[j]" inside the loop over j; the intent,
  kept here, is "farther than d_min from every vertex".
- An end vertex must lie on the steel's boundary (within `end_boundary_m`), as line 10's
  "intersection with the boundary" says: where a bar meets a cross area at an acute angle (a
  K), its points reach past the border into the wedge, and the line's end there, inside the
  steel, made a spurious free end in the middle of the junction.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import networkx as nx
import numpy as np
import shapely
from scipy.spatial import cKDTree
from shapely.geometry import LineString

from planners.errors import GraphError
from planners.free_space import as_polygon


class ClusterLike(Protocol):
    """What Algorithm 4 needs of a cluster (perception.segmentation.Cluster has it)."""

    @property
    def id(self) -> int: ...
    @property
    def kind(self) -> str: ...  # "bar" or "cross"
    @property
    def points_xy(self) -> np.ndarray: ...  # (k, 2) metres
    @property
    def centroid_xy(self) -> np.ndarray: ...  # (2,) metres


@dataclass(frozen=True)
class GraphParams:
    """Thresholds of Algorithm 4, metres (fractions for `end_quantile`)."""

    d_min_m: float = 0.10
    touch_m: float = 0.03
    border_min_m: float = 0.10
    band_m: float = 0.03
    end_quantile: float = 0.005
    on_steel_tol_m: float = 0.0005
    detour_candidates: int = 400
    elongation: float = 2.0  # length / width ratio above which a bar's PCA axis is trusted
    end_boundary_m: float = 0.04  # a free end lies this close to the steel's boundary


@dataclass(frozen=True)
class StructureGraph:
    """Algorithm 4's graph. Node attrs `pos` (x, y) [m], `kind` ("centre", "border", "end",
    "detour"), `clusters`; edge attr `length` [m]."""

    graph: nx.Graph
    dropped: tuple[tuple[int, int], ...] = field(default=())

    def positions(self) -> dict[int, np.ndarray]:
        return {n: np.asarray(d["pos"]) for n, d in self.graph.nodes(data=True)}

    def segments(self) -> np.ndarray:
        """Shape (E, 2, 2): every edge as its two end points."""
        pos = self.positions()
        return np.array([[pos[a], pos[b]] for a, b in self.graph.edges()]).reshape(-1, 2, 2)

    def nearest_node(self, xy: np.ndarray) -> int:
        pos = self.positions()
        return min(pos, key=lambda n: float(np.linalg.norm(pos[n] - np.asarray(xy))))

    def farthest_node(self, xy: np.ndarray) -> int:
        pos = self.positions()
        return max(pos, key=lambda n: float(np.linalg.norm(pos[n] - np.asarray(xy))))

    def to_dict(self) -> dict:
        """{"nodes": [{"id", "pos": [x, y]}], "edges": [[u, v, length], ...]} for JSON output."""
        return {
            "nodes": [
                {"id": n, "pos": [float(d["pos"][0]), float(d["pos"][1])]}
                for n, d in self.graph.nodes(data=True)
            ],
            "edges": [[a, b, float(d["length"])] for a, b, d in self.graph.edges(data=True)],
        }


def build_graph(
    clusters: object, outline_xy: object, params: GraphParams | None = None
) -> StructureGraph:
    """Algorithm 4 on clusters (each `ClusterLike`) and the steel outline (polygon or (M, 2))."""
    p = params or GraphParams()
    clusters = list(getattr(clusters, "clusters", clusters))
    if not clusters:
        raise GraphError("no clusters to build a structure graph from")
    pts = []
    for c in clusters:
        xy = np.asarray(c.points_xy, float).reshape(-1, 2)
        if xy.shape[0] < 3 or not np.isfinite(xy).all():
            raise GraphError(f"cluster {c.id}: needs >= 3 finite points, got {xy.shape[0]}")
        pts.append(xy)
    steel = as_polygon(outline_xy)
    steel_tol = steel.buffer(p.on_steel_tol_m)
    edge = steel.boundary
    shapely.prepare(steel_tol)
    trees = [cKDTree(xy) for xy in pts]
    touch = max(p.touch_m, 3.0 * _spacing(trees))
    centres = [np.asarray(c.centroid_xy, float).reshape(2) for c in clusters]

    g = nx.Graph()
    for k, c in enumerate(clusters):
        g.add_node(k, pos=tuple(centres[k]), kind="centre", clusters=(int(c.id),))
    borders: dict[tuple[int, int], np.ndarray] = {}
    for i in range(len(clusters)):
        for j in range(i + 1, len(clusters)):
            near = trees[j].query_ball_point(pts[i], touch, return_length=True) > 0
            if not near.any():
                continue
            near_j = trees[i].query_ball_point(pts[j], touch, return_length=True) > 0
            border = np.concatenate([pts[i][near], pts[j][near_j]])
            if _extent(border) >= p.border_min_m:  # else a corner contact, not a shared border
                borders[(i, j)] = border
    wanted: list[tuple[int, int, tuple[int, ...]]] = []
    for (i, j), border in borders.items():
        if _beside_junction(i, j, borders, clusters):
            continue
        node = g.number_of_nodes()
        g.add_node(
            node,
            pos=tuple(border.mean(axis=0)),
            kind="border",
            clusters=(int(clusters[i].id), int(clusters[j].id)),
        )
        wanted += [(i, node, (i, j)), (node, j, (i, j))]
    for k, c in enumerate(clusters):
        if c.kind != "bar":
            continue
        borders = [
            np.asarray(g.nodes[n]["pos"])
            for n in g.nodes
            if g.nodes[n]["kind"] == "border" and int(c.id) in g.nodes[n]["clusters"]
        ]
        for end in _feature_line_ends(pts[k], centres[k], borders, steel, p):
            others = np.array([g.nodes[n]["pos"] for n in g.nodes])
            at_boundary = edge.distance(shapely.Point(end)) <= p.end_boundary_m
            if at_boundary and np.min(np.linalg.norm(others - end, axis=1)) > p.d_min_m:
                node = g.number_of_nodes()
                g.add_node(node, pos=tuple(end), kind="end", clusters=(int(c.id),))
                wanted.append((k, node, (k,)))

    dropped = []
    for a, b, owners in wanted:
        via = _on_steel_route(g, a, b, steel_tol, [pts[o] for o in owners], p)
        if via is None:
            dropped.append((a, b))
            continue
        for q in via:
            g.add_node(q.node, pos=q.pos, kind="detour", clusters=())
        chain = [a, *(q.node for q in via), b]
        for u, v in zip(chain[:-1], chain[1:], strict=True):
            d = float(np.linalg.norm(np.subtract(g.nodes[u]["pos"], g.nodes[v]["pos"])))
            g.add_edge(u, v, length=max(d, 1e-9))
    g.remove_nodes_from(
        [
            n
            for n in list(g.nodes)
            if g.degree(n) == 0 and g.number_of_nodes() > 1 and g.nodes[n]["kind"] != "centre"
        ]
    )
    return StructureGraph(g, tuple(dropped))


def _beside_junction(
    i: int, j: int, borders: dict[tuple[int, int], np.ndarray], clusters: list
) -> bool:
    """True if bars i and j both border one cross area: their own contact is then the wedge
    beside the junction, and the junction already joins them."""
    if clusters[i].kind != "bar" or clusters[j].kind != "bar":
        return False
    return any(
        c.kind == "cross"
        and (min(i, k), max(i, k)) in borders
        and (min(j, k), max(j, k)) in borders
        for k, c in enumerate(clusters)
        if k not in (i, j)
    )


def _extent(xy: np.ndarray) -> float:
    """Length of a point set along its principal axis, metres."""
    if xy.shape[0] < 2:
        return 0.0
    d = xy - xy.mean(axis=0)
    axis = np.linalg.eigh(d.T @ d)[1][:, -1]
    along = d @ axis
    return float(along.max() - along.min())


def _spacing(trees: list[cKDTree]) -> float:
    """Median nearest-neighbour distance of the cluster points, metres."""
    gaps = [t.query(t.data[:: max(1, t.n // 200)], k=2)[0][:, 1] for t in trees if t.n >= 2]
    return float(np.median(np.concatenate(gaps))) if gaps else 0.0


def _feature_line_ends(
    xy: np.ndarray, centre: np.ndarray, borders: list[np.ndarray], steel, p: GraphParams
) -> list[np.ndarray]:
    """Where the bar's axis leaves its points: two points (x, y) on the axis, clipped to steel.

    The axis is the PCA line when the cluster is elongated; a short, wide arm (whose PCA axis
    can lie across it) points from the middle of its borders through its centre instead."""
    d = xy - centre
    vals, vecs = np.linalg.eigh(d.T @ d)
    axis = vecs[:, -1]
    if vals[-1] < p.elongation**2 * max(vals[0], 1e-12) and borders:
        away = centre - np.mean(borders, axis=0)
        if np.linalg.norm(away) > 0.01:
            axis = away / np.linalg.norm(away)
    along, across = d @ axis, d @ np.array([-axis[1], axis[0]])
    band = np.abs(across) <= p.band_m
    if band.sum() < 10:
        band = np.abs(across) <= np.quantile(np.abs(across), 0.2)
    lo, hi = np.quantile(along[band], [p.end_quantile, 1 - p.end_quantile])
    return [_clip_to_steel(centre, centre + f * axis, steel) for f in (lo, hi)]


def _clip_to_steel(centre: np.ndarray, end: np.ndarray, steel) -> np.ndarray:
    """`end` if on the steel piece that holds `centre`, else the farthest point the segment
    from `centre` reaches on that piece."""
    pieces = list(getattr(steel, "geoms", [steel]))
    home = next((q for q in pieces if q.covers(shapely.Point(centre))), None)
    if home is None or home.covers(shapely.Point(end)):
        return end
    part = LineString([centre, end]).intersection(home)
    runs = [q for q in getattr(part, "geoms", [part]) if q.geom_type == "LineString"]
    if not runs:
        return centre
    own = min(runs, key=lambda q: q.distance(shapely.Point(centre)))
    coords = np.asarray(own.coords)
    return coords[np.argmax(np.linalg.norm(coords - centre, axis=1))]


@dataclass(frozen=True)
class _Via:
    node: int
    pos: tuple[float, float]


def _on_steel_route(
    g: nx.Graph, a: int, b: int, steel, owner_pts: list[np.ndarray], p: GraphParams
) -> list[_Via] | None:
    """[] if the straight edge a-b is on steel, else a one-point detour on steel, else None."""
    pa, pb = np.asarray(g.nodes[a]["pos"]), np.asarray(g.nodes[b]["pos"])
    if steel.covers(LineString([pa, pb])):
        return []
    cand = np.concatenate(owner_pts)
    cost = np.linalg.norm(cand - pa, axis=1) + np.linalg.norm(cand - pb, axis=1)
    for k in np.argsort(cost)[: p.detour_candidates]:
        q = cand[k]
        if steel.covers(LineString([pa, q, pb])):
            return [_Via(max(g.nodes) + 1, (float(q[0]), float(q[1])))]
    return None
