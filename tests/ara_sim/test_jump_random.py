"""`jump-random`: the draw's ranges, its geometric feasibility label, and the success rate."""

from dataclasses import asdict

import numpy as np
import pytest

from ara_sim.batch import BatchConfig, run_batch
from ara_sim.scenarios import RunOptions, get
from scenes import random_jump as rj

DRAWS = range(300)


def _draw(**changes) -> rj.JumpDraw:
    base = rj.draw_jump(0)
    return rj.JumpDraw(**{**asdict(base), "length_m": 1.0, "width_m": 0.7, **changes})


def test_draws_cover_the_issue_ranges_and_both_labels():
    draws = [rj.draw_jump(s) for s in DRAWS]
    labels = [rj.label(d) for d in draws]
    angles = np.array([d.angle_deg for d in draws])
    heights = np.array([d.height_m for d in draws])
    assert angles.min() >= 0 and angles.max() <= 90 and np.ptp(angles) > 80
    assert heights.min() >= -0.15 and heights.max() <= 0.15 and np.ptp(heights) > 0.27
    assert all(0.4 <= d.friction <= 0.8 for d in draws)
    assert all(0.8 <= m <= 1.2 for d in draws for m in d.magnet_scale)
    reasons = {lab.reason for lab in labels}
    assert {"within reach", "target beyond the arm's reach", "target too small for the robot"} <= (
        reasons
    )
    assert rj.REASON_BAND not in reasons
    # every infeasible-by-reach draw is the guard beyond the span by the honest envelope, every
    # feasible one the guard inside it by the pinned one and the honest one (never the farther
    # of the two on these draws)
    for lab in labels:
        if lab.feasible:
            assert lab.reach_m <= lab.pinned_reach_m <= rj.SPAN_M - rj.GUARD_IN_M
        elif lab.reason.startswith("target beyond"):
            assert lab.reach_m >= rj.SPAN_M + rj.GUARD_OUT_M


def test_same_seed_same_draw():
    assert rj.draw_jump(7) == rj.draw_jump(7)
    assert rj.draw_jump(7) != rj.draw_jump(8)


def test_far_and_small_targets_are_infeasible():
    assert not rj.label(_draw(angle_deg=10.0, gap_m=0.7, height_m=0.0)).feasible
    small = rj.label(_draw(angle_deg=10.0, gap_m=0.1, height_m=0.0, length_m=0.3))
    assert not small.feasible and small.reason == "target too small for the robot"
    assert rj.label(_draw(angle_deg=0.0, gap_m=0.1, height_m=0.0)).feasible


def test_bad_seed_is_a_config_error():
    from ara_sim import ConfigError

    with pytest.raises(ConfigError):
        rj.build_random_jump(-1)


def _seed_with(feasible: bool, reason_prefix: str) -> int:
    return next(
        s
        for s in DRAWS
        if rj.label(rj.draw_jump(s)).feasible is feasible
        and rj.label(rj.draw_jump(s)).reason.startswith(reason_prefix)
    )


@pytest.mark.slow
@pytest.mark.parametrize("prefix", ["target beyond", "target too small"])
def test_an_infeasible_target_is_refused_before_any_magnet_changes(prefix):
    result = get("jump-random").run(RunOptions(seed=_seed_with(False, prefix)))
    assert not result["feasible"]
    assert result["outcome"] == "refused" and not result["magnets_changed"], result
    assert result["success"] and result["jumps_attempted"] == 0
    for key in ("falls", "safety_violations", "refused", "sim_time_s", "wall_time_s", "reason"):
        assert key in result
    assert result["coverage"] is None and result["route_length_m"] is None


@pytest.mark.slow
@pytest.mark.parametrize("seed", [636361677, 1248507321])
def test_a_small_plate_cut_by_the_image_edge_is_looked_at_closer_and_refused(seed):
    # plates of about 0.23-0.36 m whose far edge lies at the image's top edge: planned on as if
    # they continued out of view, both were attempted; from closer, all of each is in view
    draw = rj.draw_jump(seed)
    assert rj.label(draw).reason == "target too small for the robot"
    assert max(draw.length_m, draw.width_m) < 0.4
    result = get("jump-random").run(RunOptions(seed=seed))
    assert result["looked_closer_m"] > 0.0
    assert result["outcome"] == "refused" and not result["magnets_changed"], result
    assert result["success"] and result["falls"] == 0


REGRESSION_TRIALS = 20


def _regression() -> dict:
    summary, _ = run_batch(BatchConfig("jump-random", REGRESSION_TRIALS, seed=0, workers=2))
    return summary


@pytest.mark.slow
def test_twenty_random_jumps_no_fall():
    summary = _regression()
    assert summary["trials"] == REGRESSION_TRIALS
    assert summary["falls"] == 0, summary
    assert summary["successes"] >= 19, summary
