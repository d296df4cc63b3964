"""Rerun recordings of a run (`--record F.rrd`), on a `sim_time` timeline.

Logged once (static): the scene's geoms and each robot body's visual geoms (`record_scene`).
Per control tick, buffered and sent as columns at the end (cheap): each robot body's transform,
magnet gaps, forces and modes, joint angles (`plots/...`). Heavy layers only on camera frames, at
most `frame_rate_hz` of them: the depth image with its pinhole; and whenever the robot software
hands over a result: the perception cloud, planes (inliers coloured), Algorithm 1's boundary
points, candidate and chosen foot rectangles, the switching inputs S_pa, S_am, S_hc and S
(`world/perception/...`, `plots/switching/...`), and the navigation layers: segmentation clusters
coloured by label, the structure graph with node labels, the route in walking order and RRT
paths (`world/navigation/...`). Safety events and state transitions go to text logs
(`events/safety`, `events/state`). A default blueprint shows a 3D view, the depth view and the
time series. The file is written to a temporary name beside the target and renamed only when the
run finishes, so an interrupted run leaves no half file. The rerun-sdk version is stored in the
recording's properties. Time spent inside the recorder is summed in `elapsed_s` [s].

A scenario calls: `log_tick(obs, command)` every control tick and `log_frame(frame)` on camera
ticks (`runner.run_loop` does both); `log_perception(decision, frame=frame)` after each
switching decision; `set_navigation_frame(pose)`, `log_structure_cloud(points)`,
`log_segmentation(seg)`, `log_graph(graph)`, `log_route(route, graph)`, `log_rrt_paths(paths)`
after planning; `log_transition(t, old, new)` and `log_safety(events)`; then `close()`, or
`abort()` on an error.
"""

from __future__ import annotations

import os
import tempfile
import time
import uuid
from pathlib import Path

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ara_sim import OutputError
from ara_sim.outputs import check_writable
from ara_sim.record_layers import LayerLogger, timed
from ara_sim.record_scene import body_path, log_static_geometry, quat_xyzw
from controllers.hardware import FEET, Command, DepthFrame, MagnetMode, Observation
from scenes.world import ROBOT_PREFIX

CAMERA = "world/robot/front_foot/camera"
_MODE_VALUE = {MagnetMode.RELEASED: 0.0, MagnetMode.UNTOUCHED: 1.0, MagnetMode.TOUCHED: 2.0}


