"""Test fixtures for the twin: a vertical steel wall, a steel ceiling, and the jump fixtures.

Jump fixtures follow thesis 5.2.2 and Fig. 5.3: a floor slab with a perpendicular wall slab, a
slab 7 cm lower and one 7 cm higher than the start slab, and a gap between two flanges. Each
returns a `SceneSpec` whose truth lists every steel face (plane + outline) and, in `extras`,
the jump target face.
"""

from __future__ import annotations

import numpy as np

from ara_sim import ConfigError
from scenes.truth import SceneTruth, SteelSurface
from scenes.world import SceneSpec, StaticPiece, frame_quat

FIXTURES = ("wall", "ceiling", "perpendicular", "step-down", "step-up", "gap")


def _slab(
    pieces: list[StaticPiece],
    surfaces: list[SteelSurface],
    name: str,
    centre: tuple[float, float],
    half: tuple[float, float],
    top_z: float,
    thick: float,
    web: bool = False,
) -> None:
    """A horizontal steel plate with its top at `top_z`, on a non-steel plinth or a steel web."""
    cx, cy = centre
    hx, hy = half
    pieces.append(StaticPiece(name, (cx, cy, top_z - thick / 2), size=(hx, hy, thick / 2)))
    below = top_z - thick
    if below > 1e-3:
        if web:
            pieces.append(
                StaticPiece(f"{name}_web", (cx, cy, below / 2), size=(hx, 0.006, below / 2))
            )
        else:
            pieces.append(
                StaticPiece(
                    f"{name}_plinth", (cx, cy, below / 2), size=(hx, hy, below / 2), steel=False
                )
            )
    surfaces.append(
        SteelSurface(
            name=f"{name}_top",
            normal=(0.0, 0.0, 1.0),
            offset=top_z,
            outline=[
                [cx - hx, cy - hy, top_z],
                [cx + hx, cy - hy, top_z],
                [cx + hx, cy + hy, top_z],
                [cx - hx, cy + hy, top_z],
            ],
        )
    )


def _params(rng: np.random.Generator) -> dict:
    return {"thickness_m": float(rng.uniform(0.012, 0.02))}


def build_fixture(name: str, seed: int = 0) -> SceneSpec:
    """Build the fixture `name` (one of FIXTURES); `seed` varies sizes slightly."""
    if name not in FIXTURES:
        raise ConfigError(f"unknown fixture {name!r} (choose from {', '.join(FIXTURES)})")
    if seed < 0:
        raise ConfigError(f"seed must be non-negative, got {seed}")
    rng = np.random.default_rng([seed, FIXTURES.index(name), 7])
    t = _params(rng)["thickness_m"]
    pieces: list[StaticPiece] = []
    surfaces: list[SteelSurface] = []
    extras: dict = {}
    spawn: dict = {}

    if name == "wall":
        # A vertical plate: steel face at x = 0 facing -x, 1.6 m wide, 2 m tall, on the ground.
        w, h = 0.8, 1.0
        pieces.append(StaticPiece("wall", (t / 2, 0.0, h), size=(t / 2, w, h)))
        surfaces.append(
            SteelSurface(
                "wall_face",
                (-1.0, 0.0, 0.0),
                0.0,
                [[0, -w, 0], [0, w, 0], [0, w, 2 * h], [0, -w, 2 * h]],
            )
        )
        # robot on the face, driving up: robot x = world +z, robot z = world -x
        spawn = {
            "pos": [0.0, 0.0, 0.75],
            "quat": list(frame_quat(np.array([0, 0, 1.0]), np.array([-1.0, 0, 0]))),
        }
    elif name == "ceiling":
        zc = 0.6
        pieces.append(StaticPiece("ceiling", (0.0, 0.0, zc + t / 2), size=(1.0, 0.8, t / 2)))
        surfaces.append(
            SteelSurface(
                "ceiling_face",
                (0.0, 0.0, -1.0),
                -zc,
                [[-1, -0.8, zc], [1, -0.8, zc], [1, 0.8, zc], [-1, 0.8, zc]],
            )
        )
        spawn = {
            "pos": [0.2, 0.0, zc],
            "quat": list(frame_quat(np.array([1.0, 0, 0]), np.array([0, 0, -1.0]))),
        }
    elif name in ("perpendicular", "step-down", "step-up"):
        floor_top = 0.10
        _slab(pieces, surfaces, "start_slab", (-0.65, 0.0), (0.8, 0.4), floor_top, t)
        if name == "perpendicular":
            # A wall slab rising beyond the floor slab's far edge, its face at x = x_w facing -x.
            x_w = 0.15 + float(rng.uniform(0.0, 0.05))
            hh = 0.45
            pieces.append(
                StaticPiece(
                    "target_slab", (x_w + t / 2, 0.0, floor_top + hh), size=(t / 2, 0.4, hh)
                )
            )
            surfaces.append(
                SteelSurface(
                    "target_slab_face",
                    (-1.0, 0.0, 0.0),
                    -x_w,
                    [
                        [x_w, 0.4, floor_top],
                        [x_w, -0.4, floor_top],
                        [x_w, -0.4, floor_top + 2 * hh],
                        [x_w, 0.4, floor_top + 2 * hh],
                    ],
                )
            )
        else:
            dz = -0.07 if name == "step-down" else 0.07
            gap = float(rng.uniform(0.0, 0.02))
            # 1.1 m long: room for the whole robot in its mobile configuration (0.71 m) even
            # where the step's edge hides the near part of a lower slab from the camera
            _slab(
                pieces,
                surfaces,
                "target_slab",
                (0.15 + gap + 0.55, 0.0),
                (0.55, 0.4),
                floor_top + dz,
                t,
            )
            extras["height_difference_m"] = dz
        extras["target_surface"] = surfaces[-1].name
        # the wall is seen from close by; an edge must be seen from farther back (the camera
        # sees nothing within 0.45 m)
        spawn = {"pos": [-0.35 if name == "perpendicular" else -0.65, 0.0, floor_top], "yaw": 0.0}
    elif name == "gap":
        # Two flanges (on webs) at the same height with open space between them.
        top = 0.25
        gap = float(rng.uniform(0.12, 0.2))
        # wide flanges (0.7 m, a box girder's): with the arm spanning 0.5 m between level feet,
        # crossing a gap needs the feet side by side first (models/README.md)
        _slab(pieces, surfaces, "start_flange", (-0.75, 0.0), (0.75, 0.35), top, t, web=True)
        _slab(pieces, surfaces, "target_flange", (gap + 0.55, 0.0), (0.55, 0.35), top, t, web=True)
        extras["gap_m"] = gap
        extras["target_surface"] = "target_flange_top"
        spawn = {"pos": [-0.6, 0.0, top], "yaw": 0.0}

    truth = SceneTruth(
        shape=name,
        seed=int(seed),
        params={"thickness_m": t},
        steel_surfaces=surfaces,
        spawn=spawn,
        extras=extras,
    )
    return SceneSpec(pieces=pieces, truth=truth)
