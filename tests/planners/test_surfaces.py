"""Which perceived surface is the base: pieces of other planes that lie in the base plane."""

import numpy as np
import pytest
from shapely.geometry import Polygon, box

from perception.boundary import from_plane_2d, to_plane_2d
from planners.surfaces import Surface, split_base


def _plate(normal, origin, corners) -> Surface:
    n, o = np.asarray(normal, float), np.asarray(origin, float)
    n = n / np.linalg.norm(n)
    return Surface(n, o, Polygon(to_plane_2d(np.asarray(corners, float), o, n)), 1000)


def _rect_z(x0, x1, y0, y1, z):
    return [[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]]


def _tilted(deg: float, x0: float, z0: float):
    """A plate rising at `deg` beyond x0 (its near edge at height z0): normal, origin, corners."""
    a = np.radians(deg)
    up = np.array([np.cos(a), 0.0, np.sin(a)])
    edge = np.array([x0, 0.0, z0])
    corners = [edge + s * up + [0, y, 0] for s, y in ((0, -0.35), (0.9, -0.35), (0.9, 0.35))]
    corners.append(edge + [0, 0.35, 0])
    return np.array([-np.sin(a), 0.0, np.cos(a)]), edge, corners


def test_a_strip_of_the_base_taken_by_a_near_level_target_plane_goes_back_to_the_base():
    # the camera saw the base from x = 0.4 to 0.7; the strip 0.7-0.85 up to the edge came out
    # as a piece of the (3 deg) target's plane, which passes within millimetres of it there
    base = _plate([0, 0, 1], [0.55, 0, 0], _rect_z(0.4, 0.7, -0.35, 0.35, 0.0))
    n, o, corners = _tilted(3.0, 0.96, 0.004)
    target = _plate(n, o, corners)
    # the strip: in the target's plane (its RANSAC fit), but at the base's height (+-2 mm)
    strip_pts = np.array(_rect_z(0.7, 0.85, -0.35, 0.35, 0.0))
    strip_pts[:, 2] = o[2] + (strip_pts[:, 0] - o[0]) * np.tan(np.radians(3.0))
    assert np.abs(strip_pts[:, 2]).max() < 0.012
    strip = Surface(n, o, Polygon(to_plane_2d(strip_pts, o, n)), 100)
    found, others = split_base([target, strip, base])
    assert found.normal @ [0, 0, 1] == pytest.approx(1.0)
    # the merged outline is the two rectangles' union, in the base plane's own coordinates
    expected = box(0.4, -0.35, 0.85, 0.35)
    ring = from_plane_2d(np.asarray(found.outline.exterior.coords), found.origin, found.normal)
    got = Polygon(ring[:, :2])
    assert got.symmetric_difference(expected).area < 0.002
    assert len(others) == 1 and others[0] is target


@pytest.mark.parametrize(
    "piece",
    [
        _rect_z(0.9, 1.4, -0.35, 0.35, 0.0),  # a flange at the same height across a 20 cm gap
        _rect_z(0.7, 1.2, -0.35, 0.35, 0.07),  # a step 7 cm up right at the base's end
    ],
)
def test_a_surface_across_a_gap_or_at_another_height_stays_a_target(piece):
    base = _plate([0, 0, 1], [0.4, 0, 0], _rect_z(0.0, 0.7, -0.35, 0.35, 0.0))
    other = _plate([0, 0, 1], np.mean(piece, axis=0), piece)
    found, others = split_base([other, base])
    assert found.outline.area == pytest.approx(base.outline.area)
    assert others == [other]
