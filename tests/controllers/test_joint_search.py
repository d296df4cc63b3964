"""RRT-connect: a path around a wall in a joint box, checked densely and independently."""

import numpy as np

from controllers.joint_search import rrt_connect, shortcut

LO, HI = np.array([-1.0, -1.0]), np.array([1.0, 1.0])


def _inside_wall(p: np.ndarray) -> bool:
    # a wall across the box at x = 0 with a gap near its top (y > 0.6)
    return abs(p[0]) < 0.1 and p[1] < 0.6


def _leg_free(a: np.ndarray, b: np.ndarray) -> bool:
    n = max(1, int(np.ceil(np.abs(b - a).max() / 0.01)))
    return not any(_inside_wall(a + s * (b - a)) for s in np.linspace(0, 1, n + 1))


def test_a_path_through_the_gap_is_found_and_every_leg_is_clear():
    q0, q1 = np.array([-0.8, -0.8]), np.array([0.8, -0.8])
    path = rrt_connect(q0, q1, _leg_free, LO, HI, np.random.default_rng(0), 2000, 0.2)
    assert path and np.array_equal(path[0], q0) and np.array_equal(path[-1], q1)
    # an independent, denser check of every leg (1 mm), and the box bounds
    for a, b in zip(path[:-1], path[1:], strict=True):
        for s in np.linspace(0, 1, 1001):
            p = a + s * (b - a)
            assert not _inside_wall(p)
            assert np.all(p >= LO - 1e-12) and np.all(p <= HI + 1e-12)
    # the wall forces the path over y = 0.6 somewhere near x = 0
    assert max(p[1] for p in path) > 0.5
    short = shortcut(path, _leg_free, np.random.default_rng(1))
    assert len(short) <= len(path) and all(
        _leg_free(a, b) for a, b in zip(short[:-1], short[1:], strict=True)
    )


def test_no_path_through_a_closed_wall():
    def closed(a, b):
        n = max(1, int(np.ceil(np.abs(b - a).max() / 0.01)))
        return not any(abs((a + s * (b - a))[0]) < 0.1 for s in np.linspace(0, 1, n + 1))

    q0, q1 = np.array([-0.8, 0.0]), np.array([0.8, 0.0])
    assert rrt_connect(q0, q1, closed, LO, HI, np.random.default_rng(0), 300, 0.2) == []


def test_same_generator_same_path():
    q0, q1 = np.array([-0.8, -0.8]), np.array([0.8, -0.8])
    a = rrt_connect(q0, q1, _leg_free, LO, HI, np.random.default_rng(3), 2000, 0.2)
    b = rrt_connect(q0, q1, _leg_free, LO, HI, np.random.default_rng(3), 2000, 0.2)
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


def test_tree_nearest_is_the_first_of_the_closest_by_brute_force():
    from controllers.joint_search import _Tree

    rng = np.random.default_rng(4)
    points = rng.uniform(-1.0, 1.0, (300, 6))
    points[150:160] = points[10]  # exact ties: the first one wins, as a Python min would pick
    tree = _Tree(points[0])
    for k, p in enumerate(points[1:], start=1):
        tree.add(p, k - 1)  # past the first stack of 64: the stack grows
    assert len(tree.nodes) == 300 and tree.parent[:3] == [-1, 0, 1]
    for q in [*rng.uniform(-1.0, 1.0, (200, 6)), points[10], points[155] + 1e-12]:
        dists = [float(np.abs(n - q).max()) for n in tree.nodes]
        assert tree.nearest(q) == dists.index(min(dists))
