"""Generated scenes against their ground truth, probed in the compiled world (dm_control style).

Rays cast in the compiled MuJoCo world are the independent check: a point the truth says is on
a steel face must be hit there, by a steel geom; a point off the steel must not be.
"""

import json
import math

import mujoco
import numpy as np
import pytest
import shapely
import shapely.affinity
from shapely.geometry import Point, Polygon

from ara_sim import ConfigError
from scenes.catalog import SCENES, build_scene
from scenes.flat_bars import SHAPES, FlatBarParams
from scenes.flat_world import STAGGER_M
from scenes.truth import SceneTruth
from scenes.world import compose, to_xml

SEEDS = range(6)


def compiled(spec):
    xml, assets = to_xml(compose(spec, with_robot=False))
    model = mujoco.MjModel.from_xml_string(xml, assets)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def cast(model, data, origin, direction):
    geom = np.array([-1], dtype=np.int32)
    dist = mujoco.mj_ray(
        model, data, np.asarray(origin, float), np.asarray(direction, float), None, 1, -1, geom
    )
    return dist, int(geom[0])


def is_steel(model, g):
    return g >= 0 and bool(model.geom_conaffinity[g] & 4)


def sample_in(poly: Polygon, rng, n, inset=0.005):
    inner = poly.buffer(-inset)
    lo, hi = np.array(inner.bounds[:2]), np.array(inner.bounds[2:])
    out = []
    while len(out) < n:
        p = lo + (hi - lo) * rng.random(2)
        if inner.contains(Point(p)):
            out.append(p)
    return np.array(out)


@pytest.mark.parametrize("shape", SHAPES)
def test_flat_bar_truth_matches_geometry(shape):
    rng = np.random.default_rng(0)
    for seed in SEEDS:
        spec = build_scene(shape, seed)
        model, data = compiled(spec)
        surface = spec.truth.steel_surfaces[0]
        steel = surface.polygon_2d()  # horizontal: (u, v) = (x, y) up to the basis
        poly = Polygon(
            [p[:2] for p in surface.outline], [[q[:2] for q in h] for h in surface.holes]
        )
        top = surface.offset
        # bar k's box stands k x STAGGER_M proud (scenes.flat_world): the ray meets the highest
        stagger = STAGGER_M * (len(spec.truth.bars) + 1)
        for x, y in sample_in(poly, rng, 40):
            dist, g = cast(model, data, (x, y, top + 0.5), (0, 0, -1))
            assert is_steel(model, g), (shape, seed, x, y)
            assert 0.5 - stagger - 1e-6 <= dist <= 0.5 + 1e-6, (shape, seed, x, y)
            assert surface.contains(np.array([x, y, top]))
        lo, hi = np.array(poly.bounds[:2]) - 0.3, np.array(poly.bounds[2:]) + 0.3
        misses = 0
        while misses < 40:
            p = lo + (hi - lo) * rng.random(2)
            if poly.buffer(0.01).contains(Point(p)):
                continue
            dist, g = cast(model, data, (p[0], p[1], top + 0.5), (0, 0, -1))
            assert not is_steel(model, g), (shape, seed, p)
            assert dist == pytest.approx(top + 0.5, abs=1e-6)  # the non-steel ground at z = 0
            misses += 1
        assert steel.area == pytest.approx(poly.area, rel=1e-9)


@pytest.mark.parametrize("shape", SHAPES)
def test_flat_bar_members_and_graph_are_consistent(shape):
    for seed in SEEDS:
        truth = build_scene(shape, seed).truth
        surface = truth.steel_surfaces[0]
        steel = Polygon([p[:2] for p in surface.outline])
        params = FlatBarParams()
        for bar in truth.bars:
            assert params.width_m[0] <= bar.width <= params.width_m[1]
            assert steel.buffer(1e-6).contains(Polygon(bar.region))
        pos = {n.id: np.array(n.pos) for n in truth.nodes}
        for e in truth.edges:
            assert e.length == pytest.approx(np.linalg.norm(pos[e.u] - pos[e.v]))
            mid = (pos[e.u] + pos[e.v]) / 2
            assert steel.contains(Point(mid))  # every member's centre line runs on steel
        crosses = [n for n in truth.nodes if n.kind == "cross"]
        assert len(crosses) == len(truth.cross_areas)
        for c in truth.cross_areas:
            assert steel.buffer(1e-6).contains(Polygon(c.outline))
        expected = {"cross": (4, 1), "k": (4, 1), "l": (2, 1), "i": (5, 2), "t": (3, 1)}[shape]
        assert (len(truth.bars), len(truth.cross_areas)) == expected


