"""The shortest inspection walk from a fixed start to a fixed end: Algorithm 5 of the thesis.

Walk every (required) member at least once, start at s, end at t. `method="exact"` (default):
a minimum-weight T-join with T = odd(required) symmetric-difference {s, t} (s = t gives the
closed Chinese-postman tour) added to the required members, then an Euler trail. This is optimal
whenever the required members with s and t form one connected piece (always so when every member
is required on a connected graph).

Departures from the thesis:
- The thesis's case analysis (steps 4-22) greedily joins an even s or t to its nearest odd node
  before matching the rest; that is kept as `method="thesis"` for comparison and is not always
  optimal. The exact method folds s and t into T instead. `method="closure"` is the exact method
  with networkx's metric-closure matching in place of PyMatching (the cross-check and peer).
- With s = t the thesis's cases do not apply; `thesis` then matches all odd nodes (closed tour).
- Euler trail by Hierholzer, not Fleury (see `planners.euler`).
- Multigraphs and `required` flags. When the required members (with s and t) fall apart into
  several pieces the problem is the NP-hard rural postman problem: the pieces are first joined
  by a minimum spanning tree of shortest paths between them (Frederickson's heuristic), the
  result is then marked `exact=False`.
"""

from __future__ import annotations

from collections.abc import Hashable
from dataclasses import dataclass
from typing import NamedTuple

import networkx as nx
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, dijkstra

from planners.edge_list import EdgeList, edge_list
from planners.errors import DisconnectedGraph, RouteError
from planners.euler import euler_trail
from planners.tjoin import path_members, shortest_graph, tjoin_closure, tjoin_sparse

METHODS = ("exact", "thesis", "closure")


class RouteStep(NamedTuple):
    """One member walked from `u` to `v`; `member` indexes the input members (input order)."""

    u: Hashable
    v: Hashable
    member: int
    length: float
    deadhead: bool  # a repeat walk of a member, or a walk over a non-required member


@dataclass(frozen=True)
class RouteResult:
    """An inspection walk. Lengths in the members' unit; `order` = node ids, first s, last t."""

    length: float
    required_length: float
    deadhead_length: float
    order: tuple[Hashable, ...]
    steps: tuple[RouteStep, ...]
    method: str
    exact: bool

    @property
    def edges(self) -> tuple[tuple[Hashable, Hashable, bool], ...]:
        """(u, v, deadhead) per step in walking order."""
        return tuple((s.u, s.v, s.deadhead) for s in self.steps)


