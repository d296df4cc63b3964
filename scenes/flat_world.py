"""Flat-bar layouts (scenes.flat_bars) as `SceneSpec`s: one steel box per bar, non-steel ground."""

from __future__ import annotations

import numpy as np

from scenes.flat_bars import FlatBarParams, layout
from scenes.world import SceneSpec, StaticPiece, yaw_quat


def build_flat(shape: str, seed: int, params: FlatBarParams | None = None) -> SceneSpec:
    """The flat-bar layout `shape` drawn from `seed`, ready for `scenes.world.compose`."""
    bars, truth = layout(shape, seed, params)
    t = truth.params["thickness_m"]
    pieces = []
    for k, bar in enumerate(bars):
        c = bar.centre
        pieces.append(
            StaticPiece(
                f"bar{k}",
                (float(c[0]), float(c[1]), t / 2),
                quat=yaw_quat(bar.yaw),
                size=(bar.length / 2, bar.width / 2, t / 2),
            )
        )
    extent = max(4.0, float(np.max(np.abs([p.pos[:2] for p in pieces]))) + 3.0)
    return SceneSpec(pieces=pieces, truth=truth, extent_m=extent)
