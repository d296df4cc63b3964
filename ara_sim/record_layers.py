"""The robot software's results as recording layers: perception on a frame, navigation once.

`LayerLogger` is the half of `ara_sim.record.Recorder` that takes the plain result objects of
`perception/` and `planners/` and logs them; it never runs an algorithm except to rebuild the
exact cloud a decision saw (pass-through, Eq. 3.3 and the voxel grid, from perception itself).

Perception results (robot base frame = front-foot frame) are logged under `world/perception`,
whose transform is the front foot's world pose when they are logged: they stay where the robot
saw them. Navigation results (the base frame at spawn, z = 0 on the steel) are logged under
`world/navigation`, placed by `set_navigation_frame` (default: the front foot's pose when the
recorder was made). Lengths in metres; series values 0/1 for the switching inputs.
"""

from __future__ import annotations

import functools
import time

import numpy as np
import rerun as rr

from perception.area import FOOT_W_L_M, foot_rectangles
from perception.boundary import from_plane_2d
from perception.cloud import PointCloud, pass_through, to_robot, voxel_downsample
from perception.switching import SwitchConfig

PERCEPTION, NAVIGATION = "world/perception", "world/navigation"
LIFT_M = 0.004  # navigation layers float this far above the steel so they stay visible
_PALETTE = np.array(
    [
        [31, 119, 180],
        [255, 127, 14],
        [44, 160, 44],
        [214, 39, 40],
        [148, 103, 189],
        [140, 86, 75],
        [227, 119, 194],
        [188, 189, 34],
        [23, 190, 207],
        [127, 127, 127],
    ],
    np.uint8,
)


def timed(method):
    """Add the wall time [s] spent in `method` to the instance's `elapsed_s`."""

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        start = time.perf_counter()
        try:
            return method(self, *args, **kwargs)
        finally:
            self.elapsed_s += time.perf_counter() - start

    return wrapper


def palette(k: np.ndarray | int) -> np.ndarray:
    """Distinct RGB colours for integer labels (cycling through ten)."""
    return _PALETTE[np.asarray(k) % len(_PALETTE)]


def _strips(corners: np.ndarray) -> list[np.ndarray]:
    """Closed outlines (K, n, 3) -> a list of (n + 1, 3) strips."""
    return [np.vstack([c, c[:1]]) for c in corners]


def _lifted(xy: np.ndarray) -> np.ndarray:
    xy = np.asarray(xy, float).reshape(-1, 2)
    return np.column_stack([xy, np.full(len(xy), LIFT_M)])


def _transform(pose: np.ndarray) -> rr.Transform3D:
    return rr.Transform3D(translation=pose[:3, 3], mat3x3=pose[:3, :3])


