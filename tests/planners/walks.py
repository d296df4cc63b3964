"""Independent checks of inspection walks: a validator and a brute-force optimum."""

from __future__ import annotations

import heapq

import numpy as np


def check_walk(members, result, start, end, required=None) -> None:
    """Assert `result` is a walk from start to end over members (u, v, w) covering the required."""
    required = [True] * len(members) if required is None else list(required)
    assert result.order[0] == start
    assert result.order[-1] == end
    assert len(result.order) == len(result.steps) + 1
    walked = [0] * len(members)
    for i, step in enumerate(result.steps):
        u, v, w = members[step.member][:3]
        assert {step.u, step.v} == {u, v}
        assert step.u == result.order[i] and step.v == result.order[i + 1]
        assert step.length == w
        assert step.deadhead == (walked[step.member] > 0 or not required[step.member])
        walked[step.member] += 1
    for k, req in enumerate(required):
        if req:
            assert walked[k] >= 1, f"member {k} not walked"
    total = sum(members[s.member][2] for s in result.steps)
    assert np.isclose(result.length, total)
    need = sum(m[2] for m, r in zip(members, required, strict=True) if r)
    assert np.isclose(result.required_length, need)
    assert np.isclose(result.deadhead_length, result.length - result.required_length)


def brute_force_length(members, start, end, required=None) -> float:
    """Shortest walk covering the required members: Dijkstra over (node, covered set) states."""
    required = [True] * len(members) if required is None else list(required)
    bit = {}
    for k, r in enumerate(required):
        if r:
            bit[k] = 1 << len(bit)
    full = (1 << len(bit)) - 1
    adj: dict = {}
    for k, (u, v, w) in enumerate(m[:3] for m in members):
        adj.setdefault(u, []).append((v, w, bit.get(k, 0)))
        adj.setdefault(v, []).append((u, w, bit.get(k, 0)))
    best = {(start, 0): 0.0}
    heap = [(0.0, 0, start, 0)]
    tie = 0
    while heap:
        d, _, x, mask = heapq.heappop(heap)
        if (x, mask) == (end, full):
            return d
        if d > best[(x, mask)]:
            continue
        for y, w, b in adj.get(x, []):
            state = (y, mask | b)
            if d + w < best.get(state, np.inf):
                best[state] = d + w
                tie += 1
                heapq.heappush(heap, (d + w, tie, y, mask | b))
    raise AssertionError("no covering walk")
