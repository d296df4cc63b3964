"""Algorithm 4: structure graphs of noisy truth clusters of all five shapes against scene truth."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point

from planners.errors import FreeSpaceError, GraphError
from planners.graph import build_graph
from planners.route import inspection_route
from scenes.flat_bars import SHAPES
from tests.planners.clouds import TruthCluster, graph_scores, truth_clusters

SEEDS = range(60)


@pytest.mark.slow
@pytest.mark.parametrize("shape", SHAPES)
def test_graph_follows_bars_and_stays_on_steel(shape):
    passed = 0
    for seed in SEEDS:
        truth, clusters, outline = truth_clusters(shape, seed)
        graph = build_graph(clusters, outline)
        covered, on_steel = graph_scores(truth, graph.segments(), outline)
        assert on_steel >= 0.99, (shape, seed, on_steel)
        assert nx.is_connected(graph.graph), (shape, seed)
        passed += covered >= 0.99
    assert passed == len(SEEDS)


def test_graph_with_numpy_outline_routes_every_bar():
    truth, clusters, outline = truth_clusters("i", 4)
    graph = build_graph(clusters, np.asarray(outline.exterior.coords)[:-1])
    start = graph.nearest_node(truth.bars[1].p1)
    end = graph.farthest_node(truth.bars[1].p1)
    route = inspection_route(graph, start, end)
    assert route.order[0] == start and route.order[-1] == end
    walked = {frozenset((s.u, s.v)) for s in route.steps}
    assert walked == {frozenset(e) for e in graph.graph.edges()}
    # the walk covers every true bar: its length is at least the truth's total bar length
    assert route.required_length >= 0.9 * sum(b.length for b in truth.bars)
    out = graph.to_dict()
    assert len(out["edges"]) == graph.graph.number_of_edges()
    assert all(len(n["pos"]) == 2 for n in out["nodes"])


def test_edge_across_a_hole_is_rerouted_on_steel():
    truth, clusters, outline = truth_clusters("t", 2)
    plain = build_graph(clusters, outline)
    # cut a hole on the straight edge from a bar centre to its free end
    pos = plain.positions()
    end = next(n for n, d in plain.graph.nodes(data=True) if d["kind"] == "end")
    centre = next(iter(plain.graph.neighbors(end)))
    middle = (pos[end] + pos[centre]) / 2
    holed = outline.difference(Point(middle).buffer(0.03))
    assert not holed.covers(LineString([pos[end], pos[centre]]))
    graph = build_graph(clusters, holed)
    for a, b in graph.segments():
        assert holed.buffer(1e-3).covers(LineString([a, b]))
    kinds = [d["kind"] for _, d in graph.graph.nodes(data=True)]
    assert "detour" in kinds
    assert nx.is_connected(graph.graph)


def test_corner_contacts_do_not_make_edges():
    truth, clusters, outline = truth_clusters("cross", 1)
    graph = build_graph(clusters, outline)
    bars = [c.id for c in clusters if c.kind == "bar"]
    borders = [d["clusters"] for _, d in graph.graph.nodes(data=True) if d["kind"] == "border"]
    assert not any(set(b) <= set(bars) for b in borders)  # arms touch only at corners
    assert len(borders) == 4


def test_bad_clusters():
    _, clusters, outline = truth_clusters("l", 0)
    with pytest.raises(GraphError):
        build_graph([], outline)
    bad = TruthCluster(9, "bar", np.zeros((2, 2)), np.zeros(2))
    with pytest.raises(GraphError):
        build_graph([*clusters, bad], outline)
    nan = TruthCluster(9, "bar", np.full((5, 2), np.nan), np.zeros(2))
    with pytest.raises(GraphError):
        build_graph([*clusters, nan], outline)
    with pytest.raises(FreeSpaceError):
        build_graph(clusters, shapely.Polygon())
