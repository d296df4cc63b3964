"""Minimum-weight T-joins: the edge sets that make a walk over every member possible.

Step 23 of Algorithm 5 of the thesis ("find a set of edges whose sum is shortest to convert all
vertices in S_mov to even vertices"), solved two ways:

- `tjoin_sparse`: sparse blossom matching (PyMatching) on the member graph itself, with the
  terminals as detection events; no metric closure, near-linear in practice. PyMatching turns
  weights into integers relative to the largest (and refuses any above 2^24 - 1), so the lengths
  are scaled to a largest of 2^20 first, and where the longest member is more than
  `SPARSE_MAX_RATIO` times the shortest the closure below solves it instead: on random
  12-node graphs the two agreed up to a ratio of 1e4 and PyMatching's join came out longer in
  1 of 100 at 1e5, 4 at 1e6, a third at 1e7.
- `tjoin_closure`: the classic route (as the postman_problems package does): Dijkstra from every
  terminal, minimum-weight perfect matching on the metric closure with networkx, paths toggled
  into the join. Exact, slow; the cross-check and the benchmark's peer.

Departure: the thesis matches shortest paths on the metric closure; the default here never
builds it. Both return a boolean mask over members (each member at most once: a minimum T-join
never needs a member twice).
"""

from __future__ import annotations

import networkx as nx
import numpy as np
import pymatching
from scipy.sparse import csc_matrix

from planners.edge_list import EdgeList

SPARSE_MAX_RATIO = 1e3  # longest over shortest member PyMatching is trusted with
SPARSE_TOP_WEIGHT = 2.0**20  # the longest member's weight handed to PyMatching


def tjoin_sparse(edges: EdgeList, terminals: np.ndarray) -> np.ndarray:
    """Members of a minimum-weight T-join, T = nodes where `terminals` (shape (n,) bool) is set."""
    m = edges.num_members
    if not terminals.any():
        return np.zeros(m, bool)
    longest = float(edges.length.max())
    if longest > SPARSE_MAX_RATIO * float(edges.length.min()):
        return tjoin_closure(edges, terminals)
    rows = np.concatenate([edges.u, edges.v])
    cols = np.concatenate([np.arange(m), np.arange(m)])
    check = csc_matrix((np.ones(2 * m, np.uint8), (rows, cols)), shape=(edges.num_nodes, m))
    matching = pymatching.Matching(check, weights=edges.length * (SPARSE_TOP_WEIGHT / longest))
    return matching.decode(terminals.astype(np.uint8)).astype(bool)


def shortest_graph(edges: EdgeList) -> nx.Graph:
    """Simple graph on node indices keeping the shortest of parallel members (attr `member`)."""
    g = nx.Graph()
    g.add_nodes_from(range(edges.num_nodes))
    for k in np.argsort(-edges.length, kind="stable"):
        g.add_edge(int(edges.u[k]), int(edges.v[k]), length=float(edges.length[k]), member=int(k))
    return g


def path_members(g: nx.Graph, path: list[int]) -> list[int]:
    """Member indices along a node path of `shortest_graph`."""
    return [g.edges[a, b]["member"] for a, b in zip(path[:-1], path[1:], strict=True)]


def tjoin_closure(edges: EdgeList, terminals: np.ndarray) -> np.ndarray:
    """The same T-join through networkx matching on the metric closure of the terminals."""
    mask = np.zeros(edges.num_members, bool)
    t_nodes = [int(i) for i in np.flatnonzero(terminals)]
    if not t_nodes:
        return mask
    g = shortest_graph(edges)
    paths = {}
    closure = nx.Graph()
    for a in t_nodes:
        dist, path = nx.single_source_dijkstra(g, a, weight="length")
        paths[a] = path
        for b in t_nodes:
            if b > a:
                closure.add_edge(a, b, weight=dist[b])
    for a, b in nx.min_weight_matching(closure):
        for k in path_members(g, paths[min(a, b)][max(a, b)]):
            mask[k] ^= True
    return mask
