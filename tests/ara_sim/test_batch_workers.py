"""Local pool workers: a fresh process per trial, and a worker that dies is one failed trial.

The test scenarios are registered in the workers by pool initializers from this module, which
imports little: each fresh worker process imports it again.
"""

import os
from functools import partial

from ara_sim.batch import local_pool, on_pool, thread_budget
from ara_sim.scenarios import register

CRASH_SEED = 12
_CALLS = []


def _crashing(options):
    if options.seed == CRASH_SEED:
        os._exit(3)  # a worker that dies, as a segfault in native code would
    return {"success": True, "falls": 0, "seed_seen": options.seed}


def _history(options):
    _CALLS.append(options.seed)
    return {"success": True, "trials_seen_by_this_process": len(_CALLS)}


def _init_test_scenarios():
    register("test-crashing", "the worker dies on one seed")(_crashing)
    register("test-history", "counts the trials its process has run")(_history)


_pool = partial(local_pool, initializer=_init_test_scenarios)


def test_every_local_trial_runs_in_a_fresh_process():
    """Process-wide state (OMPL's generator is seeded once per process) must not carry over."""
    todo = [(i, i) for i in range(5)]
    trials = list(on_pool("test-history", todo, 2, make_pool=_pool))
    assert sorted(t["index"] for t in trials) == list(range(5))
    assert [t["trials_seen_by_this_process"] for t in trials] == [1] * 5


def test_a_trial_whose_worker_dies_is_one_failed_trial():
    todo = [(i, 10 + i) for i in range(5)]
    trials = list(on_pool("test-crashing", todo, 2, make_pool=_pool))
    assert sorted(t["index"] for t in trials) == list(range(5))  # each once
    failed = [t for t in trials if not t["success"]]
    assert [(t["index"], t["seed"]) for t in failed] == [(2, CRASH_SEED)]
    assert "worker process died" in failed[0]["failure_reason"]
    assert all(t["seed_seen"] == t["seed"] for t in trials if t["success"])


def _threads_seen() -> dict:
    from threadpoolctl import threadpool_info

    return {
        "lp": os.environ.get("LP_NUM_THREADS"),
        "blas": sorted({lib["num_threads"] for lib in threadpool_info()}),
    }


def test_each_worker_keeps_to_its_share_of_the_cores():
    assert [thread_budget(w, cores=2) for w in (1, 2, 3, 8)] == [2, 1, 1, 1]
    assert thread_budget(2, cores=8) == 4
    pool = local_pool(2, threads=1)
    try:
        seen = [pool.submit(_threads_seen).result() for _ in range(2)]
    finally:
        pool.shutdown(wait=True)
    assert all(s["lp"] == "1" for s in seen)
    assert all(s["blas"] == [1] for s in seen)  # numpy's BLAS (and any OpenMP) on one thread


def test_a_pool_with_another_thread_budget_gets_a_fork_server_of_its_own():
    from multiprocessing import forkserver

    from ara_sim import batch

    seen = {}
    for threads in (2, 1):
        pool = local_pool(1, threads=threads)
        try:
            seen[threads] = pool.submit(_threads_seen).result()
        finally:
            pool.shutdown(wait=True)
        seen[threads]["server"] = forkserver._forkserver._forkserver_pid
        assert batch._SERVER_THREADS == [threads]
    assert seen[2]["server"] != seen[1]["server"]  # started again for the second budget
    assert seen[1]["blas"] == [1] and seen[1]["lp"] == "1"
    assert seen[2]["blas"] == [2] and seen[2]["lp"] == "2"
