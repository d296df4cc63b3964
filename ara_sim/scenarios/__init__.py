"""Headless scenarios: each builds a world, runs the robot software against it, reports.

A scenario is a function `run(options: RunOptions) -> dict` registered with a one-line
description. `ara-sim scenarios` lists them; `ara-sim run NAME` runs one.
"""

from __future__ import annotations

import contextlib
import importlib
import pkgutil
from collections.abc import Callable
from dataclasses import dataclass, replace

from ara_sim import ConfigError

FAULTS = {
    "depth-noise-x3": "depth noise three times the Xtion's",
    "missing-pixels-20": "20 % of depth pixels missing",
    "extrinsics-off": "camera extrinsics wrong by 2 deg and 1 cm",
    "weak-magnet": "the rear magnet array at 50 % force",
    "corrupt-frames": "the first depth frame and every 4th after it arrive scrambled and flagged",
}


@dataclass(frozen=True)
class RunOptions:
    seed: int = 0
    record: str | None = None
    backend: str | None = None  # None: the scenario's own default (sim for most)
    faults: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        unknown = [f for f in self.faults if f not in FAULTS]
        if unknown:
            raise ConfigError(f"unknown fault {unknown[0]!r} (choose from {', '.join(FAULTS)})")


BACKENDS = ("sim", "serial")


@dataclass(frozen=True)
class Scenario:
    """A registered scenario. `run(options)` checks the options against what the scenario
    supports (a fault it does not inject, a backend it cannot run on or a recording it does not
    write is refused in one line, never silently ignored), then runs it."""

    name: str
    summary: str
    body: Callable[[RunOptions], dict]
    faults: tuple[str, ...] = tuple(FAULTS)
    backends: tuple[str, ...] = BACKENDS  # the first is the default
    records: bool = True

    def check(self, options: RunOptions) -> RunOptions:
        """The options with the default backend filled in; ConfigError if unsupported."""
        backend = options.backend or self.backends[0]
        if backend not in BACKENDS:
            raise ConfigError(f"unknown backend {backend!r} (choose from {', '.join(BACKENDS)})")
        if backend not in self.backends:
            raise ConfigError(f"{self.name} runs on the {' or '.join(self.backends)} backend only")
        unsupported = [f for f in options.faults if f not in self.faults]
        if unsupported:
            takes = f"takes only {', '.join(self.faults)}" if self.faults else "takes no fault"
            raise ConfigError(f"{self.name} {takes}; not {unsupported[0]!r}")
        if options.record and not self.records:
            raise ConfigError(f"{self.name} does not write a recording")
        return replace(options, backend=backend)

    def run(self, options: RunOptions) -> dict:
        return self.body(self.check(options))


_REGISTRY: dict[str, Scenario] = {}


def register(
    name: str,
    summary: str,
    faults: tuple[str, ...] = tuple(FAULTS),
    backends: tuple[str, ...] = BACKENDS,
    records: bool = True,
):
    def wrap(fn: Callable[[RunOptions], dict]) -> Callable[[RunOptions], dict]:
        _REGISTRY[name] = Scenario(name, summary, fn, tuple(faults), tuple(backends), records)
        return fn

    return wrap


@contextlib.contextmanager
def session(backend, options: RunOptions, name: str):
    """Run a scenario's body with the backend active and, if asked, recording.

    Yields the `Recorder` (or None). On success the safety events go into the recording and it
    is moved into place; on any error it is dropped; the backend is always deactivated.
    """
    recorder = None
    try:
        backend.activate()
        if options.record:
            from ara_sim.record import Recorder  # rerun loads only when a run records

            recorder = Recorder(options.record, backend.twin, name, options.seed)
        yield recorder
        if recorder is not None:
            recorder.log_safety(backend.safety.events)
            recorder.close()
    except BaseException:
        if recorder is not None:
            recorder.abort()
        raise
    finally:
        backend.deactivate()
        backend.close()


# the keys issue 5 asks of every `run --json`, whatever the scenario
RESULT_KEYS = (
    "success",
    "falls",
    "safety_violations",
    "jumps_attempted",
    "jumps_succeeded",
    "refused",
    "coverage",
    "route_length_m",
    "sim_time_s",
    "wall_time_s",
)


def no_mission() -> dict:
    """The mission keys of a scenario that neither jumps nor inspects (a drive, a link test):
    no jump attempted or refused, no bars to cover (coverage None), no route."""
    return {
        "jumps_attempted": 0,
        "jumps_succeeded": 0,
        "refused": 0,
        "coverage": None,
        "route_length_m": None,
    }


def outcome_header(name: str, options: RunOptions, success: bool, safety, guard) -> dict:
    """The keys every scenario's result opens with: what ran, its verdict, and what the twin's
    safety monitor and the robot's guard saw."""
    return {
        "scenario": name,
        "seed": options.seed,
        "faults": list(options.faults),
        "success": bool(success),
        "falls": safety.falls,
        "safety_violations": safety.total_violations,
        "violations": dict(safety.violations),
        "guard_interventions": dict(guard.violations),
    }


def all_scenarios() -> dict[str, Scenario]:
    """Every registered scenario: each module of this package registers its own on import."""
    for info in pkgutil.iter_modules(__path__):
        importlib.import_module(f"{__name__}.{info.name}")
    return dict(sorted(_REGISTRY.items()))


def get(name: str) -> Scenario:
    scenarios = all_scenarios()
    if name not in scenarios:
        raise ConfigError(
            f"unknown scenario {name!r} (see 'ara-sim scenarios': {', '.join(scenarios)})"
        )
    return scenarios[name]
