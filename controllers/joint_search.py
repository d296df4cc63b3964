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
    trees = ([q0], [-1]), ([q1], [-1])
    swapped = False  # trees[0] grows from q1
    for _ in range(iterations):
        sample = rng.uniform(lower, upper)
        (nodes_a, parent_a), (nodes_b, parent_b) = trees
        k = int(np.argmin([np.abs(n - sample).max() for n in nodes_a]))
        d = sample - nodes_a[k]
        new = nodes_a[k] + d * min(1.0, step_rad / max(float(np.abs(d).max()), 1e-9))
        if leg_free(nodes_a[k], new):
            nodes_a.append(new)
            parent_a.append(k)
            # connect the other tree toward it, a step at a time
            j = int(np.argmin([np.abs(n - new).max() for n in nodes_b]))
            while True:
                d = new - nodes_b[j]
                far = float(np.abs(d).max())
                nxt = nodes_b[j] + d * min(1.0, step_rad / max(far, 1e-9))
                if not leg_free(nodes_b[j], nxt):
                    break
                nodes_b.append(nxt)
                parent_b.append(j)
                j = len(nodes_b) - 1
                if far <= step_rad:
                    path = _joined(trees)
                    if swapped:
                        path.reverse()
                    return path
        trees = trees[::-1]
        swapped = not swapped
    return []


def _joined(trees) -> list[np.ndarray]:
    """The path through the two trees just connected: root of the first, its newest node,
    then back along the second to its root."""

    def back(nodes, parent):
        path, k = [], len(nodes) - 1
        while k >= 0:
            path.append(nodes[k])
            k = parent[k]
        return path

    return list(reversed(back(*trees[0]))) + back(*trees[1])[1:]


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
