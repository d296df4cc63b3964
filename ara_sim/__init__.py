"""ara-sim: the MuJoCo twin of the ARA robot (physics, magnets, camera, scenes, scenarios, CLI)."""

from ara_sim.gl import select_backend

select_backend()

# ruff: noqa: E402

from perception.errors import AraError


class ConfigError(AraError):
    """A scenario, scene or run parameter is unknown or out of range."""


class OutputError(AraError):
    """An output file cannot be written."""


__all__ = ["AraError", "ConfigError", "OutputError"]
