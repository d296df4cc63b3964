"""`perception.view`: what the camera sees of a plane region, and what a depth image says there.

Truths: the camera pose of `models/ara.xml` (0.33 m above the foot, pitched 30 deg down, 45 deg
vertical field of view: the top row looks 22.46 deg above the axis, 7.54 deg below level) in
closed form, and depth images ray-cast pixel by pixel onto exact plates (each pixel's ray cut
with the plane, not points projected into the image as the module does).
"""

import numpy as np
import pytest
from shapely.geometry import box

from perception.boundary import plane_basis
from perception.view import (
    ViewConfig,
    depth_image,
    evidence,
    image_shape,
    region_points,
    visible,
)

H, W = 480, 640
FY = (H / 2) / np.tan(np.radians(22.5))
INTRINSICS = (FY, FY, (W - 1) / 2, (H - 1) / 2)


def ara_camera(x_m: float = 0.1) -> np.ndarray:
    """T_rb,c of the Xtion in models/ara.xml: at (0.1, 0, 0.33) on the front foot, optical axes
    x right (-y of the foot), z forward 30 deg down, y down."""
    t = np.eye(4)
    z = np.array([np.cos(np.radians(30)), 0.0, -np.sin(np.radians(30))])
    x = np.array([0.0, -1.0, 0.0])
    t[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    t[:3, 3] = [x_m, 0.0, 0.33]
    return t


def cast(t: np.ndarray, plates, background_m: float = 0.0) -> np.ndarray:
    """Depth image (H, W) of the nearest plate along each pixel's ray; `plates` are rectangles
    (centre (3,), normal (3,), axis (3,) in the plane, half length along it, half width)."""
    fx, fy, cx, cy = INTRINSICS
    vv, uu = np.mgrid[0:H, 0:W]
    rays = np.stack([(uu - cx) / fx, (vv - cy) / fy, np.ones((H, W))], axis=-1) @ t[:3, :3].T
    best = np.full((H, W), np.inf)
    for centre, normal, axis, half_l, half_w in plates:
        n = np.asarray(normal, float)
        s = ((np.asarray(centre) - t[:3, 3]) @ n) / (rays @ n)  # ray parameter = optical depth
        d = t[:3, 3] + s[..., None] * rays - centre
        inside = (np.abs(d @ axis) <= half_l) & (np.abs(d @ np.cross(n, axis)) <= half_w)
        best = np.where(inside & (s > 0) & (s < best), s, best)
    return np.where(np.isfinite(best), best, background_m)


def grid(centre, axis, across, along_m, across_m, step=0.005) -> np.ndarray:
    """Points on a plane: `centre` + a * axis + b * across for a in along_m, b in across_m
    (each a (lo, hi) range)."""
    a = np.arange(along_m[0], along_m[1] + 1e-9, step)
    b = np.arange(across_m[0], across_m[1] + 1e-9, step)
    aa, bb = (g.ravel() for g in np.meshgrid(a, b))
    return centre + aa[:, None] * axis + bb[:, None] * across


def test_the_top_row_looks_7_5_deg_below_level():
    # points up a vertical wall 0.7 m ahead of the camera: visible up to where the top row's
    # ray meets the wall, 0.33 - 0.7 tan(7.54 deg) above the base (less the 4 px margin)
    t = ara_camera()
    zs = np.arange(0.0, 0.33, 0.001)
    pts = np.column_stack([np.full_like(zs, 0.8), np.zeros_like(zs), zs])
    cfg = ViewConfig()
    mask = visible(pts, np.array([-1.0, 0.0, 0.0]), t, INTRINSICS, cfg)[0]
    top_angle = 30.0 - np.degrees(np.arctan(((H - 1) / 2) / FY))
    assert top_angle == pytest.approx(7.54, abs=0.01)
    margin = np.degrees(np.arctan(cfg.edge_px / FY))
    expected = 0.33 - 0.7 * np.tan(np.radians(top_angle + margin))
    assert zs[mask].max() == pytest.approx(expected, abs=0.002)
    # and from below: the nearest depth seen is the sensor's minimum (plus its margin)
    pts_near = np.array(
        [[0.1 + d * np.cos(np.radians(30)), 0.0, 0.33 - d * 0.5] for d in (0.4, 0.5)]
    )
    near = visible(pts_near, np.array([-0.5, 0.0, 0.866]), t, INTRINSICS, cfg)[0]
    assert near.tolist() == [False, True]


def test_a_plane_seen_from_behind_is_not_visible():
    t = ara_camera()
    p = np.array([[1.0, 0.0, 0.0]])
    assert visible(p, np.array([-1.0, 0.0, 0.0]), t, INTRINSICS)[0][0]
    assert not visible(p, np.array([1.0, 0.0, 0.0]), t, INTRINSICS)[0][0]


def test_region_points_lie_on_the_plane_inside_the_region():
    normal = np.array([-0.6, 0.0, 0.8])
    origin = np.array([1.0, 0.2, 0.1])
    pts = region_points(box(-0.1, -0.05, 0.1, 0.05), origin, normal, 0.01)
    assert len(pts) == 20 * 10
    assert np.allclose((pts - origin) @ normal, 0.0)
    u, v = plane_basis(normal)
    assert np.abs((pts - origin) @ u).max() < 0.1 and np.abs((pts - origin) @ v).max() < 0.05


def test_plate_supports_where_it_is_and_is_free_beyond_its_edge():
    # a steep plate (70 deg) whose top edge is in view; behind it nothing within range
    t = ara_camera()
    a = np.radians(70)
    normal = np.array([-np.sin(a), 0.0, np.cos(a)])
    ascent = np.array([np.cos(a), 0.0, np.sin(a)])
    across = np.array([0.0, 1.0, 0.0])
    centre = np.array([0.75, 0.0, 0.1])
    depth = cast(t, [(centre, normal, ascent, 0.1, 0.2)])
    on_plate = grid(centre, ascent, across, (-0.08, 0.08), (-0.15, 0.15))
    beyond = grid(centre, ascent, across, (0.11, 0.2), (-0.15, 0.15))
    ev_on = evidence(on_plate, normal, t, INTRINSICS, depth)
    ev_off = evidence(beyond, normal, t, INTRINSICS, depth)
    assert ev_on.observed > 1000 and ev_on.free == 0 and ev_on.supported == ev_on.observed
    assert ev_off.observed > 100 and ev_off.supported == 0 and ev_off.free == ev_off.observed


def test_a_return_in_front_hides_the_region_and_one_far_behind_frees_it():
    t = ara_camera()
    normal = np.array([-1.0, 0.0, 0.0])
    wall = np.array([1.0, 0.0, 0.1])
    up, across = np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])
    region = grid(wall, up, across, (-0.05, 0.05), (-0.05, 0.05), 0.01)
    occluder = (np.array([0.8, 0.0, 0.1]), normal, up, 0.2, 0.2)
    far = (np.array([1.5, 0.0, 0.1]), normal, up, 0.5, 0.5)
    hidden = evidence(region, normal, t, INTRINSICS, cast(t, [occluder]))
    assert hidden.hidden > 0 and hidden.observed == 0
    freed = evidence(region, normal, t, INTRINSICS, cast(t, [far]))
    assert freed.free > 0 and freed.supported == 0 and freed.hidden == 0


def test_depth_image_from_a_cloud_puts_each_point_back_on_its_pixel():
    t = ara_camera()
    a = np.radians(70)
    normal, ascent = np.array([-np.sin(a), 0, np.cos(a)]), np.array([np.cos(a), 0, np.sin(a)])
    depth = cast(t, [(np.array([0.75, 0.0, 0.1]), normal, ascent, 0.1, 0.2)])
    fx, fy, cx, cy = INTRINSICS
    vv, uu = np.nonzero(depth)
    z = depth[vv, uu]
    cloud = np.column_stack([(uu - cx) / fx * z, (vv - cy) / fy * z, z])
    assert image_shape(INTRINSICS) == (H, W)
    assert np.array_equal(depth_image(cloud, INTRINSICS), depth)
