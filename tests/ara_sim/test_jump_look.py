"""`jump-random` with the look before the jump: small steep plates cut off by the image's top
edge are seen to end from closer and refused before any magnet changes.

Truth: the scene's own feasibility label (`scenes.random_jump`, from geometry alone).
"""

import pytest

from ara_sim.scenarios import RunOptions, get
from scenes import random_jump as rj


@pytest.mark.slow
@pytest.mark.parametrize("seed", [44229690, 514355500])
def test_a_small_steep_plate_cut_off_by_the_image_is_looked_at_and_refused(seed):
    # plates of 0.24 and 0.40 m at 72 deg whose top edge lay at the image's top edge: planned on
    # as if they went on out of view, both were attempted (and aborted); from 0.17 m closer
    # the camera sees free space above them where the plan's landings were
    draw = rj.draw_jump(seed)
    assert rj.label(draw).reason == "target too small for the robot"
    result = get("jump-random").run(RunOptions(seed=seed))
    assert result["look_m"] > 0.1 and result["look_verdict"] == "seen to end", result
    assert result["outcome"] == "refused" and not result["magnets_changed"], result
    assert result["success"] and result["falls"] == 0 and result["safety_violations"] == 0
