"""Euler trail of a connected multigraph by Hierholzer's algorithm (step 24 of Algorithm 5).

Departure from the thesis: it names Fleury's algorithm (O(m^2) with its bridge tests); this is
Hierholzer's, O(m), iterative so that long trails do not hit Python's recursion limit.
"""

from __future__ import annotations

import numpy as np

from planners.errors import RouteError


def euler_trail(
    num_nodes: int, u: np.ndarray, v: np.ndarray, start: int
) -> tuple[list[int], list[int]]:
    """Walk every edge (u[k], v[k]) exactly once from `start`: (nodes, edges) in walking order.

    nodes[0] = start and edge edges[i] runs nodes[i] -> nodes[i + 1]. Raises RouteError if the
    edges are not connected to `start`. The degrees must admit a trail from `start` (all even,
    or `start` and one other node odd); the caller ensures it.
    """
    m = int(u.shape[0])
    order = np.argsort(np.concatenate([u, v]), kind="stable")
    ends = np.concatenate([v, u])[order]
    edge_of = np.concatenate([np.arange(m), np.arange(m)])[order]
    offsets = np.searchsorted(np.concatenate([u, v])[order], np.arange(num_nodes + 1))
    ends_l, edge_l = ends.tolist(), edge_of.tolist()
    ptr = offsets[:-1].tolist()
    stop = offsets[1:].tolist()
    used = bytearray(m)
    stack_nodes, stack_edges = [start], [-1]
    nodes: list[int] = []
    edges: list[int] = []
    while stack_nodes:
        x = stack_nodes[-1]
        p = ptr[x]
        end = stop[x]
        while p < end and used[edge_l[p]]:
            p += 1
        if p == end:
            ptr[x] = p
            nodes.append(stack_nodes.pop())
            edges.append(stack_edges.pop())
        else:
            ptr[x] = p + 1
            used[edge_l[p]] = 1
            stack_nodes.append(ends_l[p])
            stack_edges.append(edge_l[p])
    if len(nodes) != m + 1:
        raise RouteError(
            f"the walked members are not connected to the start ({len(nodes) - 1} of {m} reachable)"
        )
    nodes.reverse()
    edges.reverse()
    return nodes, edges[1:]
