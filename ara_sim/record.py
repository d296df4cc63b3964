"""Rerun recordings of a run (`--record F.rrd`), on a `sim_time` timeline.

Logged once (static): the scene's geoms and each robot body's visual geoms in the body frame.
Per control tick, buffered and sent as columns at the end (cheap): each robot body's transform,
magnet gaps, forces and modes, joint angles. Per camera frame: the depth image with its pinhole.
Events (safety, state changes) go to a text log. The file is written to a temporary name beside
the target and renamed only when the run finishes, so an interrupted run leaves no half file.
The rerun-sdk version is stored in the recording's properties.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import mujoco
import numpy as np
import rerun as rr

from ara_sim import OutputError
from ara_sim.outputs import check_writable
from controllers.hardware import FEET, Command, DepthFrame, MagnetMode, Observation

_MODE_VALUE = {MagnetMode.RELEASED: 0.0, MagnetMode.UNTOUCHED: 1.0, MagnetMode.TOUCHED: 2.0}


def _quat_xyzw(wxyz: np.ndarray) -> np.ndarray:
    return np.asarray(wxyz)[..., [1, 2, 3, 0]]


class Recorder:
    """Writes one run to an .rrd file."""

    def __init__(self, path: str | os.PathLike, twin, name: str = "ara-sim", seed: int = 0):
        self.path = check_writable(path)
        fd, tmp = tempfile.mkstemp(
            prefix=f".{self.path.name}.", suffix=".part", dir=self.path.parent
        )
        os.close(fd)
        self.tmp = Path(tmp)
        self.twin = twin
        self.rec = rr.RecordingStream("ara-sim", recording_id=f"{name}-{seed}")
        self.rec.save(str(self.tmp))
        self.rec.send_recording_name(f"{name} seed {seed}")
        self.rec.send_property(
            "ara_sim",
            rr.AnyValues(
                rerun_sdk=rr.__version__, scenario=name, seed=seed, mujoco=mujoco.__version__
            ),
        )
        m = twin.model
        self.bodies = [b for b in range(m.nbody) if m.body(b).name.startswith("ara/")]
        self.times: list[float] = []
        self.poses: list[np.ndarray] = []  # (nbodies, 7): xyz + wxyz
        self.series: dict[str, list[float]] = {}
        self._log_static()

    # --------------------------------------------------------------- static geometry
    def _log_static(self) -> None:
        m, rec = self.twin.model, self.rec
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for g in range(m.ngeom):
            body = m.geom_bodyid[g]
            if body != 0 and m.geom_group[g] != 2:
                continue  # robot: visual geoms only
            parent = "world/scene" if body == 0 else f"world/robot/{self._body_path(body)}"
            self._log_geom(f"{parent}/{m.geom(g).name.replace('/', '_')}", g)

    def _body_path(self, body: int) -> str:
        return self.twin.model.body(body).name.replace("ara/", "") or "base"

    def _log_geom(self, path: str, g: int) -> None:
        m, rec = self.twin.model, self.rec
        size, pos = m.geom_size[g], m.geom_pos[g]
        quat = _quat_xyzw(m.geom_quat[g])
        color = (np.asarray(m.geom_rgba[g]) * 255).astype(np.uint8)
        t = m.geom_type[g]
        if t == mujoco.mjtGeom.mjGEOM_BOX:
            rec.log(
                path,
                rr.Boxes3D(
                    half_sizes=[size],
                    centers=[pos],
                    quaternions=[quat],
                    colors=[color],
                    fill_mode="solid",
                ),
                static=True,
            )
        elif t == mujoco.mjtGeom.mjGEOM_CAPSULE:
            # rerun capsules run along +z from the origin; MuJoCo's are centred
            zaxis = np.zeros(9)
            mujoco.mju_quat2Mat(zaxis, m.geom_quat[g])
            base = pos - zaxis.reshape(3, 3)[:, 2] * size[1]
            rec.log(
                path,
                rr.Capsules3D(
                    lengths=[2 * size[1]],
                    radii=[size[0]],
                    translations=[base],
                    quaternions=[quat],
                    colors=[color],
                ),
                static=True,
            )
        elif t == mujoco.mjtGeom.mjGEOM_CYLINDER:
            rec.log(
                path,
                rr.Cylinders3D(
                    lengths=[2 * size[1]],
                    radii=[size[0]],
                    centers=[pos],
                    quaternions=[quat],
                    colors=[color],
                ),
                static=True,
            )
        elif t == mujoco.mjtGeom.mjGEOM_PLANE:
            half = size[:2] if size[0] > 0 else (5.0, 5.0)
            rec.log(
                path,
                rr.Boxes3D(
                    half_sizes=[[half[0], half[1], 0.0005]],
                    centers=[pos],
                    colors=[color],
                    fill_mode="solid",
                ),
                static=True,
            )
        elif t == mujoco.mjtGeom.mjGEOM_MESH:
            mesh = m.geom_dataid[g]
            v0, nv = m.mesh_vertadr[mesh], m.mesh_vertnum[mesh]
            f0, nf = m.mesh_faceadr[mesh], m.mesh_facenum[mesh]
            rot = np.zeros(9)
            mujoco.mju_quat2Mat(rot, m.geom_quat[g])
            verts = m.mesh_vert[v0 : v0 + nv] @ rot.reshape(3, 3).T + pos
            rec.log(
                path,
                rr.Mesh3D(
                    vertex_positions=verts,
                    triangle_indices=m.mesh_face[f0 : f0 + nf],
                    albedo_factor=color,
                ),
                static=True,
            )

    # --------------------------------------------------------------- per tick
    def log_tick(self, obs: Observation, command: Command) -> None:
        d = self.twin.data
        self.times.append(float(d.time))
        self.poses.append(np.hstack([d.xpos[self.bodies], d.xquat[self.bodies]]))
        magnets = self.twin.magnets
        for k, foot in enumerate(FEET):
            self._series(f"magnets/{foot}/gap_mm", obs.feet[k].gap_m * 1000.0)
            self._series(f"magnets/{foot}/force_n", magnets.force_n[k])
            self._series(f"magnets/{foot}/mode", _MODE_VALUE[command.magnet_modes[k]])
        for j, q in enumerate(obs.joint_pos_rad):
            self._series(f"joints/joint{j + 1}_rad", q)

    def _series(self, name: str, value: float) -> None:
        self.series.setdefault(name, []).append(float(value) if np.isfinite(value) else np.nan)

    def log_frame(self, frame: DepthFrame) -> None:
        rec = self.rec
        rec.set_time("sim_time", duration=frame.stamp_s)
        fx, fy, cx, cy = frame.intrinsics
        h, w = frame.depth_m.shape
        rec.log(
            "world/robot/front_foot/camera",
            rr.Transform3D(
                translation=frame.camera_to_base[:3, 3], mat3x3=frame.camera_to_base[:3, :3]
            ),
        )
        rec.log(
            "world/robot/front_foot/camera",
            rr.Pinhole(
                focal_length=[fx, fy],
                principal_point=[cx, cy],
                width=w,
                height=h,
                camera_xyz=rr.ViewCoordinates.RDF,
            ),
        )
        depth_mm = np.round(frame.depth_m * 1000.0).astype(np.uint16)
        rec.log("world/robot/front_foot/camera", rr.DepthImage(depth_mm, meter=1000.0))

    def log_event(self, time_s: float, text: str, level: str = "INFO") -> None:
        self.rec.set_time("sim_time", duration=time_s)
        self.rec.log("events", rr.TextLog(text, level=level))

    # --------------------------------------------------------------- finish
    def close(self) -> Path:
        """Send the buffered columns, flush and move the file into place."""
        rec = self.rec
        if self.times:
            times = rr.TimeColumn("sim_time", duration=np.asarray(self.times))
            poses = np.asarray(self.poses)
            for i, body in enumerate(self.bodies):
                rec.send_columns(
                    f"world/robot/{self._body_path(body)}",
                    indexes=[times],
                    columns=rr.Transform3D.columns(
                        translation=poses[:, i, :3], quaternion=_quat_xyzw(poses[:, i, 3:])
                    ),
                )
            for name, values in self.series.items():
                rec.send_columns(
                    f"plots/{name}",
                    indexes=[times],
                    columns=rr.Scalars.columns(scalars=np.asarray(values)),
                )
        rec.flush()
        rec.disconnect()
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(self.tmp, 0o666 & ~umask)
        os.replace(self.tmp, self.path)
        return self.path

    def abort(self) -> None:
        try:
            self.rec.disconnect()
        finally:
            self.tmp.unlink(missing_ok=True)
