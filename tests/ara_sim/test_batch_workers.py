"""Local pool workers: a fresh process per trial, and a worker that dies is one failed trial.

The test scenarios are registered in the workers by pool initializers from this module, which
imports little: each fresh worker process imports it again.
"""

import os
from functools import partial

from ara_sim.batch import local_pool, on_pool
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
