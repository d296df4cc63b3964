"""Jump scenarios end to end in the physics, scored on the scene's ground truth."""

import pytest

from ara_sim.scenarios import FAULTS, RunOptions, get

JUMP_SEED = 3  # one fixed trial; the success rate over many seeds is `make bench`'s business


@pytest.mark.slow
def test_jump_perpendicular_lands_both_feet_on_the_wall():
    result = get("jump-perpendicular").run(RunOptions(seed=JUMP_SEED))
    assert result["success"], result
    assert result["feet_on_target"] == [True, True]
    assert result["falls"] == 0 and result["safety_violations"] == 0
    assert result["guard_interventions"] == {}
    assert result["jumps_attempted"] == result["jumps_succeeded"] == 1


@pytest.mark.slow
@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_faults_complete_or_stop_safely(fault):
    result = get("jump-perpendicular").run(RunOptions(seed=JUMP_SEED, faults=(fault,)))
    assert result["falls"] == 0 and result["safety_violations"] == 0, result
    assert result["success"] or result["outcome"] in ("aborted", "refused"), result
    if not result["success"]:
        # stopped safely (ground truth from the twin): back in mobile mode with both feet on
        # steel, or hanging on a touched array whose foot is on steel
        modes, on_steel = result["modes"], result["feet_on_steel"]
        mobile = modes == ["untouched", "untouched"] and all(on_steel)
        held = any(m == "touched" and s for m, s in zip(modes, on_steel, strict=True))
        assert result["reason"] and (mobile or held), result


# one trial of each of the other jump scenarios (step-up seed 3 landed its rear foot on the
# front foot's edge, tilted, before the executor kept the planned side gap)
@pytest.mark.slow
@pytest.mark.parametrize("name", ["jump-step-down", "jump-gap", "jump-step-up"])
def test_other_jumps_land_both_feet_on_the_target(name):
    result = get(name).run(RunOptions(seed=JUMP_SEED))
    assert result["success"], result
    assert result["feet_on_target"] == [True, True] and result["modes"] == ["untouched"] * 2
    assert result["falls"] == 0 and result["safety_violations"] == 0
    assert result["jumps_attempted"] == result["jumps_succeeded"] == 1
