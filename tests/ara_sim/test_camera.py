"""Rendered depth frames against the scene's truth, and the Xtion model against its own law."""

import numpy as np
import pytest
from shapely.geometry import Point, Polygon

from ara_sim.camera import DepthCamera, front_camera_cloud, structure_cloud
from ara_sim.twin import Twin
from ara_sim.xtion import Backprojector, XtionModel
from scenes.catalog import build_scene


def to_world(frame, twin):
    base_pos, base_rot = twin.foot_pose(0)
    t = frame.camera_to_base
    pts = frame.points_camera_m.astype(np.float64) @ t[:3, :3].T + t[:3, 3]
    return pts @ base_rot.T + base_pos


def test_front_camera_points_lie_on_the_truth_surfaces():
    spec = build_scene("step-down", 0)
    twin = Twin(spec)
    camera = DepthCamera(twin, XtionModel(noise_scale=0.0, dropout=0.0, edge_dropout=0.0))
    frame = camera.render()
    camera.close()
    world = to_world(frame, twin)
    assert len(world) > 50_000
    on_steel = np.array([spec.truth.on_steel(p, tol=0.004) for p in world[::97]])
    on_ground = np.abs(world[::97, 2]) < 0.004
    # every sampled point is on a steel face or the non-steel ground; both faces are seen
    others = ~(on_steel | on_ground)
    sides = np.abs(world[::97, 0] - 0.15) < 0.03  # the slabs' vertical edges near x = 0.15
    assert np.mean(others & ~sides) < 0.01
    tops = {s.name: s for s in spec.truth.steel_surfaces}
    seen = {name: np.mean([s.contains(p, 0.004) for p in world[::97]]) for name, s in tops.items()}
    assert seen["start_slab_top"] > 0.05 and seen["target_slab_top"] > 0.05


def test_frame_geometry_matches_the_xtion():
    sensor = XtionModel()
    fx, fy, cx, cy = sensor.intrinsics
    fovx = 2 * np.degrees(np.arctan((sensor.width / 2) / fx))
    fovy = 2 * np.degrees(np.arctan((sensor.height / 2) / fy))
    assert fovx == pytest.approx(58.0, abs=0.5) and fovy == pytest.approx(45.0)
    frame = front_camera_cloud(build_scene("perpendicular", 0))
    assert frame.depth_m.shape == (480, 480 * 4 // 3)
    z = frame.depth_m[frame.depth_m > 0]
    assert z.min() >= sensor.min_range_m and z.max() <= sensor.max_range_m
    # the optical frame: z forward (all positive), the cloud is the depth image back-projected
    assert np.all(frame.points_camera_m[:, 2] > 0)


def test_noise_grows_with_the_square_of_depth():
    sensor = XtionModel(dropout=0.0, edge_dropout=0.0)
    rng = np.random.default_rng(0)
    for z in (0.6, 1.2, 2.4):
        flat = np.full((240, 320), z, dtype=np.float32)
        noisy = sensor.apply(flat, rng)
        sigma = float(np.std(noisy - z))
        expected = sensor.noise_coeff * z * z
        quant = z * z / (sensor.focal_px * sensor.baseline_m * sensor.subpixel)
        # Gaussian noise plus uniform quantisation of step `quant`
        assert sigma == pytest.approx(np.hypot(expected, quant / np.sqrt(12)), rel=0.15)


def test_range_limits_and_dropout():
    sensor = XtionModel()
    depth = np.linspace(0.1, 5.0, 480 * 640, dtype=np.float32).reshape(480, 640)
    out = sensor.apply(depth, np.random.default_rng(1))
    inside = (depth >= sensor.min_range_m) & (depth <= sensor.max_range_m)
    assert np.all(out[~inside] == 0)
    missing = np.mean(out[inside] == 0)
    assert missing == pytest.approx(sensor.dropout, abs=0.003)


def test_edges_lose_pixels():
    sensor = XtionModel(noise_scale=0.0, dropout=0.0)
    depth = np.full((100, 100), 1.0, dtype=np.float32)
    depth[:, 50:] = 2.0
    out = sensor.apply(depth, np.random.default_rng(2))
    edge = out[:, 49:51]
    assert np.mean(edge == 0) == pytest.approx(sensor.edge_dropout, abs=0.1)
    assert np.all(out[:, :45] > 0) and np.all(out[:, 55:] > 0)


def test_backprojection_inverts_the_pinhole():
    intr = (500.0, 500.0, 319.5, 239.5)
    depth = np.zeros((480, 640), dtype=np.float32)
    depth[100, 400] = 2.0
    pts = Backprojector(intr, depth.shape)(depth)
    assert pts.shape == (1, 3)
    x, y, z = pts[0]
    assert 500.0 * x / z + 319.5 == pytest.approx(400) and 500.0 * y / z + 239.5 == pytest.approx(
        100
    )


def test_structure_cloud_sees_the_bars_where_the_truth_has_them():
    spec = build_scene("t", 3)
    cloud = structure_cloud(spec, seed=0)
    truth = spec.truth
    yaw = truth.spawn["yaw"]
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, -s], [s, c]])
    world_xy = cloud[:, :2] @ rot.T + np.asarray(truth.spawn["pos"][:2])
    surface = truth.steel_surfaces[0]
    steel = Polygon([p[:2] for p in surface.outline])
    high = cloud[:, 2] > -0.5 * truth.params["thickness_m"]  # bar tops are at z = 0 here
    inside = np.array([steel.buffer(0.02).contains(Point(p)) for p in world_xy[high][::7]])
    assert inside.mean() > 0.99
    # and the bars are covered: almost every spot of steel has a point near it
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(5)
    inner = steel.buffer(-0.02)
    lo, hi = np.array(inner.bounds[:2]), np.array(inner.bounds[2:])
    spots = [p for p in lo + (hi - lo) * rng.random((3000, 2)) if inner.contains(Point(p))][:300]
    dist, _ = cKDTree(world_xy[high]).query(np.array(spots))
    assert np.mean(dist < 0.015) > 0.95


def test_depth_renderer_draws_the_default_renderers_depth():
    """The lean depth renderer (no shadow map, no multisampling, a smaller scene) against
    MuJoCo's default `Renderer` on the same states: random-jump worlds, the arm in random
    poses, bit for bit."""
    import mujoco

    from ara_sim.camera import depth_renderer

    rng = np.random.default_rng(7)
    compared = 0
    for seed in (1, 2, 3):
        twin = Twin(build_scene("random-jump", seed))
        m, d = twin.model, twin.data
        quality = (m.vis.quality.shadowsize, m.vis.quality.offsamples)
        assert quality[1] > 0  # the default renderer below multisamples
        cam = m.camera("ara/xtion").id
        lean = depth_renderer(m, 480, 640)
        assert (m.vis.quality.shadowsize, m.vis.quality.offsamples) == quality  # left as it was
        default = mujoco.Renderer(m, 480, 640)
        default.enable_depth_rendering()
        for _ in range(3):
            d.qpos[twin.joint_qadr] = rng.uniform(*twin.joint_range.T)
            mujoco.mj_kinematics(m, d)
            mujoco.mj_camlight(m, d)
            default.update_scene(d, camera=cam)
            lean.update_scene(d, camera=cam)
            expected, got = default.render(), lean.render()
            assert (expected > 0).any()
            assert np.array_equal(expected, got)
            compared += 1
        lean.close()
        default.close()
    assert compared == 9
