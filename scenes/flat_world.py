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


def _buried_ends(bar, others) -> tuple[float, float]:
    """How far to shorten `bar`'s box at its start and end [m]: an end on the centre line of a
    bar square to it (an I's web at its flanges) stops at that bar's near face, which leaves
    the union of the steel exactly as it was and no end face buried inside the other box. (A
    touched array pressed over such a buried face was pushed down through the flange: inspect-i
    seed 4.) Ends meeting a bar at another angle are left whole: cutting them would notch the
    steel."""
    d = bar.direction
    cuts = [0.0, 0.0]
    for k, (end, ext) in enumerate(((bar.p0, bar.ext0), (bar.p1, bar.ext1))):
        for other in others:
            e = other.direction
            off = end - other.p0
            along = float(off @ e)
            across = float(off[0] * e[1] - off[1] * e[0])
            square = abs(float(d @ e)) < 1e-9
            inside = (
                -other.ext0 - 1e-9
                <= along
                <= float(np.linalg.norm(other.p1 - other.p0)) + other.ext1 + 1e-9
            )
            if square and abs(across) < 1e-9 and inside and ext == 0.0:
                cuts[k] = other.width / 2
    return cuts[0], cuts[1]


def build_flat(shape: str, seed: int, params: FlatBarParams | None = None) -> SceneSpec:
    """The flat-bar layout `shape` drawn from `seed`, ready for `scenes.world.compose`."""
    bars, truth = layout(shape, seed, params)
    t = truth.params["thickness_m"]
    pieces = []
    for k, bar in enumerate(bars):
        cut0, cut1 = _buried_ends(bar, [b for b in bars if b is not bar])
        d = bar.direction
        c = bar.centre + d * (cut0 - cut1) / 2
        h = t + k * STAGGER_M
        pieces.append(
            StaticPiece(
                f"bar{k}",
                (float(c[0]), float(c[1]), h / 2),
                quat=yaw_quat(bar.yaw),
                size=((bar.length - cut0 - cut1) / 2, bar.width / 2, h / 2),
            )
        )
    extent = max(4.0, float(np.max(np.abs([p.pos[:2] for p in pieces]))) + 3.0)
    return SceneSpec(pieces=pieces, truth=truth, extent_m=extent)
