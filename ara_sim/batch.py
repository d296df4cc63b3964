"""Batches of seeded scenario trials on a local process pool or a Ray cluster.

Trial i of a batch with seed S runs the scenario with the seed drawn from
`numpy.random.SeedSequence(S, spawn_key=(i,))` (the i-th child of `SeedSequence(S).spawn`), so a
trial's seed depends on S and i only: both engines, any worker count and a resumed batch run the
same trials. A trial that raises is a failed trial with its reason, never a crashed batch.

With an output directory (`batch_store.TrialStore`) the batch keeps one JSON line per finished
trial and a summary written whole at the end. Run again with the same directory it loads the
finished trials, drops a line cut short by an interruption, and runs only the missing ones:
exactly N trials, none twice.

Ray runs `run_trial` on the cluster's workers unchanged: every node needs this project
installed at the same version (a local Ray, started when no `--address` is given, has it).
"""

from __future__ import annotations

import math
import os
import pkgutil
import socket
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, replace
from functools import partial
from multiprocessing import get_context

import numpy as np

from ara_sim import ConfigError
from ara_sim.batch_store import TrialStore

Z_95 = 1.959963984540054  # two-sided 95 % standard normal quantile
TIMING_SUFFIXES = ("wall_time_s", "wall_s", "_ms")  # keys that measure the machine, not the run
MAX_TRIALS = 1_000_000
MAX_WORKERS_PER_CORE = 4  # local engine; a Ray cluster has the cores it has
COUNTERS = ("falls", "refused", "safety_violations", "jumps_attempted", "jumps_succeeded")


@dataclass(frozen=True)
class BatchConfig:
    """One batch: `trials` runs of `scenario`, seeds from `SeedSequence(seed)`."""

    scenario: str
    trials: int
    seed: int = 0
    workers: int | None = None  # default: one per core
    engine: str = "local"  # "local" or "ray"
    address: str | None = None  # Ray cluster address; None starts a local Ray
    out: str | None = None
    backend: str | None = None  # every trial's: "sim", "serial"; None: the scenario's default
    faults: tuple[str, ...] = ()  # faults injected inside the twin in every trial

    @property
    def options(self) -> dict:
        """What every trial of the batch shares besides its seed (kept in `--out`'s meta)."""
        return {"backend": self.backend, "faults": sorted(self.faults)}  # order is no matter


def trial_seed(seed: int, index: int) -> int:
    """The scenario seed of trial `index` (0-based) of a batch seeded `seed`: in [0, 2**31)."""
    state = np.random.SeedSequence(seed, spawn_key=(index,)).generate_state(1, np.uint32)
    return int(state[0] >> 1)


