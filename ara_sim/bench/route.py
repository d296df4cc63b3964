"""`ara-sim bench route`: exact inspection route on synthetic bridge trusses against a peer.

Trusses: two parallel planar trusses (chords, verticals, diagonals) joined by top and bottom
lateral struts and diagonals, 12 members per panel, node positions jittered by a seeded
generator. Ours is `inspection_route` (PyMatching T-join + Hierholzer); the peer is the same
route with networkx minimum-weight matching on the metric closure of the odd nodes (the way
the postman_problems package solves it), run in a child process and abandoned after 60 s.
Also reports how often the thesis's case analysis (`method="thesis"`) is longer than the exact
route on random small multigraphs.
"""

from __future__ import annotations

import multiprocessing as mp
import statistics
import time

import numpy as np

from planners.edge_list import edge_list
from planners.route import inspection_route

SIZES = (1_000, 10_000)
PEER_TIMEOUT_S = 60.0


def truss(members: int, seed: int = 0) -> list[tuple[str, str, float]]:
    """A two-truss bridge span with about `members` members: (u, v, length [m]) rows."""
    rng = np.random.default_rng(seed)
    panels = max(1, members // 12)
    pos: dict[str, np.ndarray] = {}
    for i in range(panels + 1):
        for side, y in (("L", 0.0), ("R", 8.0)):
            for level, z in (("b", 0.0), ("t", 6.0)):
                pos[f"{side}{level}{i}"] = np.array([5.0 * i, y, z]) + rng.normal(0, 0.05, 3)
    rows = []

    def add(a: str, b: str) -> None:
        rows.append((a, b, float(np.linalg.norm(pos[a] - pos[b]))))

    for i in range(panels):
        for side in "LR":
            add(f"{side}b{i}", f"{side}b{i + 1}")
            add(f"{side}t{i}", f"{side}t{i + 1}")
            add(f"{side}b{i}", f"{side}t{i}")
            add(f"{side}b{i}", f"{side}t{i + 1}") if i % 2 == 0 else add(
                f"{side}t{i}", f"{side}b{i + 1}"
            )
        for level in "bt":
            add(f"L{level}{i}", f"R{level}{i}")
            add(f"L{level}{i}", f"R{level}{i + 1}")
    for side in "LR":
        add(f"{side}b{panels}", f"{side}t{panels}")
    return rows


def _timed(rows, start, end, method) -> tuple[float, float]:
    t0 = time.perf_counter()
    result = inspection_route(rows, start, end, method=method)
    return (time.perf_counter() - t0) * 1e3, result.length


def _peer_child(rows, start, end, queue) -> None:
    queue.put(_timed(rows, start, end, "closure"))


def _peer(rows, start, end, timeout_s: float) -> tuple[float, float] | None:
    ctx = mp.get_context("fork")
    queue = ctx.Queue()
    proc = ctx.Process(target=_peer_child, args=(rows, start, end, queue), daemon=True)
    proc.start()
    proc.join(timeout_s)
    if proc.is_alive():
        proc.terminate()
        proc.join()
        return None
    return queue.get() if not queue.empty() else None


def thesis_longer_fraction(graphs: int, seed: int = 0) -> dict:
    """Share of random connected multigraphs where the thesis's cases give a longer walk."""
    rng = np.random.default_rng(seed)
    longer, excess = 0, []
    for _ in range(graphs):
        n = int(rng.integers(4, 16))
        rows = [(i, int(rng.integers(0, i)), float(rng.integers(1, 20))) for i in range(1, n)]
        for _ in range(int(rng.integers(0, 2 * n))):
            a, b = rng.choice(n, 2, replace=False)
            rows.append((int(a), int(b), float(rng.integers(1, 20))))
        s, t = (int(x) for x in rng.integers(0, n, 2))
        exact = inspection_route(rows, s, t).length
        thesis = inspection_route(rows, s, t, method="thesis").length
        if thesis > exact + 1e-9:
            longer += 1
            excess.append(thesis / exact - 1)
    return {
        "graphs": graphs,
        "thesis_longer_fraction": longer / graphs,
        "thesis_excess_median_when_longer": statistics.median(excess) if excess else 0.0,
    }


def run(quick: bool) -> dict:
    reps = 3 if quick else 7
    sizes = []
    for target in SIZES:
        rows = truss(target, seed=target)
        start, end = rows[0][0], rows[-1][1]
        ours = [_timed(rows, start, end, "exact") for _ in range(reps)]
        ours_ms = statistics.median(t for t, _ in ours)
        timeout = PEER_TIMEOUT_S if not quick or target <= 1_000 else 5.0
        peer = _peer(rows, start, end, timeout)
        entry = {
            "members": len(rows),
            "nodes": edge_list(rows).num_nodes,
            "ours_ms": ours_ms,
            "peer_timeout_s": timeout,
            "ours_length": ours[0][1],
            "peer_ms": peer[0] if peer else None,
            "peer_length": peer[1] if peer else None,
            "speed_ratio": peer[0] / ours_ms if peer else None,
            "lengths_agree": bool(peer and abs(peer[1] - ours[0][1]) <= 1e-6 * peer[1])
            if peer
            else None,
        }
        sizes.append(entry)
    largest = sizes[-1]
    finished = [s for s in sizes if s["peer_ms"] is not None]
    out = {
        "members": largest["members"],
        "ours_ms": largest["ours_ms"],
        "ours_length": largest["ours_length"],
        "peer_ms": largest["peer_ms"],
        "peer_length": largest["peer_length"],
        "peer": "networkx min_weight_matching on the metric closure (postman_problems style)",
        "peer_timeout_s": largest["peer_timeout_s"],
        "speed_ratio": finished[-1]["speed_ratio"] if finished else None,
        "speed_ratio_members": finished[-1]["members"] if finished else None,
        "target_ms": 200.0,
        "goal_ms": 100.0,
        "sizes": sizes,
    }
    out.update(thesis_longer_fraction(200 if quick else 1000))
    return out
