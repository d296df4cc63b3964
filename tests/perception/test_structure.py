"""The whole-map pipeline (`perception.structure`) into Algorithm 4, on the twin's rendered maps.

Truth: the scene's free ends (its graph's "end" nodes), in the robot's base frame at spawn.
"""

import math

import numpy as np
import pytest

from ara_sim.camera import structure_cloud
from perception.cloud import PointCloud
from perception.structure import segment_structure
from planners.graph import build_graph
from scenes.catalog import build_scene


def _true_ends(spec) -> np.ndarray:
    yaw = spec.truth.spawn["yaw"]
    p0 = np.asarray(spec.truth.spawn["pos"][:2], float)
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, s], [-s, c]])
    ends = [np.asarray(n.pos, float) for n in spec.truth.nodes if n.kind == "end"]
    return (np.array(ends) - p0) @ rot.T


# K layouts whose bar reached past its border into the acute wedge of the junction: the end of
# its feature line there, inside the steel, was taken for a free end (seeds 2 and 4); seed 3 had
# none
@pytest.mark.slow
@pytest.mark.parametrize("seed", [2, 3, 4])
def test_free_ends_of_a_k_are_the_true_ends_and_nothing_inside_the_junction(seed):
    spec = build_scene("k", seed)
    seg, outline, reason, _ = segment_structure(
        PointCloud(structure_cloud(spec, seed=seed), "robot"), seed=seed
    )
    assert seg is not None, reason
    graph = build_graph(seg.clusters, outline)
    pos = graph.positions()
    # the graph's leaves: its end nodes, or a stub's centre where the stub is too short for an
    # end of its own (within d_min of the centre)
    ends = np.array([pos[n] for n in graph.graph.nodes if graph.graph.degree(n) == 1])
    truth = _true_ends(spec)
    assert len(ends) == len(truth)
    # each true end has its own leaf nearby (a leaf sits a little inside the steel's end)
    dist = np.linalg.norm(truth[:, None, :] - ends[None, :, :], axis=2)
    nearest = dist.argmin(axis=1)
    assert len(set(nearest.tolist())) == len(truth)
    assert dist.min(axis=1).max() < 0.25