class LayerLogger:
    """Logs perception and navigation results on the `sim_time` timeline of `rec`."""

    def __init__(self, rec: rr.RecordingStream, twin):
        self.rec = rec
        self.twin = twin
        self.elapsed_s = getattr(self, "elapsed_s", 0.0)
        self.sparse: dict[str, tuple[list[float], list[float]]] = {}
        self.set_navigation_frame(self._front_foot_pose())

    def _front_foot_pose(self) -> np.ndarray:
        pos, rot = self.twin.foot_pose(0)
        pose = np.eye(4)
        pose[:3, :3], pose[:3, 3] = rot, pos
        return pose

    def _at(self, time_s: float | None) -> float:
        t = float(self.twin.data.time if time_s is None else time_s)
        self.rec.set_time("sim_time", duration=t)
        return t

    # ------------------------------------------------------------------ perception
    @timed
    def log_perception(
        self,
        decision,
        *,
        frame=None,
        cloud_robot=None,
        config: SwitchConfig | None = None,
        foot=FOOT_W_L_M,
        time_s: float | None = None,
    ) -> None:
        """A `SwitchDecision` with the cloud it was made from: either the camera `frame` (as
        `decide_from_camera` saw it) or the robot-frame `cloud_robot` (as `switching_decision`
        saw it). Logs the used cloud, planes (inliers coloured by plane), Algorithm 1's boundary
        points, the thesis's candidate foot rectangles, the chosen one and S_pa/S_am/S_hc/S."""
        cfg = config or SwitchConfig()
        t = self._at(time_s if time_s is not None or frame is None else frame.stamp_s)
        rec = self.rec
        rec.log(PERCEPTION, _transform(self._front_foot_pose()))
        if frame is not None:
            cam = pass_through(
                PointCloud.from_array(frame.points_camera_m, "camera"), 2, *cfg.depth_range_m
            )
            cloud = to_robot(cam, frame.camera_to_base)
        else:
            cloud = PointCloud.from_array(
                np.empty((0, 3)) if cloud_robot is None else cloud_robot, "robot"
            )
        used = voxel_downsample(cloud, cfg.voxel_m).points if len(cloud) else np.empty((0, 3))
        rec.log(f"{PERCEPTION}/cloud", rr.Points3D(used, colors=[160, 160, 160], radii=0.0015))
        pts, colors = [], []
        if len(used) == decision.n_points_used:
            for k, plane in enumerate(decision.planes):
                pts.append(used[plane.inliers])
                colors.append(np.repeat(palette(k)[None], len(plane.inliers), 0))
        rec.log(
            f"{PERCEPTION}/planes",
            rr.Points3D(
                np.vstack(pts) if pts else np.empty((0, 3)),
                colors=np.vstack(colors) if colors else None,
                radii=0.002,
            ),
        )
        rec.log(
            f"{PERCEPTION}/boundary",
            rr.Points3D(
                np.asarray(decision.boundary_points).reshape(-1, 3),
                colors=[255, 40, 40],
                radii=0.003,
            ),
        )
        candidates, chosen = self._foot_rectangles(decision, foot, cfg.area.margin_m)
        rec.log(
            f"{PERCEPTION}/foot/candidates",
            rr.LineStrips3D(candidates, colors=[250, 200, 40], radii=0.0008),
        )
        rec.log(
            f"{PERCEPTION}/foot/chosen", rr.LineStrips3D(chosen, colors=[40, 220, 80], radii=0.002)
        )
        for name, value in (
            ("S_pa", decision.plane_available),
            ("S_am", decision.area_available),
            ("S_hc", decision.height_ok),
            ("S", decision.S),
        ):
            times, values = self.sparse.setdefault(f"switching/{name}", ([], []))
            times.append(t)
            values.append(float(value))

    @staticmethod
    def _foot_rectangles(decision, foot, margin_m: float):
        """Thesis candidates (N_i inwards towards the plane's centroid) and the chosen foot."""
        if decision.target_plane is None or decision.area is None:
            return [], []
        plane = decision.planes[decision.target_plane]
        w, l = float(foot[0]), float(foot[1])

        def lift(corners: np.ndarray) -> list[np.ndarray]:
            flat = from_plane_2d(corners.reshape(-1, 2), plane.centroid, plane.normal)
            return _strips(flat.reshape(len(corners), 4, 3) + plane.normal * 0.001)

        nearest = np.asarray(decision.area.nearest_boundary_xy).reshape(-1, 2)
        norm = np.linalg.norm(nearest, axis=1)
        ok = norm > 1e-9
        candidates = []
        if ok.any():
            ex = -nearest[ok] / norm[ok, None]
            centres = nearest[ok] + ex * (l / 2 + margin_m)
            candidates = lift(foot_rectangles(centres, np.arctan2(ex[:, 1], ex[:, 0]), w, l))
        place = decision.area.placement
        chosen = (
            []
            if place is None
            else lift(
                foot_rectangles(np.asarray(place.centre_xy)[None], np.array([place.yaw_rad]), w, l)
            )
        )
        return candidates, chosen

    # ------------------------------------------------------------------ navigation
    @timed
    def set_navigation_frame(self, base_to_world: np.ndarray, time_s: float | None = None):
        """Where navigation results live: the 4 x 4 pose of their frame in the world."""
        self._at(time_s)
        self.rec.log(NAVIGATION, _transform(np.asarray(base_to_world, float)))

    @timed
    def log_structure_cloud(self, points: np.ndarray, time_s: float | None = None) -> None:
        """The structure cloud (N, 3) navigation works on."""
        self._at(time_s)
        self.rec.log(
            f"{NAVIGATION}/structure_cloud",
            rr.Points3D(np.asarray(points).reshape(-1, 3), colors=[150, 150, 150], radii=0.002),
        )

    @timed
    def log_segmentation(self, segmentation, time_s: float | None = None) -> None:
        """Algorithm 3's clusters, every point coloured by its cluster, labelled bar/cross."""
        self._at(time_s)
        clusters = list(getattr(segmentation, "clusters", segmentation))
        path = f"{NAVIGATION}/segmentation"
        self.rec.log(
            path,
            rr.AnnotationContext(
                [
                    rr.AnnotationInfo(
                        id=int(c.id),
                        label=f"{c.kind} {c.id}",
                        color=tuple(int(v) for v in palette(int(c.id))),
                    )
                    for c in clusters
                ]
            ),
        )
        pts = [_lifted(c.points_xy) for c in clusters]
        ids = [np.full(len(p), int(c.id)) for p, c in zip(pts, clusters, strict=True)]
        self.rec.log(
            path,
            rr.Points3D(
                np.vstack(pts) if pts else np.empty((0, 3)),
                class_ids=np.concatenate(ids) if ids else None,
                radii=0.003,
            ),
        )
        self.rec.log(
            f"{path}/centroids",
            rr.Points3D(
                _lifted([c.centroid_xy for c in clusters]) + [0, 0, LIFT_M],
                class_ids=[int(c.id) for c in clusters],
                radii=0.008,
                show_labels=True,
            ),
        )

    @timed
    def log_graph(self, structure_graph, time_s: float | None = None) -> None:
        """Algorithm 4's graph: labelled nodes ("id kind") and its edges."""
        self._at(time_s)
        g = getattr(structure_graph, "graph", structure_graph)
        nodes = list(g.nodes(data=True))
        self.rec.log(
            f"{NAVIGATION}/graph/nodes",
            rr.Points3D(
                _lifted([d["pos"] for _, d in nodes]) + [0, 0, 2 * LIFT_M],
                labels=[f"{n} {d.get('kind', '')}".strip() for n, d in nodes],
                colors=[20, 20, 220],
                radii=0.01,
                show_labels=True,
            ),
        )
        pos = {n: np.asarray(d["pos"], float) for n, d in nodes}
        edges = [_lifted([pos[a], pos[b]]) + [0, 0, 2 * LIFT_M] for a, b in g.edges()]
        self.rec.log(
            f"{NAVIGATION}/graph/edges", rr.LineStrips3D(edges, colors=[60, 60, 240], radii=0.003)
        )

    @timed
    def log_route(self, route, structure_graph, time_s: float | None = None) -> None:
        """Algorithm 5's walk through the graph's node positions, steps numbered 1, 2, ...;
        deadhead steps (repeats) drawn grey."""
        self._at(time_s)
        g = getattr(structure_graph, "graph", structure_graph)
        steps = list(route.steps)
        pos = {n: np.asarray(d["pos"], float) for n, d in g.nodes(data=True)}
        strips = [_lifted([pos[s.u], pos[s.v]]) + [0, 0, 3 * LIFT_M] for s in steps]
        colors = [[150, 150, 150] if s.deadhead else [230, 30, 160] for s in steps]
        self.rec.log(
            f"{NAVIGATION}/route",
            rr.LineStrips3D(
                strips,
                colors=colors,
                radii=0.005,
                labels=[str(k + 1) for k in range(len(steps))],
                show_labels=True,
            ),
        )

    @timed
    def log_rrt_paths(self, paths, time_s: float | None = None) -> None:
        """RRT wheel paths (each with `poses` (k, 3) = x, y, yaw): their (x, y) traces."""
        self._at(time_s)
        strips = [
            _lifted(np.asarray(p.poses)[:, :2]) + [0, 0, 4 * LIFT_M] for p in paths if p is not None
        ]
        self.rec.log(
            f"{NAVIGATION}/rrt",
            rr.LineStrips3D(strips, colors=palette(np.arange(len(strips))), radii=0.003),
        )

    def _send_sparse_series(self) -> None:
        for name, (times, values) in self.sparse.items():
            self.rec.send_columns(
                f"plots/{name}",
                indexes=[rr.TimeColumn("sim_time", duration=np.asarray(times))],
                columns=rr.Scalars.columns(scalars=np.asarray(values)),
            )
