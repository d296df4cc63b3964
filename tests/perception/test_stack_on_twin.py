"""The perception stack on depth frames rendered by the twin, against the scenes' truth."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from perception.area import foot_rectangles
from perception.switching import decide_from_camera

camera = pytest.importorskip("ara_sim.camera")
fixtures = pytest.importorskip("scenes.fixtures")
flat_world = pytest.importorskip("scenes.flat_world")

pytestmark = pytest.mark.slow


def _frame(spec, seed=0):
    try:
        return camera.front_camera_cloud(spec, seed=seed)
    except Exception as exc:  # no OpenGL context on this machine
        if "gl" in type(exc).__name__.lower() or "context" in str(exc).lower():
            pytest.skip(f"no offscreen rendering: {exc}")
        raise


def _at_edge(spec, back_m: float = 0.30):
    """The fixture with the robot spawned `back_m` before the start slab's far edge."""
    start = next(s for s in spec.truth.steel_surfaces if s.name.startswith("start"))
    edge_x = max(p[0] for p in start.outline)
    spawn = dict(spec.truth.spawn, pos=[edge_x - back_m, 0.0, start.outline[0][2]], yaw=0.0)
    return replace(spec, truth=replace(spec.truth, spawn=spawn))


@pytest.mark.parametrize("name", ["step-down", "step-up"])
def test_step_fixtures_need_a_jump(name):
    spec = _at_edge(fixtures.build_fixture(name, seed=1))
    frame = _frame(spec)
    d = decide_from_camera(frame.points_camera_m, frame.camera_to_base)
    dz = spec.truth.extras["height_difference_m"]
    assert d.plane_available and not d.height_ok and not d.S
    assert abs(d.plane_height_m - dz) < 0.01


def test_perpendicular_fixture_needs_a_jump():
    frame = _frame(_at_edge(fixtures.build_fixture("perpendicular", seed=1)))
    d = decide_from_camera(frame.points_camera_m, frame.camera_to_base)
    assert not d.S
    assert d.plane_tilt_deg is None or d.plane_tilt_deg > 60 or not d.area_available


def test_start_slab_far_from_its_edge_keeps_mobile_mode():
    spec = _at_edge(fixtures.build_fixture("step-down", seed=1), back_m=0.9)
    frame = _frame(spec)
    d = decide_from_camera(frame.points_camera_m, frame.camera_to_base)
    assert d.S, d.reason


def test_gap_fixture_needs_a_jump():
    frame = _frame(_at_edge(fixtures.build_fixture("gap", seed=1)))
    d = decide_from_camera(frame.points_camera_m, frame.camera_to_base)
    assert not d.S


@pytest.mark.parametrize("shape", ["cross", "k", "l", "i", "t"])
def test_flat_bars_ahead_keep_mobile_mode(shape):
    spec = flat_world.build_flat(shape, 2)
    truth = spec.truth
    frame = _frame(spec)
    d = decide_from_camera(frame.points_camera_m, frame.camera_to_base)
    assert d.S, d.reason
    # the foot pose, taken to the world, lies on the steel (1 cm tolerance)
    yaw = truth.spawn["yaw"]
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s], [s, c]])
    pos = R @ d.foot_pose.position[:2] + np.asarray(truth.spawn["pos"][:2])
    ex = R @ d.foot_pose.orientation[:2, 0]
    rect = shapely.polygons(
        foot_rectangles(pos[None], np.array([np.arctan2(ex[1], ex[0])]), 0.19, 0.21)
    )[0]
    steel = Polygon([p[:2] for p in truth.steel_surfaces[0].outline])
    assert steel.buffer(0.01).contains(rect)
    assert abs(d.plane_height_m) < 0.015