@pytest.mark.parametrize("name", [s for s in SCENES if s not in SHAPES])
def test_every_steel_face_is_where_the_truth_says(name):
    rng = np.random.default_rng(1)
    for seed in range(3):
        spec = build_scene(name, seed)
        model, data = compiled(spec)
        for surface in spec.truth.steel_surfaces:
            origin, u, v = surface.basis()
            n = np.asarray(surface.normal, float)
            poly = surface.polygon_2d()
            for a, b in sample_in(poly, rng, 15, inset=0.01):
                p = origin + a * u + b * v
                assert surface.contains(p)
                dist, g = cast(model, data, p + 0.02 * n, -n)
                assert is_steel(model, g), (name, seed, surface.name, p)
                assert dist == pytest.approx(0.02, abs=1e-6)
            # just off the face's outline, beyond its edge: not this face
            far = origin + (np.array(poly.bounds[2:]) + 0.05) @ np.array([u, v])
            assert not surface.contains(far)


def test_spawn_is_on_steel():
    for name in SCENES:
        spec = build_scene(name, 0)
        assert spec.truth.on_steel(np.asarray(spec.truth.spawn["pos"]), tol=1e-6), name


@pytest.mark.parametrize("name", SCENES)
def test_same_seed_same_scene_other_seed_other_scene(name):
    a = to_xml(compose(build_scene(name, 5)))[0]
    b = to_xml(compose(build_scene(name, 5)))[0]
    c = to_xml(compose(build_scene(name, 6)))[0]
    assert a == b
    assert a != c


def test_truth_round_trips_through_json():
    for name in SCENES:
        truth = build_scene(name, 2).truth
        again = SceneTruth.from_json(truth.to_json())
        assert json.loads(again.to_json()) == json.loads(truth.to_json())


def test_bridge_is_longer_than_a_camera_view_and_has_a_height_change():
    for seed in range(4):
        truth = build_scene("bridge", seed).truth
        parts = truth.extras["parts"]
        assert len(parts) == 2
        assert parts[1]["z_top"] - parts[0]["z_top"] == pytest.approx(0.07)
        assert parts[1]["x_range"][1] - parts[0]["x_range"][0] > 3.0


def test_bridge_bearing_stays_clear_of_the_other_parts_steel():
    """Exact boxes: no non-steel piece overlaps a steel piece of the scene."""
    for seed in range(4):
        spec = build_scene("bridge", seed)

        def box(piece):
            (x, y, z), (hx, hy, hz) = piece.pos, piece.size
            yaw = 2 * math.atan2(piece.quat[3], piece.quat[0])
            rect = shapely.affinity.rotate(
                shapely.box(x - hx, y - hy, x + hx, y + hy), yaw, origin=(x, y), use_radians=True
            )
            return rect, z - hz, z + hz

        steel = [box(p) for p in spec.pieces if p.steel]
        for bearing in (box(p) for p in spec.pieces if not p.steel):
            for rect, lo, hi in steel:
                overlap = bearing[0].intersection(rect).area
                assert overlap < 1e-9 or hi <= bearing[1] + 1e-9 or lo >= bearing[2] - 1e-9


def test_bad_parameters_are_refused():
    with pytest.raises(ConfigError):
        build_scene("hexagon", 0)
    with pytest.raises(ConfigError):
        build_scene("k", -1)
    with pytest.raises(ConfigError):
        build_scene("k", 0, FlatBarParams(width_m=2.0))
    with pytest.raises(ConfigError):
        build_scene("wall", 0, FlatBarParams())


@pytest.mark.parametrize("shape", SHAPES)
def test_every_seed_builds_valid_members(shape):
    # seeds 124 (T) and 190 (I) once tripped GEOS on rectangles sharing edges
    from scenes.flat_bars import layout

    for seed in range(0, 300, 1 if shape in ("t", "i") else 3):
        _, truth = layout(shape, seed)
        steel = Polygon([p[:2] for p in truth.steel_surfaces[0].outline]).buffer(1e-6)
        for bar in truth.bars:
            region = Polygon(bar.region)
            assert region.is_valid and region.area > 0.01 and steel.contains(region)
