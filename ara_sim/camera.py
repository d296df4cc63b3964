"""Rendered depth frames: the robot's Xtion on the front foot, and overview scans of a structure.

`DepthCamera` renders the model's `ara/xtion` camera headlessly (MuJoCo `Renderer`, EGL or
OSMesa), applies the Xtion sensor model (`ara_sim.xtion`) and returns a `DepthFrame`: the cloud in
the optical frame plus T_rb,c (thesis Eq. 3.3), the camera-to-base transform of the front foot.

`structure_cloud()` scans a whole flat-bar layout from above with the same sensor model (tiles
1 m above the bars, merged) and returns it in the robot's base frame at its spawn pose: the
"structure cloud" that navigation (Algorithms 3-5) works on. `front_camera_cloud()` gives one
frame from the robot's own camera at its spawn pose.
"""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np

from ara_sim.twin import Twin
from ara_sim.xtion import Backprojector, NoiseSource, XtionModel
from controllers.hardware import DepthFrame
from scenes.truth import SceneTruth
from scenes.world import ROBOT_PREFIX, SceneSpec, compose, to_xml

# optical frame (x right, y down, z forward) from MuJoCo's camera frame (x right, y up, -z fwd)
_OPTICAL_FROM_MJCAM = np.diag([1.0, -1.0, -1.0])


def depth_renderer(model: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    """A `mujoco.Renderer` for depth frames only, made without what depth never uses.

    Depth rendering draws in segmentation mode, which casts no shadows: the context is made
    without its shadow map (the model's 4096 x 4096 is a third of a renderer's start-up) and
    the scene without shadows. It is made without multisampling too: resolving the model's
    4-sample buffer was four fifths of reading a frame back (16 of 20 ms on Mesa's software
    GL), and the depth of one sample per pixel is what the sensor model wants. The scene holds
    room for the model's own geoms and sites plus a thousand (not MuJoCo's default 10,000: an
    allocation as long again). The depth image is the same, bit for bit
    (tests/ara_sim/test_camera.py). The model is left as it was.
    """
    quality = model.vis.quality
    shadow_size, samples = quality.shadowsize, quality.offsamples
    quality.shadowsize = 0
    quality.offsamples = 0
    try:
        renderer = mujoco.Renderer(
            model, height, width, max_geom=1000 + 2 * (model.ngeom + model.nsite)
        )
    finally:
        quality.shadowsize, quality.offsamples = shadow_size, samples
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
    renderer.enable_depth_rendering()
    return renderer


def _homogeneous(rot: np.ndarray, pos: np.ndarray) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = rot
    t[:3, 3] = pos
    return t


class DepthCamera:
    """The front foot's Xtion in one twin; `render()` costs one offscreen draw plus the model."""

    def __init__(self, twin: Twin, sensor: XtionModel | None = None, seed: int = 0):
        self.twin = twin
        self.sensor = sensor or XtionModel()
        m = twin.model
        self.cam_id = m.camera(f"{ROBOT_PREFIX}xtion").id
        self.base_body = twin.root_body
        m.vis.global_.offwidth = max(m.vis.global_.offwidth, self.sensor.width)
        m.vis.global_.offheight = max(m.vis.global_.offheight, self.sensor.height)
        self.renderer = depth_renderer(m, self.sensor.height, self.sensor.width)
        self.rng = NoiseSource(np.random.default_rng([seed, 0x517]))
        self.extrinsics_error = np.eye(4)  # applied to the reported T_rb,c (a calibration fault)
        self._camera_to_base = self._design_camera_to_base()
        self._backproject = Backprojector(
            self.sensor.intrinsics, (self.sensor.height, self.sensor.width)
        )

    def _design_camera_to_base(self) -> np.ndarray:
        """T_rb,c from the model's kinematics (the camera is fixed to the front foot), worked out
        on a scratch copy of the state: the live data is the physics', which a camera (or a
        recorder's camera) must not touch, or a recorded run would not be the same run."""
        m = self.twin.model
        d = mujoco.MjData(m)
        d.qpos[:] = self.twin.data.qpos
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_camlight(m, d)  # the camera frames (cam_xpos, cam_xmat)
        t_w_base = _homogeneous(d.xmat[self.base_body].reshape(3, 3), d.xpos[self.base_body])
        t_w_cam = _homogeneous(
            d.cam_xmat[self.cam_id].reshape(3, 3) @ _OPTICAL_FROM_MJCAM, d.cam_xpos[self.cam_id]
        )
        return np.linalg.inv(t_w_base) @ t_w_cam

    @property
    def camera_to_base(self) -> np.ndarray:
        return self.extrinsics_error @ self._camera_to_base

    def perfect_depth(self) -> np.ndarray:
        self.renderer.update_scene(self.twin.data, camera=self.cam_id)
        return self.renderer.render()

    def render(self) -> DepthFrame:
        depth = self.sensor.apply(self.perfect_depth(), self.rng)
        pts = self._backproject(depth)
        return DepthFrame(
            stamp_s=self.twin.time_s,
            points_camera_m=pts,
            camera_to_base=self.camera_to_base,
            depth_m=depth,
            intrinsics=self.sensor.intrinsics,
        )

    def close(self) -> None:
        self.renderer.close()


def _spawn_base(truth: SceneTruth) -> np.ndarray:
    """World pose (4 x 4) of the robot base frame at the scene's spawn."""
    spawn = truth.spawn
    pos = np.asarray(spawn.get("pos", (0, 0, 0)), float)
    if "quat" in spawn:
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, np.asarray(spawn["quat"], float))
        rot = rot.reshape(3, 3)
    else:
        yaw = float(spawn.get("yaw", 0.0))
        c, s = np.cos(yaw), np.sin(yaw)
        rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    return _homogeneous(rot, pos)


