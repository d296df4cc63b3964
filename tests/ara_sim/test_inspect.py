"""Inspection scenarios in the physics loop, judged on the scene's ground truth.

Truth: the bars' true centre lines (coverage), the twin's safety monitor (falls, wheels off the
steel), the robot software's own guard (interventions), MuJoCo's warnings.
"""

import math

import numpy as np
import pytest
import shapely

from ara_sim.scenarios import RunOptions, all_scenarios
from ara_sim.scenarios.inspect import CoverageTracker
from ara_sim.sim_backend import SimBackend, SimConfig
from scenes.catalog import build_scene

# (shape, seed) runs that must inspect their whole layout; see the closing note for the sweep.
# inspect-i seed 2 fell off a flange before the magnets levelled on the step's own contacts;
# inspect-k seed 2 had a spurious end inside its junction and no plan; inspect-k seed 7 pivots
# short of a node where a diagonal ends square; inspect-l seed 0 drives into both ends rear-first
INSPECT = [("k", 3), ("cross", 0), ("t", 0), ("i", 2), ("k", 2), ("k", 7), ("l", 0)]


def test_every_flat_shape_has_an_inspection_scenario():
    names = set(all_scenarios())
    assert {f"inspect-{s}" for s in ("cross", "k", "l", "i", "t")} <= names


@pytest.mark.slow
@pytest.mark.parametrize(("shape", "seed"), INSPECT)
def test_inspection_covers_the_bars_without_leaving_the_steel(shape, seed):
    out = all_scenarios()[f"inspect-{shape}"].run(RunOptions(seed=seed))
    assert out["outcome"] == "completed", out["reason"]
    assert out["coverage"] >= 0.99
    assert out["falls"] == 0
    assert out["safety_violations"] == 0, out["violations"]  # wheel_off_steel among them
    assert out["guard_interventions"] == {}
    assert out["mujoco_warnings"] == 0
    assert out["success"] is True
    assert out["pivots_done"] == out["pivots_planned"]
    assert out["switching_checks"] > 0


def test_coverage_of_a_robot_standing_still_is_what_lies_under_it():
    """Independent truth: the true centre lines clipped by the robot's body rectangle."""
    spec = build_scene("cross", 0)
    backend = SimBackend(spec, SimConfig(seed=0))
    backend.configure()
    backend.activate()
    tracker = CoverageTracker(backend, spec)
    tracker.update(backend.read())
    f, _ = backend.twin.foot_pose(0)
    r, _ = backend.twin.foot_pose(1)
    axis = (f[:2] - r[:2]) / np.linalg.norm(f[:2] - r[:2])
    side = np.array([-axis[1], axis[0]])
    a, b = r[:2] - 0.105 * axis, f[:2] + 0.105 * axis
    body = shapely.Polygon([a - 0.095 * side, b - 0.095 * side, b + 0.095 * side, a + 0.095 * side])
    lines = [shapely.LineString([bar.p0, bar.p1]) for bar in spec.truth.bars]
    total = sum(line.length for line in lines)
    under = sum(line.intersection(body).length for line in lines)
    assert math.isclose(tracker.fraction(tracker.driven), under / total, abs_tol=0.01)
    assert not tracker.seen.any()  # no frame yet
