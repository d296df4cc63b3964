"""What the batch's fork server prepares once (`ara_sim.fork_warmup`) leaks nothing between
trials: a trial in a fresh worker (which starts with the robot's XML written) and the same
trial run in one process after another trial give the same result."""

import pytest

from ara_sim.batch import comparable, local_pool, run_trial, trial_seed


def _prepared() -> tuple[int, int]:
    from controllers import kinematics
    from scenes import world

    return len(world._ROBOT_XML), len(kinematics._COMPILED)


@pytest.mark.slow
def test_a_trial_alone_and_after_another_gives_the_same_result():
    seed, other = trial_seed(0, 0), trial_seed(0, 3)  # two quick (refused) jump-random trials
    pool = local_pool(1)
    try:
        assert pool.submit(_prepared).result() == (1, 1)  # each worker starts with them
        alone = pool.submit(run_trial, "jump-random", 0, seed).result()
    finally:
        pool.shutdown(wait=True)
    run_trial("jump-random", 3, other)
    after = run_trial("jump-random", 0, seed)  # this process: its own caches, made here
    assert alone["outcome"] == "refused" and not alone.get("error")
    assert comparable(alone) == comparable(after)
