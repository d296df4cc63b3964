"""Algorithm 4 behind real segmentation (perception's Algorithm 3) on twin-scene clouds."""

from __future__ import annotations

import networkx as nx
import pytest

from planners.graph import build_graph
from scenes.flat_bars import SHAPES
from tests.planners.clouds import graph_scores

segmentation = pytest.importorskip("perception.segmentation")
boundary = pytest.importorskip("perception.boundary")
seg_truth = pytest.importorskip("tests.perception.segmentation_truth")


@pytest.mark.slow
@pytest.mark.parametrize("shape", SHAPES)
def test_graph_through_segmentation(shape, record_property):
    seeds = range(50)
    matched = good = 0
    for seed in seeds:
        truth, steel, xy = seg_truth.scene_cloud(shape, seed)
        seg = segmentation.segment(xy, seed=seed)
        outline = boundary.outline_polygon(xy, cell_m=0.025, close_cells=2)
        graph = build_graph(seg, outline)
        covered, on_steel = graph_scores(truth, graph.segments(), steel)
        assert on_steel >= 0.99, (shape, seed, on_steel)
        assert nx.is_connected(graph.graph), (shape, seed)
        if seg_truth.matches_truth(seg, truth, xy)[0]:
            matched += 1
            good += covered >= 0.99
    record_property("segmentation_matched", matched)
    record_property("graph_good_when_matched", good)
    assert matched >= len(seeds) // 2  # a floor on perception, so the next line means something
    assert good == matched
