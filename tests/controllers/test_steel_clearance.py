"""A carry's checks: clearance to the known steel and its lowest point, feet apart."""

import numpy as np
import pytest
from shapely.geometry import Polygon

from controllers.steel_clearance import KnownSteel, feet_apart
from perception.boundary import to_plane_2d
from planners.surfaces import Surface


def _level(z: float, x0: float, x1: float) -> Surface:
    corners = np.array([[x0, -0.4, z], [x1, -0.4, z], [x1, 0.4, z], [x0, 0.4, z]])
    n, o = np.array([0.0, 0.0, 1.0]), np.array([(x0 + x1) / 2, 0.0, z])
    return Surface(n, o, Polygon(to_plane_2d(corners, o, n)), 1000)


def _foot(x: float, z: float) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, 3] = [x, 0.0, z]
    return pose


@pytest.fixture(scope="module")
def steel():
    # a slab ending at x = 0, a plate 0.1 m lower from x = 0.6 on: a 0.6 m gap between
    return KnownSteel([_level(0.0, -1.0, 0.0), _level(-0.1, 0.6, 1.5)])


def test_the_lowest_known_steel_is_the_lower_plate(steel):
    assert steel.floor_z == pytest.approx(-0.1, abs=1e-12)


def test_a_foot_down_in_the_gap_is_below_the_known_steel(steel):
    # a foot 0.21 m long at x = 0.3 spans 0.195-0.405: over neither outline grown by 5 cm;
    # its sole 0.2 m down is 0.1 m below the lower plate, where the robot has seen nothing
    assert steel.clearance(_foot(0.3, -0.2)) == pytest.approx(-0.1, abs=1e-12)
    # level with the lower plate's face it is just clear, 3 cm above it 3 cm clear
    assert steel.clearance(_foot(0.3, -0.1)) == pytest.approx(0.0, abs=1e-12)
    assert steel.clearance(_foot(0.3, -0.07)) == pytest.approx(0.03, abs=1e-12)


def test_over_a_slab_the_clearance_is_the_height_above_its_face(steel):
    assert steel.clearance(_foot(-0.5, 0.05)) == pytest.approx(0.05, abs=1e-12)
    assert steel.clearance(_foot(-0.5, -0.02)) == pytest.approx(-0.02, abs=1e-12)
    # over the slab's outline grown by 5 cm (foot spanning -0.075 to 0.135), inside its solid
    assert steel.clearance(_foot(0.03, -0.03)) == pytest.approx(-0.03, abs=1e-12)


def test_feet_apart_by_the_housings_and_the_pillar():
    assert feet_apart(_foot(0.5, 0.0), 0.01)
    # 0.21 m long housings: centres 0.215 m apart leave 5 mm, less than the 1 cm asked
    assert not feet_apart(_foot(0.215, 0.0), 0.01)
    assert feet_apart(_foot(0.225, 0.0), 0.01)
    # above the other foot, beside its pillar (up to 0.295 m): not apart
    assert not feet_apart(_foot(0.0, 0.2), 0.01)
