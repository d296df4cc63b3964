"""Static geometry of a recording: the scene's geoms and the robot's visual geoms, logged once.

Scene geoms (world body) go to `world/scene/<geom>` in world coordinates; each robot body's
visual geoms (group 2) go to `world/robot/<body>/<geom>` in the body frame, which the recorder's
per-tick transforms then move. Boxes, capsules, cylinders, planes and meshes; lengths in metres.
"""

from __future__ import annotations

import mujoco
import numpy as np
import rerun as rr

from scenes.world import ROBOT_PREFIX


def quat_xyzw(wxyz: np.ndarray) -> np.ndarray:
    """MuJoCo's (w, x, y, z) quaternions as rerun's (x, y, z, w); any leading shape."""
    return np.asarray(wxyz)[..., [1, 2, 3, 0]]


def body_path(model: mujoco.MjModel, body: int) -> str:
    """Entity name of a robot body: its name without the `ara/` prefix."""
    return model.body(body).name.replace(ROBOT_PREFIX, "") or "base"


def _rotation(quat_wxyz: np.ndarray) -> np.ndarray:
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, quat_wxyz)
    return rot.reshape(3, 3)


def log_static_geometry(rec: rr.RecordingStream, m: mujoco.MjModel) -> None:
    """Log every scene geom and every robot visual geom once, as static data."""
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for g in range(m.ngeom):
        body = m.geom_bodyid[g]
        if body != 0 and m.geom_group[g] != 2:
            continue  # robot: visual geoms only
        parent = "world/scene" if body == 0 else f"world/robot/{body_path(m, body)}"
        archetype = _geom_archetype(m, g)
        if archetype is not None:
            rec.log(f"{parent}/{m.geom(g).name.replace('/', '_')}", archetype, static=True)


def _geom_archetype(m: mujoco.MjModel, g: int):
    size, pos = m.geom_size[g], m.geom_pos[g]
    quat = quat_xyzw(m.geom_quat[g])
    color = (np.asarray(m.geom_rgba[g]) * 255).astype(np.uint8)
    t = m.geom_type[g]
    if t == mujoco.mjtGeom.mjGEOM_BOX:
        return rr.Boxes3D(
            half_sizes=[size], centers=[pos], quaternions=[quat], colors=[color], fill_mode="solid"
        )
    if t == mujoco.mjtGeom.mjGEOM_CAPSULE:
        # rerun capsules run along +z from their origin; MuJoCo's are centred
        base = pos - _rotation(m.geom_quat[g])[:, 2] * size[1]
        return rr.Capsules3D(
            lengths=[2 * size[1]],
            radii=[size[0]],
            translations=[base],
            quaternions=[quat],
            colors=[color],
        )
    if t == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return rr.Cylinders3D(
            lengths=[2 * size[1]],
            radii=[size[0]],
            centers=[pos],
            quaternions=[quat],
            colors=[color],
        )
    if t == mujoco.mjtGeom.mjGEOM_PLANE:
        half = size[:2] if size[0] > 0 else (5.0, 5.0)
        return rr.Boxes3D(
            half_sizes=[[half[0], half[1], 0.0005]],
            centers=[pos],
            colors=[color],
            fill_mode="solid",
        )
    if t == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = m.geom_dataid[g]
        v0, nv = m.mesh_vertadr[mesh], m.mesh_vertnum[mesh]
        f0, nf = m.mesh_faceadr[mesh], m.mesh_facenum[mesh]
        verts = m.mesh_vert[v0 : v0 + nv] @ _rotation(m.geom_quat[g]).T + pos
        return rr.Mesh3D(
            vertex_positions=verts, triangle_indices=m.mesh_face[f0 : f0 + nf], albedo_factor=color
        )
    return None
