"""Euler trail of a connected multigraph by Hierholzer's algorithm (step 24 of Algorithm 5).

Departure from the thesis: it names Fleury's algorithm (O(m^2) with its bridge tests); this is
Hierholzer's, O(m), iterative so that long trails do not hit Python's recursion limit.
"""

from __future__ import annotations

import numpy as np

from planners.errors import RouteError


def euler_trail(num_nodes: int, u: np.ndarray, v: np.ndarray, start: int) -> list[tuple[int, int]]:
    """Walk every edge (u[k], v[k]) exactly once from `start`: a list of (node, edge) steps.

    The first step is (start, -1); each later step (x, k) arrives at node x along edge k. Raises
    RouteError if the edges are not connected to `start` or the degrees admit no trail from it.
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
    stack = [(start, -1)]
    trail: list[tuple[int, int]] = []
    while stack:
        x, via = stack[-1]
        p = ptr[x]
        end = stop[x]
        while p < end and used[edge_l[p]]:
            p += 1
        if p == end:
            ptr[x] = p
            trail.append(stack.pop())
        else:
            ptr[x] = p + 1
            used[edge_l[p]] = 1
            stack.append((ends_l[p], edge_l[p]))
    trail.reverse()
    if len(trail) != m + 1:
        raise RouteError(f"the walked members are not connected to the start ({len(trail) - 1} "
                         f"of {m} reachable)")
    return trail
