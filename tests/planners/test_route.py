"""Algorithm 5: exactness of the inspection route against brute force and networkx matching."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planners.edge_list import edge_list
from planners.errors import DisconnectedGraph, GraphError, RouteError
from planners.route import inspection_route
from tests.planners.walks import brute_force_length, check_walk

SETTINGS = settings(derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow])
COUNTER_EXAMPLE = [
    (0, 4, 5),
    (0, 6, 8),
    (0, 7, 1),
    (1, 2, 4),
    (1, 3, 2),
    (1, 4, 10),
    (1, 5, 6),
    (3, 4, 1),
    (3, 5, 9),
    (3, 6, 1),
    (3, 7, 1),
    (6, 7, 1),
]


@st.composite
def multigraphs(draw, max_nodes=8, max_members=10, max_weight=20):
    """Connected multigraphs: a random spanning tree plus random (possibly parallel) members."""
    n = draw(st.integers(2, max_nodes))
    members = [
        (i, draw(st.integers(0, i - 1)), draw(st.integers(1, max_weight))) for i in range(1, n)
    ]
    extra = draw(st.integers(0, max(0, max_members - len(members))))
    for _ in range(extra):
        a = draw(st.integers(0, n - 1))
        b = draw(st.integers(0, n - 1).filter(lambda x, a=a: x != a))
        members.append((a, b, draw(st.integers(1, max_weight))))
    s = draw(st.integers(0, n - 1))
    t = draw(st.integers(0, n - 1))
    return members, s, t


@settings(SETTINGS, max_examples=150)
@given(multigraphs())
def test_exact_equals_brute_force_on_small_graphs(case):
    members, s, t = case
    result = inspection_route(members, s, t)
    check_walk(members, result, s, t)
    assert result.exact
    assert result.length == pytest.approx(brute_force_length(members, s, t), abs=1e-9)


@settings(SETTINGS, max_examples=100)
@given(multigraphs(max_members=10), st.data())
def test_required_subset_against_brute_force(case, data):
    members, s, t = case
    required = data.draw(st.lists(st.booleans(), min_size=len(members), max_size=len(members)))
    result = inspection_route(members, s, t, required=required)
    check_walk(members, result, s, t, required)
    optimum = brute_force_length(members, s, t, required)
    if result.exact:
        assert result.length == pytest.approx(optimum, abs=1e-9)
    else:
        assert result.length >= optimum - 1e-9


@settings(SETTINGS, max_examples=60)
@given(multigraphs(max_nodes=40, max_members=90, max_weight=1000))
def test_exact_equals_metric_closure_matching_on_larger_graphs(case):
    members, s, t = case
    ours = inspection_route(members, s, t)
    peer = inspection_route(members, s, t, method="closure")
    check_walk(members, ours, s, t)
    check_walk(members, peer, s, t)
    assert ours.length == pytest.approx(peer.length, abs=1e-9)


@settings(SETTINGS, max_examples=60)
@given(multigraphs(max_nodes=30, max_members=60, max_weight=10**6))
def test_exact_on_float_weights_matches_closure(case):
    members, s, t = case
    members = [(a, b, w / 997.0) for a, b, w in members]
    ours = inspection_route(members, s, t)
    peer = inspection_route(members, s, t, method="closure")
    assert ours.length == pytest.approx(peer.length, rel=1e-6)


@settings(SETTINGS, max_examples=100)
@given(multigraphs(), st.sampled_from([1e-6, 1e3, 1e6, 2e7]), st.data())
def test_exact_on_lengths_of_any_range_equals_brute_force(case, big, data):
    """Members from micrometres to beyond PyMatching's largest weight (2^24 - 1): one member
    `big` times the unit, the rest 0.1-1 units (a length in mm among km, say)."""
    members, s, t = case
    k = data.draw(st.integers(0, len(members) - 1))
    members = [(a, b, big if j == k else w / 20.0) for j, (a, b, w) in enumerate(members)]
    result = inspection_route(members, s, t)
    check_walk(members, result, s, t)
    assert result.exact
    assert result.length == pytest.approx(brute_force_length(members, s, t), rel=1e-12)


@settings(SETTINGS, max_examples=100)
@given(multigraphs())
def test_thesis_method_is_a_valid_walk_never_shorter(case):
    members, s, t = case
    thesis = inspection_route(members, s, t, method="thesis")
    check_walk(members, thesis, s, t)
    assert thesis.length >= brute_force_length(members, s, t) - 1e-9


def test_thesis_counter_example():
    total = sum(w for *_, w in COUNTER_EXAMPLE)
    exact = inspection_route(COUNTER_EXAMPLE, 6, 5)
    greedy = inspection_route(COUNTER_EXAMPLE, 6, 5, method="thesis")
    check_walk(COUNTER_EXAMPLE, exact, 6, 5)
    check_walk(COUNTER_EXAMPLE, greedy, 6, 5)
    assert exact.length - total == pytest.approx(12.0)
    assert greedy.length - total == pytest.approx(16.0)
    assert brute_force_length(COUNTER_EXAMPLE, 6, 5) - total == pytest.approx(12.0)


def test_thesis_is_longer_on_some_random_graphs():
    rng = np.random.default_rng(7)
    longer = 0
    for _ in range(200):
        n = int(rng.integers(4, 12))
        members = [(i, int(rng.integers(0, i)), int(rng.integers(1, 20))) for i in range(1, n)]
        for _ in range(int(rng.integers(0, 2 * n))):
            a, b = rng.choice(n, 2, replace=False)
            members.append((int(a), int(b), int(rng.integers(1, 20))))
        s, t = (int(x) for x in rng.integers(0, n, 2))
        exact = inspection_route(members, s, t).length
        thesis = inspection_route(members, s, t, method="thesis").length
        assert thesis >= exact - 1e-9
        longer += thesis > exact + 1e-9
    assert longer > 0


def test_closed_tour_and_networkx_multigraph_input():
    g = nx.MultiGraph()
    g.add_edge("a", "b", length=1.0)
    g.add_edge("a", "b", length=2.0)
    g.add_edge("b", "c", length=1.5)
    result = inspection_route(g, "a", "a")
    members = [(u, v, d["length"]) for u, v, d in g.edges(data=True)]
    check_walk(members, result, "a", "a")
    assert result.length == pytest.approx(brute_force_length(members, "a", "a"))
    assert result.deadhead_length == pytest.approx(1.5)


def test_long_truss_walk_is_consistent():
    rng = np.random.default_rng(3)
    members = []
    for i in range(150):
        members.append((i, i + 1, float(rng.uniform(1, 2))))
        if i % 3 == 0:
            members.append((i, i + 2, float(rng.uniform(2, 3))))
    result = inspection_route(members, 0, 150)
    check_walk(members, result, 0, 150)
    peer = inspection_route(members, 0, 150, method="closure")
    assert result.length == pytest.approx(peer.length, rel=1e-7)


def test_disconnected_graph_names_components():
    with pytest.raises(DisconnectedGraph) as info:
        inspection_route([("a", "b", 1.0), ("c", "d", 2.0)], "a", "b")
    assert len(info.value.components) == 2
    assert "{a, b}" in str(info.value) and "{c, d}" in str(info.value)


@pytest.mark.parametrize("start, end", [("a", "z"), ("z", "a")])
def test_start_or_end_not_in_graph(start, end):
    with pytest.raises(RouteError, match="'z' is not in the graph"):
        inspection_route([("a", "b", 1.0)], start, end)


@pytest.mark.parametrize("weight", [-1.0, 0.0, float("nan"), float("inf"), "x"])
def test_bad_weights(weight):
    with pytest.raises(GraphError):
        inspection_route([("a", "b", 1.0), ("b", "c", weight)], "a", "c")


def test_self_loop_and_empty_graph():
    with pytest.raises(GraphError, match="self-loop"):
        inspection_route([("a", "b", 1.0), ("b", "b", 1.0)], "a", "b")
    with pytest.raises(GraphError, match="no members"):
        inspection_route([], "a", "b")
    with pytest.raises(RouteError, match="unknown method"):
        inspection_route([("a", "b", 1.0)], "a", "b", method="greedy")


def test_edge_list_input_with_required_pairs():
    edges = edge_list(COUNTER_EXAMPLE)
    required = [(1, 2), (0, 4), (3, 5)]
    mask = [frozenset(m[:2]) in {frozenset(r) for r in required} for m in COUNTER_EXAMPLE]
    result = inspection_route(edges, 6, 5, required=required)
    check_walk(COUNTER_EXAMPLE, result, 6, 5, mask)
    assert result.length >= brute_force_length(COUNTER_EXAMPLE, 6, 5, mask) - 1e-9
    with pytest.raises(GraphError, match="not in the graph"):
        inspection_route(edges, 6, 5, required=[(1, 99)])


def test_nothing_required_is_the_shortest_path():
    members = [("a", "b", 1.0), ("b", "c", 1.0), ("a", "c", 5.0), ("c", "d", 2.0)]
    result = inspection_route(members, "a", "d", required=[False] * 4)
    assert result.exact and result.length == pytest.approx(4.0)
    assert result.order == ("a", "b", "c", "d") and result.required_length == 0.0
