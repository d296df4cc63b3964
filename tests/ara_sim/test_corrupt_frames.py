"""A depth frame the driver flags corrupt is never acted on: the jump plans on the next good
one, and the run is the run it would have been had the bad frame simply been late."""

import pytest

from ara_sim.scenarios import RunOptions, get


@pytest.mark.slow
def test_jump_never_plans_on_a_corrupt_frame():
    scenario = get("jump-perpendicular")
    faulty = scenario.run(RunOptions(seed=3, faults=("corrupt-frames",)))
    assert faulty["frames_rejected"] >= 1  # the first frame was garbage and was skipped
    assert faulty["falls"] == 0 and faulty["safety_violations"] == 0
    assert faulty["success"], faulty  # planned on the next frame: same outcome as a clean run
    clean = scenario.run(RunOptions(seed=3))
    assert clean["frames_rejected"] == 0 and clean["success"]
