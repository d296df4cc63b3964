"""What the batch's fork server prepares once (`ara_sim.fork_warmup`) leaks nothing between
trials: a trial in a fresh worker (which takes the prepared robot tree) and the same trial run
in one process after another trial give the same result."""

import pytest

from ara_sim.batch import comparable, local_pool, run_trial, trial_seed


def _prepared_trees() -> int:
    from scenes import world

    return len(world._PARSED_AHEAD)


@pytest.mark.slow
def test_a_trial_alone_and_after_another_gives_the_same_result():
    seed, other = trial_seed(0, 0), trial_seed(0, 3)  # two quick (refused) jump-random trials
    pool = local_pool(1)
    try:
        assert pool.submit(_prepared_trees).result() == 1  # each worker starts with one
        alone = pool.submit(run_trial, "jump-random", 0, seed).result()
    finally:
        pool.shutdown(wait=True)
    run_trial("jump-random", 3, other)
    after = run_trial("jump-random", 0, seed)  # this process: cached keyframe, its own parse
    assert alone["outcome"] == "refused" and not alone.get("error")
    assert comparable(alone) == comparable(after)
