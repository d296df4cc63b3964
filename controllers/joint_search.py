"""Bidirectional RRT-connect in joint space, for a carry no straight joint path clears.

Kuffner & LaValle's RRT-connect: two trees, from the start and the goal, take turns to grow a
step toward a uniform sample of the joint box, and the other tree then connects toward the new
node a step at a time; a path is found where they meet. Afterwards random shortcuts drop
waypoints whose skipping leg is free too. The caller says what is free (`leg_free`) and brings
the random generator, so the same generator gives the same path.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

LegFree = Callable[[np.ndarray, np.ndarray], bool]  # is the straight leg a -> b clear?


def rrt_connect(
    q0: np.ndarray,
    q1: np.ndarray,
    leg_free: LegFree,
    lower: np.ndarray,
    upper: np.ndarray,
    rng: np.random.Generator,
    iterations: int,
    step_rad: float,
) -> list[np.ndarray]:
    """Joint waypoints from q0 to q1 (both included, (6,) each) whose legs are all free, found
    within `iterations` samples of the box [lower, upper] and steps of at most `step_rad` per
    joint; [] if none."""
    trees = _Tree(q0), _Tree(q1)
    swapped = False  # trees[0] grows from q1
    for _ in range(iterations):
        sample = rng.uniform(lower, upper)
        a, b = trees
        k = a.nearest(sample)
        d = sample - a.nodes[k]
        new = a.nodes[k] + d * min(1.0, step_rad / max(float(np.abs(d).max()), 1e-9))
        if leg_free(a.nodes[k], new):
            a.add(new, k)
            # connect the other tree toward it, a step at a time
            j = b.nearest(new)
            while True:
                d = new - b.nodes[j]
                far = float(np.abs(d).max())
                nxt = b.nodes[j] + d * min(1.0, step_rad / max(far, 1e-9))
                if not leg_free(b.nodes[j], nxt):
                    break
                b.add(nxt, j)
                j = len(b.nodes) - 1
                if far <= step_rad:
                    path = _joined(trees)
                    if swapped:
                        path.reverse()
                    return path
        trees = trees[::-1]
        swapped = not swapped
    return []


class _Tree:
    """One RRT tree: its nodes (joint vectors), each node's parent (-1 at the root), and the
    nodes stacked in one array, so the nearest (in the largest joint difference; the first of
    equals) is one vectorised reduction, not a Python loop over thousands of nodes."""

    def __init__(self, root: np.ndarray):
        self.nodes = [root]
        self.parent = [-1]
        self._stack = np.empty((64, len(root)))
        self._stack[0] = root

    def nearest(self, q: np.ndarray) -> int:
        stack = self._stack[: len(self.nodes)]
        return int(np.argmin(np.abs(stack - q).max(axis=1)))

    def add(self, q: np.ndarray, parent: int) -> None:
        n = len(self.nodes)
        if n == len(self._stack):
            self._stack = np.concatenate([self._stack, np.empty_like(self._stack)])
        self._stack[n] = q
        self.nodes.append(q)
        self.parent.append(parent)


def _joined(trees) -> list[np.ndarray]:
    """The path through the two trees just connected: root of the first, its newest node,
    then back along the second to its root."""

    def back(nodes, parent):
        path, k = [], len(nodes) - 1
        while k >= 0:
            path.append(nodes[k])
            k = parent[k]
        return path

    first, second = trees
    return list(reversed(back(first.nodes, first.parent))) + back(second.nodes, second.parent)[1:]


def shortcut(
    path: list[np.ndarray], leg_free: LegFree, rng: np.random.Generator, tries: int = 40
) -> list[np.ndarray]:
    """`path` with waypoints dropped where the leg that skips them is free (random pairs)."""
    for _ in range(tries):
        if len(path) < 3:
            break
        i, j = sorted(rng.choice(len(path), 2, replace=False))
        if j - i > 1 and leg_free(path[i], path[j]):
            path = path[: i + 1] + path[j:]
    return path