def structure_cloud(
    spec: SceneSpec,
    seed: int = 0,
    noise: bool = True,
    height_m: float = 1.0,
    sensor: XtionModel | None = None,
    voxel_m: float = 0.01,
) -> np.ndarray:
    """Top-down Xtion scans of the whole scene, merged, in the robot base frame at spawn.

    The scans use the sensor's QVGA mode (320 x 240) 1 m above the bars; the merged map keeps
    one point (the mean) per `voxel_m` voxel, as a mapping front end would. Returns (N, 3);
    the ground (non-steel) is included, one bar thickness below z = 0.
    """
    sensor = sensor or XtionModel(width=320, height=240)
    if not noise:
        sensor = replace(sensor, noise_scale=0.0, dropout=0.0, edge_dropout=0.0, subpixel=1e9)
    xml, assets = to_xml(compose(spec, with_robot=False))
    model = mujoco.MjModel.from_xml_string(xml, assets)
    model.vis.global_.fovy = sensor.fovy_deg
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    rng = np.random.default_rng([seed, 0x5C4])
    pts_xy = np.concatenate([np.asarray(b.region) for b in spec.truth.bars] or [np.zeros((1, 2))])
    lo, hi = pts_xy.min(axis=0) - 0.3, pts_xy.max(axis=0) + 0.3
    top = float(spec.truth.steel_surfaces[0].offset) if spec.truth.steel_surfaces else 0.0
    fx, fy, cx, cy = sensor.intrinsics
    half_w = 0.8 * height_m * cx / fx  # tiles overlap by 20 %
    half_h = 0.8 * height_m * cy / fy
    xs = np.arange(lo[0] + half_w, hi[0] + half_w, 2 * half_w)
    ys = np.arange(lo[1] + half_h, hi[1] + half_h, 2 * half_h)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.elevation = -90.0
    cam.azimuth = 90.0  # image up = world +y
    cam.distance = height_m
    world_pts = []
    backproject = Backprojector(sensor.intrinsics, (sensor.height, sensor.width))
    with depth_renderer(model, sensor.height, sensor.width) as renderer:
        for x in xs:
            for y in ys:
                cam.lookat[:] = (x, y, top)
                renderer.update_scene(data, camera=cam)
                depth = sensor.apply(renderer.render(), rng)
                # mono rendering uses the mean of the two stereo eyes (they sit ipd apart)
                gl = mujoco.mjv_averageCamera(renderer.scene.camera[0], renderer.scene.camera[1])
                forward = np.asarray(gl.forward, float)
                up = np.asarray(gl.up, float)
                right = np.cross(forward, up)
                rot = np.column_stack([right, -up, forward])  # optical axes in the world
                pts = backproject(depth)
                world_pts.append(pts @ rot.T + np.asarray(gl.pos, float))
    cloud = np.concatenate(world_pts) if world_pts else np.zeros((0, 3))
    if voxel_m > 0 and len(cloud):
        cloud = voxel_mean(cloud, voxel_m)
    base = _spawn_base(spec.truth)
    return (cloud - base[:3, 3]) @ base[:3, :3]


def voxel_mean(points: np.ndarray, voxel_m: float) -> np.ndarray:
    """One point per occupied voxel (the mean of its points), in a deterministic order."""
    keys = np.floor(points / voxel_m).astype(np.int64)
    keys -= keys.min(axis=0)
    span = keys.max(axis=0) + 1
    flat = (keys[:, 0] * span[1] + keys[:, 1]) * span[2] + keys[:, 2]
    _, inverse, counts = np.unique(flat, return_inverse=True, return_counts=True)
    out = np.empty((len(counts), 3))
    for axis in range(3):
        out[:, axis] = np.bincount(inverse, weights=points[:, axis]) / counts
    return out


def front_camera_cloud(spec: SceneSpec, seed: int = 0, noise: bool = True) -> DepthFrame:
    """One frame of the robot's own camera at the scene's spawn pose."""
    twin = Twin(spec)
    sensor = XtionModel()
    if not noise:
        sensor = replace(sensor, noise_scale=0.0, dropout=0.0, edge_dropout=0.0, subpixel=1e9)
    camera = DepthCamera(twin, sensor, seed)
    try:
        return camera.render()
    finally:
        camera.close()