def wilson_interval(successes: int, trials: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion; (0, 1) for no trials."""
    if trials <= 0:
        return 0.0, 1.0
    p = successes / trials
    z2n = z * z / trials
    centre = (p + z2n / 2) / (1 + z2n)
    half = z / (1 + z2n) * math.sqrt(p * (1 - p) / trials + z2n / (4 * trials))
    return max(0.0, centre - half), min(1.0, centre + half)


def _plain(value):
    """JSON-ready copy of a result: numpy scalars/arrays and tuples become plain values."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return str(value)


def failure_reason(result: dict) -> str | None:
    """Why a trial failed (None when it succeeded): the scenario's own reason when it gives one."""
    if result.get("success"):
        return None
    for key in ("error", "failure_reason", "reason"):
        if result.get(key):
            return str(result[key])
    reasons = result.get("failure_reasons")
    if reasons:
        return str(reasons[0] if isinstance(reasons, list) else reasons)
    if result.get("falls"):
        return "fell"
    if result.get("safety_violations"):
        return "safety violation"
    return "unspecified"


def run_trial(
    scenario: str, index: int, seed: int, backend: str | None = None, faults: tuple[str, ...] = ()
) -> dict:
    """Run one trial in this process; never raises for an error inside the scenario."""
    from ara_sim.scenarios import RunOptions, get

    try:
        options = RunOptions(seed=seed, backend=backend, faults=tuple(faults))
        result = _plain(get(scenario).run(options))
        result["success"] = bool(result.get("success"))
    except Exception as exc:  # a trial that raises is a failed trial
        result = {"success": False, "error": f"{type(exc).__name__}: {exc}"}
    result.update(index=index, seed=seed, scenario=scenario)
    result["failure_reason"] = failure_reason(result)
    return result


def comparable(trial: dict) -> dict:
    """A trial without its machine timings: what two runs of the same trial must share."""
    return {
        k: comparable(v) if isinstance(v, dict) else v
        for k, v in trial.items()
        if not k.endswith(TIMING_SUFFIXES)
    }


def summarize(config: BatchConfig, trials: list[dict], **extra) -> dict:
    """The batch's summary: success rate with its Wilson 95 % interval, counters, failures."""
    trials = sorted(trials, key=lambda t: t["index"])
    n = len(trials)
    successes = sum(1 for t in trials if t["success"])
    low, high = wilson_interval(successes, n)
    counters = {
        key: int(sum(_count(t.get(key)) for t in trials))
        for key in COUNTERS
        if key in ("falls", "refused") or any(key in t for t in trials)
    }
    return {
        "scenario": config.scenario,
        "seed": config.seed,
        **config.options,
        "trials": n,
        "successes": successes,
        "success_rate": successes / n if n else 0.0,
        "wilson_low": low,
        "wilson_high": high,
        **counters,
        "errors": sum(1 for t in trials if t.get("error")),
        "failed_seeds": [t["seed"] for t in trials if not t["success"]],
        "failure_reasons": dict(Counter(_reason(t) for t in trials if not t["success"])),
        **extra,
    }


def _reason(trial: dict) -> str:
    return trial.get("failure_reason") or failure_reason(trial) or "unspecified"


def _count(value) -> float:
    if isinstance(value, bool):
        return int(value)
    if isinstance(value, int | float):
        return value
    if isinstance(value, list | dict):
        return len(value)
    return 0


# ------------------------------------------------------------------------- engines
# libraries that start threads of their own, and the variable each reads at start: Mesa's
# llvmpipe (the software renderer behind EGL/OSMesa) makes one render thread per core, OpenBLAS
# and OpenMP one compute thread per core
THREAD_VARIABLES = ("LP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")


def thread_budget(workers: int, cores: int | None = None) -> int:
    """Threads each of `workers` trial processes may use: its share of the cores, at least one
    (two workers on two cores, each rendering on two threads, would fight for the cores)."""
    return max(1, (cores or os.cpu_count() or 1) // max(1, workers))


def _warm_worker(threads: int | None = None) -> None:
    """Pool initializer: keep the trial's libraries to `threads` threads (set before any of them
    starts its threads: the renderer starts with the trial's GL context, BLAS's pool is resized
    through threadpoolctl), and import the scenarios (a no-op when the fork server preloaded
    them).

    A worker forked from a fork server that was started with this budget in its environment
    (`_start_fork_server`) has its BLAS loaded with it already; threadpoolctl, which scans every
    loaded library (a fifth of a worker's start-up), is then skipped."""
    if threads is not None:
        inherited = all(os.environ.get(name) == str(threads) for name in THREAD_VARIABLES)
        for name in THREAD_VARIABLES:
            os.environ[name] = str(threads)
        if not inherited:
            from threadpoolctl import threadpool_limits

            threadpool_limits(threads)
    from ara_sim.scenarios import all_scenarios

    all_scenarios()


_SERVER_THREADS: list[int] = []  # the thread budget this process's fork server started with


def _start_fork_server(threads: int) -> None:
    """Start this process's fork server with the trials' thread budget in its environment, so
    the libraries it preloads start with that many threads, and so does every worker forked
    from it. A server started for another budget is stopped first (pools here run one after
    another): workers forked from a server whose BLAS started with two threads, cut to one in
    each worker, ran two at a time a quarter slower (`ara-sim bench batch`). This process's
    own environment is left as it was."""
    from multiprocessing import forkserver

    if _SERVER_THREADS and _SERVER_THREADS[0] != threads:
        stop = getattr(forkserver._forkserver, "_stop", None)  # CPython's, 3.8 on
        if stop is not None:
            stop()
            _SERVER_THREADS.clear()
    saved = {name: os.environ.get(name) for name in THREAD_VARIABLES}
    os.environ.update({name: str(threads) for name in THREAD_VARIABLES})
    try:
        forkserver.ensure_running()
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
    if not _SERVER_THREADS:
        _SERVER_THREADS.append(threads)


def _scenario_modules() -> list[str]:
    import ara_sim.scenarios as package

    return [package.__name__] + [
        f"{package.__name__}.{info.name}" for info in pkgutil.iter_modules(package.__path__)
    ]


def local_pool(
    workers: int, initializer: Callable[[], None] | None = None, threads: int | None = None
) -> ProcessPoolExecutor:
    """A pool of `workers` processes, each running one trial and then replaced, each on at most
    `threads` threads (default: its share of the cores, `thread_budget`).

    A trial must not see what an earlier trial left in its process (OMPL seeds one process-wide
    generator at the first plan; caches; MuJoCo's warning counters), or its result would depend
    on which worker ran it. On Linux the workers are forked from a fork server that has
    imported the scenarios and done what every trial repeats unchanged (`ara_sim.fork_warmup`;
    no GL context or thread yet), so a fresh process costs milliseconds.
    """
    threads = threads or thread_budget(workers)
    if sys.platform.startswith("linux"):
        ctx = get_context("forkserver")
        # the CLI too: a worker started from the `ara-sim` script runs it again to set up
        ctx.set_forkserver_preload([*_scenario_modules(), "ara_sim.cli", "ara_sim.fork_warmup"])
        _start_fork_server(threads)
    else:
        ctx = get_context("spawn")
    if initializer is None:
        initializer = partial(_warm_worker, threads)
    return ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=initializer, max_tasks_per_child=1
    )


def _died(scenario: str, index: int, seed: int) -> dict:
    trial = {
        "success": False,
        "error": "worker process died (a crash in native code?)",
        "index": index,
        "seed": seed,
        "scenario": scenario,
    }
    trial["failure_reason"] = failure_reason(trial)
    return trial


def on_pool(
    scenario: str,
    todo: list[tuple[int, int]],
    workers: int,
    make_pool: Callable[[int], ProcessPoolExecutor] = local_pool,
    first_pool: ProcessPoolExecutor | None = None,
    backend: str | None = None,
    faults: tuple[str, ...] = (),
) -> Iterator[dict]:
    """Run trials (index, seed) on pools from `make_pool(size)` (the first may be given),
    yielding each result as it finishes; every trial on `backend` with `faults` injected.

    A trial whose worker process dies breaks its pool. The unfinished trials are then rerun:
    those that may have been running (the first 2 * size + 1 in submission order) one at a
    time, so the one that dies is found and reported as a failed trial, the rest in parallel
    again. A trial is yielded once: only finished trials leave a pool."""
    phases = [(list(todo), workers)]
    while phases:
        items, size = phases.pop(0)
        order = {item: k for k, item in enumerate(items)}
        pool = first_pool or make_pool(size)
        first_pool = None
        crashed = []
        try:
            futures = {
                pool.submit(run_trial, scenario, i, s, backend, faults): (i, s) for i, s in items
            }
            pending = set(futures)
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    try:
                        result = future.result()
                    except BrokenProcessPool:
                        crashed.append(futures[future])
                        continue
                    yield result
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        crashed.sort(key=order.__getitem__)
        if crashed and size == 1:  # one at a time, in order: the first unfinished one died
            yield _died(scenario, *crashed[0])
            phases[:0] = [(crashed[1:], 1)] if crashed[1:] else []
        elif crashed:
            suspects, rest = crashed[: 2 * size + 1], crashed[2 * size + 1 :]
            phases[:0] = [(suspects, 1)] + ([(rest, workers)] if rest else [])


_CHILDREN: list[ProcessPoolExecutor] = []  # this process's own one-worker pool, if any


def run_trial_fresh(
    scenario: str, index: int, seed: int, backend: str | None = None, faults: tuple[str, ...] = ()
) -> dict:
    """`run_trial` in a fresh child process of this one, for engines that reuse their workers
    (Ray): the same isolation as the local pool, and a crash is exactly this trial's."""
    if not _CHILDREN:  # a Ray task holds one CPU: its trial keeps to one thread
        _CHILDREN.append(local_pool(1, threads=1))
    try:
        return _CHILDREN[0].submit(run_trial, scenario, index, seed, backend, faults).result()
    except BrokenProcessPool:
        _CHILDREN.pop().shutdown(wait=False)
        return _died(scenario, index, seed)


def _local(config: BatchConfig, todo: list[tuple[int, int]], workers: int) -> Iterator[dict]:
    yield from on_pool(config.scenario, todo, workers, backend=config.backend, faults=config.faults)


def check_ray_address(address: str, timeout_s: float = 5.0) -> None:
    """Fail in one line, fast, when a Ray address's host:port does not answer."""
    if address in ("auto", "local"):
        return
    hostport = address.split("://", 1)[-1].rstrip("/")
    host, sep, port = hostport.rpartition(":")
    if not sep or not port.isdigit():
        raise ConfigError(f"--address must be HOST:PORT (or ray://HOST:PORT), got {address!r}")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s).close()
    except OSError as exc:
        raise ConfigError(f"cannot reach the Ray cluster at {address}: {exc}") from exc


