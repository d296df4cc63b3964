"""Flat-bar layouts (scenes.flat_bars) as `SceneSpec`s: one steel box per bar, non-steel ground.

Where bars cross, their boxes overlap. Two coincident steel faces under a wheel give MuJoCo two
contacts at one point with differently oriented friction frames, and a wheel coming to rest on
them can be kicked up (seen: a 1.5 mm hop, then the arrays snapping onto the steel). So bar k's
top is raised by k x `STAGGER_M` (0.1 mm): at a junction the wheel touches only the upper face,
and the lower one stays 0.1 mm below it, out of contact. The steps this leaves (0.1-0.4 mm, well
inside any tolerance of the truth's coplanar tops) are rolled over unnoticed.
"""

from __future__ import annotations

import numpy as np

from scenes.flat_bars import FlatBarParams, layout
from scenes.world import SceneSpec, StaticPiece, yaw_quat

STAGGER_M = 1e-4


def build_flat(shape: str, seed: int, params: FlatBarParams | None = None) -> SceneSpec:
    """The flat-bar layout `shape` drawn from `seed`, ready for `scenes.world.compose`."""
    bars, truth = layout(shape, seed, params)
    t = truth.params["thickness_m"]
    pieces = []
    for k, bar in enumerate(bars):
        c = bar.centre
        h = t + k * STAGGER_M
        pieces.append(
            StaticPiece(
                f"bar{k}",
                (float(c[0]), float(c[1]), h / 2),
                quat=yaw_quat(bar.yaw),
                size=(bar.length / 2, bar.width / 2, h / 2),
            )
        )
    extent = max(4.0, float(np.max(np.abs([p.pos[:2] for p in pieces]))) + 3.0)
    return SceneSpec(pieces=pieces, truth=truth, extent_m=extent)
