"""Headless scenarios: each builds a world, runs the robot software against it, reports.

A scenario is a function `run(options: RunOptions) -> dict` registered with a one-line
description. `ara-sim scenarios` lists them; `ara-sim run NAME` runs one.
"""

from __future__ import annotations

import contextlib
import importlib
import pkgutil
from collections.abc import Callable
from dataclasses import dataclass

from ara_sim import ConfigError

FAULTS = {
    "depth-noise-x3": "depth noise three times the Xtion's",
    "missing-pixels-20": "20 % of depth pixels missing",
    "extrinsics-off": "camera extrinsics wrong by 2 deg and 1 cm",
    "weak-magnet": "the rear magnet array at 50 % force",
}


@dataclass(frozen=True)
class RunOptions:
    seed: int = 0
    record: str | None = None
    backend: str = "sim"
    faults: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        unknown = [f for f in self.faults if f not in FAULTS]
        if unknown:
            raise ConfigError(f"unknown fault {unknown[0]!r} (choose from {', '.join(FAULTS)})")


@dataclass(frozen=True)
class Scenario:
    name: str
    summary: str
    run: Callable[[RunOptions], dict]


_REGISTRY: dict[str, Scenario] = {}


def register(name: str, summary: str):
    def wrap(fn: Callable[[RunOptions], dict]) -> Callable[[RunOptions], dict]:
        _REGISTRY[name] = Scenario(name, summary, fn)
        return fn

    return wrap


@contextlib.contextmanager
def session(backend, options: RunOptions, name: str):
    """Run a scenario's body with the backend active and, if asked, recording.

    Yields the `Recorder` (or None). On success the safety events go into the recording and it
    is moved into place; on any error it is dropped; the backend is always deactivated.
    """
    backend.activate()
    recorder = None
    if options.record:
        from ara_sim.record import Recorder  # rerun loads only when a run records

        recorder = Recorder(options.record, backend.twin, name, options.seed)
    try:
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