def _ray(config: BatchConfig, todo: list[tuple[int, int]], workers: int) -> Iterator[dict]:
    try:
        import ray
    except ImportError:
        raise ConfigError("--engine ray needs Ray: pip install 'ara-sim[distributed]'") from None
    if config.address:
        check_ray_address(config.address)
        ray.init(address=config.address, log_to_driver=False, logging_level="ERROR")
    else:
        ray.init(
            num_cpus=workers, include_dashboard=False, log_to_driver=False, logging_level="ERROR"
        )
    try:
        remote = ray.remote(num_cpus=1)(run_trial_fresh)
        pending = [
            remote.remote(config.scenario, i, s, config.backend, config.faults) for i, s in todo
        ]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                yield ray.get(ref)
    finally:
        ray.shutdown()


ENGINES: dict[str, Callable[[BatchConfig, list[tuple[int, int]], int], Iterator[dict]]] = {
    "local": _local,
    "ray": _ray,
}


def run_batch(config: BatchConfig, progress: bool = False) -> tuple[dict, list[dict]]:
    """Run (or finish) a batch; returns its summary and its trials in index order."""
    from ara_sim.scenarios import get

    get(config.scenario)  # unknown scenario: ConfigError before any work
    if not 0 < config.trials <= MAX_TRIALS:
        raise ConfigError(f"--trials must be in [1, {MAX_TRIALS}], got {config.trials}")
    if config.workers is not None and config.workers <= 0:
        raise ConfigError(f"--workers must be positive, got {config.workers}")
    cores = os.cpu_count() or 1
    if (
        config.engine == "local"
        and config.workers
        and config.workers > MAX_WORKERS_PER_CORE * cores
    ):
        raise ConfigError(
            f"--workers {config.workers} on {cores} cores: at most {MAX_WORKERS_PER_CORE * cores} "
            "local workers (each trial is a process that keeps a core busy)"
        )
    if config.seed < 0:
        raise ConfigError(f"--seed must be non-negative, got {config.seed}")
    if config.engine not in ENGINES:
        raise ConfigError(f"unknown engine {config.engine!r} (choose from {', '.join(ENGINES)})")
    from ara_sim.scenarios import RunOptions

    # an unknown or unsupported fault or backend: ConfigError before any work
    options = get(config.scenario).check(RunOptions(backend=config.backend, faults=config.faults))
    config = replace(config, backend=options.backend, faults=tuple(sorted(config.faults)))
    store = TrialStore(config.out, config) if config.out else None
    finished = {i: t for i, t in (store.finished if store else {}).items() if i < config.trials}
    todo = [(i, trial_seed(config.seed, i)) for i in range(config.trials) if i not in finished]
    resumed = len(finished)
    workers = max(1, min(config.workers or os.cpu_count() or 1, len(todo) or 1))
    start = time.perf_counter()
    if todo:
        if store:
            store.stale_summary()
        from tqdm import tqdm

        with tqdm(
            total=config.trials,
            initial=resumed,
            disable=not progress,
            file=sys.stderr,
            desc=config.scenario,
            unit="trial",
        ) as bar:
            for trial in ENGINES[config.engine](config, todo, workers):
                finished[trial["index"]] = trial
                if store:
                    store.append(trial)
                bar.update(1)
    trials = [finished[i] for i in sorted(finished)]
    summary = summarize(
        config,
        trials,
        engine=config.engine,
        workers=workers,
        resumed=resumed,
        wall_time_s=time.perf_counter() - start,
    )
    if store:
        store.write_summary(summary)
    return summary, trials
