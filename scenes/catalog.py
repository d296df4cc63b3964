"""Every scene `ara-sim scene` can build, by name: flat-bar shapes, fixtures, girder, bridge,
the random jump world."""

from __future__ import annotations

from ara_sim import ConfigError
from scenes.bridge import build_bridge
from scenes.fixtures import FIXTURES, build_fixture
from scenes.flat_bars import SHAPES, FlatBarParams
from scenes.flat_world import build_flat
from scenes.girders import build_girder
from scenes.random_jump import build_random_jump
from scenes.world import SceneSpec

SCENES = (*SHAPES, *FIXTURES, "girder", "bridge", "random-jump")


def build_scene(name: str, seed: int = 0, flat: FlatBarParams | None = None) -> SceneSpec:
    """Build scene `name` from `seed`; `flat` overrides the flat-bar ranges (flat shapes only)."""
    name = name.lower()
    if name not in SCENES:
        raise ConfigError(f"unknown scene {name!r} (choose from {', '.join(SCENES)})")
    if not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"seed must be a non-negative integer, got {seed!r}")
    if flat is not None and name not in SHAPES:
        raise ConfigError(f"bar width/length/thickness options apply only to {', '.join(SHAPES)}")
    if name in SHAPES:
        return build_flat(name, seed, flat)
    if name in FIXTURES:
        return build_fixture(name, seed)
    if name == "girder":
        return build_girder(seed)
    if name == "random-jump":
        return build_random_jump(seed)
    return build_bridge(seed)
