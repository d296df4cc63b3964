"""Backend factory: the same scenario runs in-process (`sim`) or through the serial twin.

`make_backend(kind, spec, config)` returns a configured-but-not-activated backend that also
exposes the twin's ground truth for scoring (`.twin`, `.safety`, `.warnings()`): the robot
software never touches those, the scenario does.
"""

from __future__ import annotations

import importlib

from ara_sim import ConfigError
from ara_sim.sim_backend import SimBackend, SimConfig
from scenes.world import SceneSpec

BACKENDS = ("sim", "serial")


def make_backend(kind: str | None, spec: SceneSpec, config: SimConfig | None = None):
    kind = kind or "sim"
    if kind == "sim":
        backend = SimBackend(spec, config)
    elif kind == "serial":
        try:
            module = importlib.import_module("ara_sim.serial_backend")
        except ModuleNotFoundError as exc:
            if exc.name != "ara_sim.serial_backend":
                raise
            raise ConfigError("the serial backend is not built yet (use --backend sim)") from exc
        backend = module.SerialTwinBackend(spec, config)
    else:
        raise ConfigError(f"unknown backend {kind!r} (choose from {', '.join(BACKENDS)})")
    backend.configure()
    return backend
