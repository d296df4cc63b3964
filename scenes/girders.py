"""Girders: a rolled I-beam (web and two flanges) lying along x, drawn from a seed.

Each plate is its own box: MuJoCo collides a mesh as its convex hull, so an I-profile mesh
would collide like a solid block; three boxes give the exact profile. The truth lists every
steel face the robot can stand on (top of the top flange, both web faces, the two upper faces
of the bottom flange) and the top flange as one member of the structure graph.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ara_sim import ConfigError
from scenes.flat_bars import Range, _draw
from scenes.truth import Bar, GraphEdge, GraphNode, SceneTruth, SteelSurface
from scenes.world import SceneSpec, StaticPiece


@dataclass(frozen=True)
class GirderParams:
    length_m: Range = (2.0, 4.0)
    depth_m: Range = (0.3, 0.5)  # overall height
    flange_width_m: Range = (0.25, 0.35)
    flange_thickness_m: Range = (0.012, 0.02)
    web_thickness_m: Range = (0.008, 0.012)

    def validate(self) -> None:
        for name, lo, hi in (
            ("length_m", 1.0, 10.0),
            ("depth_m", 0.15, 1.5),
            ("flange_width_m", 0.2, 0.8),
            ("flange_thickness_m", 0.006, 0.05),
            ("web_thickness_m", 0.005, 0.03),
        ):
            value = getattr(self, name)
            lo_v, hi_v = (value, value) if np.isscalar(value) else value
            if not (lo <= lo_v <= hi_v <= hi):
                raise ConfigError(f"{name}={value!r} out of range [{lo}, {hi}]")


def _rect(x0: float, x1: float, y0: float, y1: float, z: float) -> list[list[float]]:
    return [[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]]


def build_girder(seed: int, params: GirderParams | None = None) -> SceneSpec:
    if seed < 0:
        raise ConfigError(f"seed must be non-negative, got {seed}")
    params = params or GirderParams()
    params.validate()
    rng = np.random.default_rng([seed, 0x61D])
    length = _draw(rng, params.length_m)
    depth = _draw(rng, params.depth_m)
    bf = _draw(rng, params.flange_width_m)
    tf = _draw(rng, params.flange_thickness_m)
    tw = _draw(rng, params.web_thickness_m)
    hl = length / 2
    top = depth
    web_h = depth - 2 * tf
    pieces = [
        StaticPiece("bottom_flange", (0.0, 0.0, tf / 2), size=(hl, bf / 2, tf / 2)),
        StaticPiece("web", (0.0, 0.0, tf + web_h / 2), size=(hl, tw / 2, web_h / 2)),
        StaticPiece("top_flange", (0.0, 0.0, depth - tf / 2), size=(hl, bf / 2, tf / 2)),
    ]
    surfaces = [
        SteelSurface("top_flange_top", (0.0, 0.0, 1.0), top, _rect(-hl, hl, -bf / 2, bf / 2, top)),
        SteelSurface(
            "web_left",
            (0.0, 1.0, 0.0),
            tw / 2,
            [
                [-hl, tw / 2, tf],
                [hl, tw / 2, tf],
                [hl, tw / 2, depth - tf],
                [-hl, tw / 2, depth - tf],
            ],
        ),
        SteelSurface(
            "web_right",
            (0.0, -1.0, 0.0),
            tw / 2,
            [
                [-hl, -tw / 2, tf],
                [-hl, -tw / 2, depth - tf],
                [hl, -tw / 2, depth - tf],
                [hl, -tw / 2, tf],
            ],
        ),
        SteelSurface("bottom_flange_left", (0.0, 0.0, 1.0), tf, _rect(-hl, hl, tw / 2, bf / 2, tf)),
        SteelSurface(
            "bottom_flange_right", (0.0, 0.0, 1.0), tf, _rect(-hl, hl, -bf / 2, -tw / 2, tf)
        ),
    ]
    bar = Bar(
        "b0",
        (-hl, 0.0),
        (hl, 0.0),
        bf,
        top,
        [[-hl, -bf / 2], [hl, -bf / 2], [hl, bf / 2], [-hl, bf / 2]],
    )
    truth = SceneTruth(
        shape="girder",
        seed=int(seed),
        params={
            "length_m": length,
            "depth_m": depth,
            "flange_width_m": bf,
            "flange_thickness_m": tf,
            "web_thickness_m": tw,
        },
        steel_surfaces=surfaces,
        bars=[bar],
        nodes=[GraphNode("n0", (-hl, 0.0), "end"), GraphNode("n1", (hl, 0.0), "end")],
        edges=[GraphEdge("n0", "n1", length, "b0")],
        spawn={"pos": [-hl + 0.65, 0.0, top], "yaw": 0.0},
    )
    return SceneSpec(pieces=pieces, truth=truth, extent_m=max(4.0, hl + 2.0))
