"""Algorithm 3 on flat-bar scenes with sensor noise, scored against the scenes' ground truth."""

from __future__ import annotations

import numpy as np
import pytest

from perception.errors import InputError
from perception.segmentation import border_lengths, neighbour_counts, ratio_r, segment
from tests.perception.segmentation_truth import matches_truth, scene_cloud

SEEDS = range(50)


def success_rate(shape: str, mode: str, seeds=SEEDS) -> tuple[float, list]:
    fails = []
    for seed in seeds:
        truth, _, xy = scene_cloud(shape, seed)
        ok, why = matches_truth(segment(xy, mode=mode, seed=seed), truth, xy)
        if not ok:
            fails.append((seed, why))
    return 1 - len(fails) / len(seeds), fails


@pytest.mark.slow
@pytest.mark.parametrize("shape", ["cross", "k", "l", "i", "t"])
def test_improved_mode_matches_truth(shape):
    rate, fails = success_rate(shape, "improved")
    assert rate >= 0.95, f"{shape}: {rate:.0%}, failures {fails[:5]}"


@pytest.mark.slow
def test_faithful_mode_fails_on_the_i_shape_as_the_thesis_says():
    rate, _ = success_rate("i", "faithful", range(4))
    assert rate <= 0.25
    improved, _ = success_rate("i", "improved", range(4))
    assert improved > rate


def test_same_seed_same_segmentation():
    _, _, xy = scene_cloud("l", 7)
    for mode in ("improved", "faithful"):
        a, b = segment(xy, mode=mode, seed=3), segment(xy, mode=mode, seed=3)
        np.testing.assert_array_equal(a.labels, b.labels)
        assert [c.kind for c in a.clusters] == [c.kind for c in b.clusters]


def test_clusters_partition_the_points():
    _, _, xy = scene_cloud("t", 2)
    seg = segment(xy)
    assert sum(len(c.points_xy) for c in seg.clusters) == len(xy)
    for c in seg.clusters:
        assert c.kind in ("bar", "cross")
        mine = xy[np.asarray(seg.labels) == c.id]  # the cluster holds exactly its labels' points
        assert len(mine) == len(c.points_xy)
        np.testing.assert_array_equal(np.unique(mine, axis=0), np.unique(c.points_xy, axis=0))
    assert {c.id for c in seg.clusters} == set(np.unique(seg.labels))


def test_border_length_of_two_halves():
    g = np.mgrid[0:40, 0:20].reshape(2, -1).T * 0.01 + 0.005  # 0.4 x 0.2 m, 1 cm grid
    labels = (g[:, 0] > 0.2).astype(int)
    borders = border_lengths(g, labels, 0.01)
    assert borders == {(0, 1): pytest.approx(0.2)}
    counts, pairs = neighbour_counts(borders, 2, l_b=0.15)
    assert counts.tolist() == [1, 1] and pairs[0][:2] == (0, 1)
    counts, _ = neighbour_counts(borders, 2, l_b=0.25)
    assert counts.tolist() == [0, 0]


def test_ratio_of_eq_4_1():
    # a cross segmented into its 5 true clusters: n_m = 4, n_s = 1, n_c = 5
    assert ratio_r(np.array([4, 1, 1, 1, 1])) == pytest.approx(4 / 5 + 4 / 5)
    # an I as three bars: n_m = 2, n_s = 1, n_c = 3 beats its true 7 clusters (3, 3, 1 x 5)
    assert ratio_r(np.array([2, 1, 1])) > ratio_r(np.array([3, 3, 1, 1, 1, 1, 1]))


@pytest.mark.parametrize(
    "bad",
    [
        np.zeros((2, 2)),
        np.zeros((10, 3)),
        np.full((20, 2), np.nan),
        np.c_[np.arange(20.0), np.arange(20.0)],
        "xy",
        np.zeros(6),
    ],
)
def test_bad_inputs(bad):
    with pytest.raises(InputError):
        segment(bad)


def test_bad_options():
    _, _, xy = scene_cloud("l", 1)
    with pytest.raises(InputError):
        segment(xy, mode="magic")
    with pytest.raises(InputError):
        segment(xy, n_range=(5, 2))