def default_blueprint() -> rrb.Blueprint:
    """3D view of the world beside the depth view, the time series and the event log."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(name="3D", origin="world"),
            rrb.Vertical(
                rrb.Spatial2DView(name="depth", origin=CAMERA),
                rrb.TimeSeriesView(name="time series", origin="plots"),
                rrb.TextLogView(name="events", origin="events"),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


class Recorder(LayerLogger):
    """Writes one run to an .rrd file.

    frame_rate_hz: at most this many depth frames per second of sim time are logged (the size
    budget: a 640 x 480 frame is about 130 kB compressed, so 60 s at 2 Hz is about 16 MB).
    """

    def __init__(
        self,
        path: str | os.PathLike,
        twin,
        name: str = "ara-sim",
        seed: int = 0,
        frame_rate_hz: float = 2.0,
    ):
        self.elapsed_s = 0.0
        start = time.perf_counter()
        self.path = check_writable(path)
        try:
            fd, tmp = tempfile.mkstemp(
                prefix=f".{self.path.name}.", suffix=".part", dir=self.path.parent
            )
        except OSError as exc:
            raise OutputError(
                f"cannot write a recording next to {self.path}: {exc.strerror}"
            ) from exc
        os.close(fd)
        self.tmp = Path(tmp)
        try:
            self._open(twin, name, seed, frame_rate_hz)
        except BaseException:
            self.tmp.unlink(missing_ok=True)  # nothing half-written is left next to the target
            raise
        self.elapsed_s = time.perf_counter() - start  # all of __init__, once

    def _open(self, twin, name: str, seed: int, frame_rate_hz: float) -> None:
        self.twin = twin
        self.frame_period_s = 1.0 / frame_rate_hz if frame_rate_hz > 0 else 0.0
        self._last_frame_s = -np.inf
        self.frames = 0  # depth frames logged
        # one id per recording: the viewer merges recordings that share one (a run of the same
        # seed on another backend, with faults or from another commit is a different recording)
        self.rec = rr.RecordingStream("ara-sim", recording_id=str(uuid.uuid4()))
        self.rec.save(str(self.tmp), default_blueprint=default_blueprint())
        self.rec.send_recording_name(f"{name} seed {seed}")
        self.rec.send_property(
            "ara_sim",
            rr.AnyValues(
                rerun_sdk=rr.__version__, scenario=name, seed=seed, mujoco=mujoco.__version__
            ),
        )
        m = twin.model
        self.bodies = [b for b in range(m.nbody) if m.body(b).name.startswith(ROBOT_PREFIX)]
        self.times: list[float] = []
        self.poses: list[np.ndarray] = []  # (nbodies, 7): xyz + wxyz
        self.series: dict[str, list[float]] = {}
        log_static_geometry(self.rec, m)
        super().__init__(self.rec, twin)

    # --------------------------------------------------------------- per tick
    @timed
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

    @timed
    def log_frame(self, frame: DepthFrame) -> bool:
        """Log a depth frame with its pinhole, unless one was logged less than a frame period
        ago (or it has no image); returns whether it was logged."""
        if frame.depth_m is None or frame.stamp_s - self._last_frame_s < self.frame_period_s - 1e-9:
            return False
        self._last_frame_s = frame.stamp_s
        self.frames += 1
        rec = self.rec
        rec.set_time("sim_time", duration=frame.stamp_s)
        fx, fy, cx, cy = frame.intrinsics
        h, w = frame.depth_m.shape
        rec.log(
            CAMERA,
            rr.Transform3D(
                translation=frame.camera_to_base[:3, 3], mat3x3=frame.camera_to_base[:3, :3]
            ),
        )
        rec.log(
            CAMERA,
            rr.Pinhole(
                focal_length=[fx, fy],
                principal_point=[cx, cy],
                width=w,
                height=h,
                camera_xyz=rr.ViewCoordinates.RDF,
            ),
        )
        depth_mm = np.round(frame.depth_m * 1000.0).astype(np.uint16)
        rec.log(CAMERA, rr.DepthImage(depth_mm, meter=1000.0))
        return True

    @timed
    def log_event(
        self, time_s: float, text: str, level: str = "INFO", entity: str = "events"
    ) -> None:
        self.rec.set_time("sim_time", duration=time_s)
        self.rec.log(entity, rr.TextLog(text, level=level))

    def log_safety(self, events) -> None:
        """Safety events (each with `time_s`, `kind`, `detail`) as warnings in `events/safety`."""
        for event in events:
            detail = f": {event.detail}" if event.detail else ""
            self.log_event(event.time_s, f"{event.kind}{detail}", "WARN", "events/safety")

    def log_transition(self, time_s: float, old, new, detail: str = "") -> None:
        """A state-machine transition `old -> new` (enums or strings) in `events/state`."""
        names = [getattr(s, "name", s) for s in (old, new)]
        text = f"{names[0]} -> {names[1]}" + (f": {detail}" if detail else "")
        self.log_event(time_s, text, "INFO", "events/state")

    # --------------------------------------------------------------- finish
    @timed
    def close(self) -> Path:
        """Send the buffered columns, flush and move the file into place. The recorder's own
        wall time up to here is stored in the recording's `recorder` property (`elapsed_s`)."""
        self._close_start = time.perf_counter()
        rec = self.rec
        if self.times:
            times = rr.TimeColumn("sim_time", duration=np.asarray(self.times))
            poses = np.asarray(self.poses)
            for i, body in enumerate(self.bodies):
                rec.send_columns(
                    f"world/robot/{body_path(self.twin.model, body)}",
                    indexes=[times],
                    columns=rr.Transform3D.columns(
                        translation=poses[:, i, :3], quaternion=quat_xyzw(poses[:, i, 3:])
                    ),
                )
            for name, values in self.series.items():
                rec.send_columns(
                    f"plots/{name}",
                    indexes=[times],
                    columns=rr.Scalars.columns(scalars=np.asarray(values)),
                )
        self._send_sparse_series()
        rec.send_property(
            "recorder",
            rr.AnyValues(
                elapsed_s=self.elapsed_s + (time.perf_counter() - self._close_start),
                ticks=len(self.times),
                frames=self.frames,
            ),
        )
        rec.flush()
        rec.disconnect()
        umask = os.umask(0)
        os.umask(umask)
        try:
            os.chmod(self.tmp, 0o666 & ~umask)
            os.replace(self.tmp, self.path)
        except OSError as exc:
            self.tmp.unlink(missing_ok=True)
            raise OutputError(f"cannot write the recording {self.path}: {exc.strerror}") from exc
        return self.path

    def abort(self) -> None:
        try:
            self.rec.disconnect()
        finally:
            self.tmp.unlink(missing_ok=True)