def inspection_route(
    graph_or_edges: object,
    start: Hashable,
    end: Hashable,
    method: str = "exact",
    required: object = None,
) -> RouteResult:
    """Shortest walk from `start` to `end` over every required member (see module docstring).

    graph_or_edges: a networkx (Multi)Graph with edge attr `length`, a `StructureGraph`, an
    `EdgeList`, or (u, v, length[, required]) tuples. `required`: see `planners.edge_list`.
    Raises GraphError / DisconnectedGraph on a bad graph, RouteError on a bad request.
    """
    if method not in METHODS:
        raise RouteError(f"unknown method {method!r} (choose from {', '.join(METHODS)})")
    edges = edge_list(graph_or_edges, required)
    index = edges.index()
    for name, node in (("start", start), ("end", end)):
        if node not in index:
            raise RouteError(f"{name} node {node!r} is not in the graph")
    s, t = index[start], index[end]
    n = edges.num_nodes
    adjacency = _adjacency(edges)
    count, labels = connected_components(adjacency, directed=False)
    if count > 1:
        raise DisconnectedGraph(
            [[edges.nodes[i] for i in np.flatnonzero(labels == c)] for c in range(count)]
        )
    walked = edges.required.astype(np.int64)
    exact = True
    links = _link_pieces(edges, adjacency, s, t)
    if links.size:  # exact still when nothing is required: the links are then the s-t path
        exact = not edges.required.any()
        np.add.at(walked, links, 1)
    if method == "thesis":
        if not edges.required.all():
            raise RouteError("method 'thesis' needs every member required")
        extra = _thesis_extra(edges, s, t)
    else:
        degree = np.bincount(
            np.concatenate([edges.u, edges.v]),
            weights=np.concatenate([walked, walked]),
            minlength=n,
        )
        odd = degree.astype(np.int64) % 2 == 1
        odd[s] ^= True
        odd[t] ^= True
        solver = tjoin_sparse if method == "exact" else tjoin_closure
        extra = solver(edges, odd).astype(np.int64)
    walked += extra
    if not exact:  # a third walk of a member is never needed (parity and pieces unchanged)
        walked -= 2 * ((walked - 1) // 2).clip(min=0)
    return _walk(edges, walked, s, t, method, exact)


def _adjacency(edges: EdgeList):
    """Sparse (n, n) matrix of the shortest member between each node pair (upper triangle)."""
    a, b = np.minimum(edges.u, edges.v), np.maximum(edges.u, edges.v)
    order = np.lexsort((edges.length, b, a))
    a, b, w = a[order], b[order], edges.length[order]
    first = np.ones(a.size, bool)
    first[1:] = (a[1:] != a[:-1]) | (b[1:] != b[:-1])
    n = edges.num_nodes
    return coo_matrix((w[first], (a[first], b[first])), shape=(n, n)).tocsr()


def _link_pieces(edges: EdgeList, adjacency, s: int, t: int) -> np.ndarray:
    """Members joining the pieces of required members (+ s, t) along an MST of shortest paths."""
    req = np.flatnonzero(edges.required)
    if req.size == edges.num_members:
        return np.zeros(0, np.int64)
    n = edges.num_nodes
    sub = coo_matrix((np.ones(req.size), (edges.u[req], edges.v[req])), shape=(n, n))
    _, labels = connected_components(sub, directed=False)
    touched = np.zeros(n, bool)
    touched[edges.u[req]] = touched[edges.v[req]] = True
    touched[[s, t]] = True
    pieces = sorted(set(labels[touched].tolist()))
    if len(pieces) <= 1:
        return np.zeros(0, np.int64)
    members = [np.flatnonzero(touched & (labels == p)) for p in pieces]
    dist = np.empty((len(pieces), len(pieces)))
    runs = []
    for i, nodes in enumerate(members):
        d, p, _ = dijkstra(
            adjacency, directed=False, indices=nodes, min_only=True, return_predecessors=True
        )
        runs.append((d, p))
        dist[i] = [d[other].min() for other in members]
    tree = nx.minimum_spanning_tree(nx.from_numpy_array(dist))
    g = shortest_graph(edges)
    links: list[int] = []
    for i, j in tree.edges():
        d, p = runs[i]
        path = [int(members[j][np.argmin(d[members[j]])])]
        while p[path[-1]] >= 0:
            path.append(int(p[path[-1]]))
        links += path_members(g, path[::-1])
    return np.asarray(links, np.int64)


def _thesis_extra(edges: EdgeList, s: int, t: int) -> np.ndarray:
    """Algorithm 5's case analysis: how often each member is walked beyond once."""
    g = shortest_graph(edges)
    degree = np.bincount(np.concatenate([edges.u, edges.v]), minlength=edges.num_nodes)
    odd = set(np.flatnonzero(degree % 2 == 1).tolist())
    extra = np.zeros(edges.num_members, np.int64)

    def add_path(a: int, b: int) -> None:
        for k in path_members(g, nx.dijkstra_path(g, a, b, weight="length")):
            extra[k] += 1

    if s == t:
        remaining = odd
    elif not odd:
        add_path(s, t)
        remaining = set()
    elif s in odd and t in odd:
        remaining = odd - {s, t}
    elif t in odd:
        dist = nx.single_source_dijkstra_path_length(g, s, weight="length")
        c = min(sorted(odd - {t}), key=lambda x: dist[x])
        add_path(s, c)
        remaining = odd - {t, c}
    elif s in odd:
        dist = nx.single_source_dijkstra_path_length(g, t, weight="length")
        c = min(sorted(odd - {s}), key=lambda x: dist[x])
        add_path(t, c)
        remaining = odd - {s, c}
    else:
        ds = nx.single_source_dijkstra_path_length(g, s, weight="length")
        dt = nx.single_source_dijkstra_path_length(g, t, weight="length")
        c1, c2 = min(
            ((a, b) for a in sorted(odd) for b in sorted(odd) if a != b),
            key=lambda ab: ds[ab[0]] + dt[ab[1]],
        )
        add_path(s, c1)
        add_path(t, c2)
        remaining = odd - {c1, c2}
    terminals = np.zeros(edges.num_nodes, bool)
    terminals[sorted(remaining)] = True
    return extra + tjoin_closure(edges, terminals)


def _walk(
    edges: EdgeList, walked: np.ndarray, s: int, t: int, method: str, exact: bool
) -> RouteResult:
    ids = np.repeat(np.arange(edges.num_members), walked)
    if ids.size == 0:
        return RouteResult(0.0, 0.0, 0.0, (edges.nodes[s],), (), method, exact)
    u, v = edges.u[ids], edges.v[ids]
    if s != t:  # a phantom member t - s closes the trail into a circuit; cut the circuit there
        u, v = np.append(u, t), np.append(v, s)
    nodes, via = euler_trail(edges.num_nodes, u, v, s)
    if s != t:
        i = via.index(ids.size)  # the phantom runs nodes[i] -> nodes[i + 1]
        nodes = nodes[i + 1 :] + nodes[1 : i + 1]
        via = via[i + 1 :] + via[:i]
        if nodes[0] != s:
            nodes, via = nodes[::-1], via[::-1]
    seen = bytearray(edges.num_members)
    names, members = edges.nodes, ids.tolist()
    required, lengths = edges.required.tolist(), edges.length.tolist()
    steps = []
    for a, b, k in zip(nodes[:-1], nodes[1:], via, strict=True):
        member = members[k]
        steps.append(
            RouteStep(
                names[a],
                names[b],
                member,
                lengths[member],
                bool(seen[member]) or not required[member],
            )
        )
        seen[member] = 1
    required_length = float(edges.length[edges.required].sum())
    length = float(edges.length[ids].sum())
    order = (edges.nodes[s],) + tuple(st.v for st in steps)
    return RouteResult(
        length, required_length, length - required_length, order, tuple(steps), method, exact
    )
