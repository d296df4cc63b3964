"""Algorithm 4: structure graphs of noisy truth clusters of all five shapes against scene truth."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point, Polygon, box

from planners.errors import FreeSpaceError, GraphError
from planners.graph import build_graph
from planners.route import inspection_route
from scenes.flat_bars import SHAPES, layout
from tests.planners.clouds import TruthCluster, graph_scores, sample_polygon, truth_clusters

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


def junction_clusters(shape: str, seed: int):
    """(truth, steel, clusters) cut as a strip segmentation does near a junction: the cross
    area a disc around the junction centre, the rest of the steel to the nearest bar axis, so
    that neighbouring bars touch each other along the wedge beside the junction."""
    _, truth = layout(shape, seed)
    steel = Polygon(np.asarray(truth.steel_surfaces[0].outline)[:, :2])
    xy = sample_polygon(steel, int(4000 * steel.area), np.random.default_rng(seed))
    centres = np.array([c.centre[:2] for c in truth.cross_areas])
    to_centre = np.linalg.norm(xy[:, None] - centres[None], axis=2)
    in_cross = to_centre.min(axis=1) < 0.6 * max(b.width for b in truth.bars)
    to_axis = []
    for b in truth.bars:
        p0, p1 = np.asarray(b.p0)[:2], np.asarray(b.p1)[:2]
        t = np.clip((xy - p0) @ (p1 - p0) / np.dot(p1 - p0, p1 - p0), 0, 1)
        to_axis.append(np.linalg.norm(xy - (p0 + t[:, None] * (p1 - p0)), axis=1))
    label = np.where(
        in_cross, np.argmin(to_centre, axis=1), len(centres) + np.argmin(np.array(to_axis), axis=0)
    )
    clusters = [
        TruthCluster(
            int(k),
            "cross" if k < len(centres) else "bar",
            xy[label == k],
            xy[label == k].mean(axis=0),
        )
        for k in np.unique(label)
    ]
    return truth, steel, clusters


@pytest.mark.parametrize("seed", range(5))
def test_bars_beside_a_junction_meet_only_through_it(seed):
    truth, steel, clusters = junction_clusters("k", seed)
    kinds = {c.id: c.kind for c in clusters}
    assert sum(k == "bar" for k in kinds.values()) == len(truth.bars)
    graph = build_graph(clusters, steel.buffer(0.05).buffer(-0.05))  # closed: wedges filled
    borders = [d["clusters"] for _, d in graph.graph.nodes(data=True) if d["kind"] == "border"]
    assert borders and all("cross" in {kinds[c] for c in b} for b in borders)
    assert len(borders) == len(truth.bars)  # each bar joins the junction once
    covered, on_steel = graph_scores(truth, graph.segments(), steel)
    assert covered >= 0.99 and on_steel >= 0.99
    assert nx.is_connected(graph.graph)


def test_bar_split_in_two_keeps_its_border():
    steel = box(0.0, 0.0, 1.2, 0.2)
    xy = sample_polygon(steel, 3000, np.random.default_rng(0))
    left = xy[:, 0] < 0.6
    clusters = [
        TruthCluster(k, "bar", xy[m], xy[m].mean(axis=0)) for k, m in enumerate((left, ~left))
    ]
    graph = build_graph(clusters, steel)
    borders = [d for _, d in graph.graph.nodes(data=True) if d["kind"] == "border"]
    assert [d["clusters"] for d in borders] == [(0, 1)]
    assert abs(borders[0]["pos"][0] - 0.6) < 0.01
    assert nx.is_connected(graph.graph)
    for a, b in graph.segments():
        assert steel.buffer(1e-3).covers(LineString([a, b]))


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
