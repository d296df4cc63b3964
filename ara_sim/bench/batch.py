"""`ara-sim bench batch`: how a batch scales from one local worker to two, same trials, same run.

The trials are those of `ara-sim batch` (seeds from `SeedSequence(0)`) of `jump-random` when it
is registered, else `drive-wall`, run as `ara-sim batch` runs them: each trial in a fresh process
forked from the pool's server, so that start is part of every trial's time (the server's own
start, once per batch, is not: a large batch does not feel it). `batch_speedup_2w`
is one worker's wall time over two workers' for the same trials, each the best of two
interleaved runs (other load on the machine only ever slows a run down). Both runs' results
are compared (without machine timings) and must be identical. (The projection to 1,000 trials
is `ara-sim bench jump`'s, from its 200.)

Also one recorded run (`inspect-k` when registered, else `drive-wall`): the recorder's own wall
time over the run's (`record_overhead_fraction`; the recorder stores its time in the file) and
the file's size scaled to 60 s of sim time.
"""

from __future__ import annotations

import os
import tempfile
import time
from concurrent.futures import wait
from pathlib import Path

from ara_sim.batch import comparable, local_pool, on_pool, trial_seed
from ara_sim.scenarios import all_scenarios

PREFERRED = ("jump-random", "drive-wall")
RECORDED = ("inspect-k", "drive-wall")  # the recording figures come from the first registered


def _recording_figures(names) -> dict:
    """One recorded run: the recorder's own wall time (stored in the file) over the run's."""
    from rerun.chunk import RrdReader

    from ara_sim.scenarios import RunOptions

    scenario = next(n for n in RECORDED if n in names)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.rrd"
        start = time.perf_counter()
        result = names[scenario].run(RunOptions(seed=0, record=str(path)))
        wall = time.perf_counter() - start
        size = path.stat().st_size
        reader = RrdReader(path)
        elapsed = None
        for chunk in reader.stream(store=reader.recordings()[0]):
            if str(chunk.entity_path).endswith("__properties/recorder"):
                value = chunk.to_record_batch().column("elapsed_s").to_pylist()[0]
                elapsed = float(value[0] if isinstance(value, list) else value)
    return {
        "record_scenario": scenario,
        "record_overhead_fraction": elapsed / wall if elapsed is not None else None,
        "target_record_overhead_fraction": 0.20,
        "record_mb": size / 1e6,
        "record_mb_per_60s_sim": size / 1e6 * 60.0 / max(result["sim_time_s"], 1e-9),
        "target_record_mb_per_60s": 50.0,
    }


def _pause(seconds: float) -> None:
    time.sleep(seconds)


def _timed_run(workers: int, scenario: str, todo: list[tuple[int, int]]) -> dict:
    """The trials on a fresh pool of `workers`, timed from when its fork server is up: the
    server imports the scenarios once (about a second and a half, once per batch), then every
    trial still runs in a process of its own forked from it, and that start is in its time."""
    pool = local_pool(workers)
    try:
        wait([pool.submit(_pause, 0.3) for _ in range(workers)])  # the server is up and warm
        start = time.perf_counter()
        trials = sorted(on_pool(scenario, todo, workers, first_pool=pool), key=lambda t: t["index"])
        return {"wall_s": time.perf_counter() - start, "trials": trials}
    finally:
        pool.shutdown(wait=True)


def run(quick: bool) -> dict:
    load = os.getloadavg()[0]  # other work on the machine takes cores from the two workers
    names = all_scenarios()
    scenario = next(n for n in PREFERRED if n in names)
    n = 4 if quick else 24  # enough trials that two workers are not left waiting on one
    todo = [(i, trial_seed(0, i)) for i in range(n)]
    runs: dict[int, list[dict]] = {1: [], 2: []}
    for _ in range(1 if quick else 2):  # interleaved, best of each: robust to a busy machine
        for workers in (1, 2):
            runs[workers].append(_timed_run(workers, scenario, todo))
    one = min(runs[1], key=lambda r: r["wall_s"])
    two = min(runs[2], key=lambda r: r["wall_s"])
    per_trial_2w_s = two["wall_s"] / n
    return {
        "scenario": scenario,
        "trials": n,
        "cores": os.cpu_count(),
        "load_average_1min_at_start": load,
        "one_worker_s": one["wall_s"],
        "two_workers_s": two["wall_s"],
        "batch_speedup_2w": one["wall_s"] / two["wall_s"],
        "target_speedup_2w": 1.8,
        "trials_per_s_2w": 1.0 / per_trial_2w_s,
        "identical_results": all(
            [comparable(t) for t in r["trials"]] == [comparable(t) for t in one["trials"]]
            for r in runs[1] + runs[2]
        ),
        "successes": sum(t["success"] for t in two["trials"]),
        **_recording_figures(names),
    }
