"""Recordings: every layer of a run on the K scene, read back from the file; budget; bad paths."""

import subprocess
import sys
from collections import defaultdict
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from ara_sim import OutputError
from ara_sim.backends import make_backend
from ara_sim.camera import DepthCamera, structure_cloud
from ara_sim.cli import main
from ara_sim.record import Recorder
from ara_sim.sim_backend import SimConfig
from ara_sim.twin import Twin
from controllers.hardware import Command
from perception.boundary import outline_polygon
from perception.segmentation import segment
from perception.switching import decide_from_camera
from planners.free_space import FreeSpace
from planners.graph import build_graph
from planners.route import inspection_route
from planners.rrt import RRTParams, plan_member
from scenes.catalog import build_scene

RERUN = Path(sys.executable).parent / "rerun"

# the recording's contract: entity path -> archetype logged there
LAYERS = {
    "world/scene/ground": "Boxes3D",
    "world/robot/front_foot": "Transform3D",
    "world/robot/front_foot/camera": "DepthImage",
    "world/perception/cloud": "Points3D",
    "world/perception/planes": "Points3D",
    "world/perception/boundary": "Points3D",
    "world/perception/foot/candidates": "LineStrips3D",
    "world/perception/foot/chosen": "LineStrips3D",
    "world/navigation/segmentation": "Points3D",
    "world/navigation/graph/nodes": "Points3D",
    "world/navigation/graph/edges": "LineStrips3D",
    "world/navigation/route": "LineStrips3D",
    "world/navigation/rrt": "LineStrips3D",
    "plots/magnets/front/gap_mm": "Scalars",
    "plots/magnets/rear/force_n": "Scalars",
    "plots/magnets/front/mode": "Scalars",
    "plots/switching/S_pa": "Scalars",
    "plots/switching/S_am": "Scalars",
    "plots/switching/S_hc": "Scalars",
    "plots/switching/S": "Scalars",
    "plots/joints/joint3_rad": "Scalars",
    "events/safety": "TextLog",
    "events/state": "TextLog",
}


def read_rrd(path: Path, kind: str = "recordings") -> dict:
    """(entity path, 'Archetype:field') -> every row's value, from the file itself."""
    reader = RrdReader(path)
    store = getattr(reader, kind)()[0]
    out: dict = defaultdict(list)
    for chunk in reader.stream(store=store):
        batch = chunk.to_record_batch()
        indexes = {"rerun.controls.RowId", *chunk.timeline_names}
        for name in batch.schema.names:
            if name not in indexes:
                out[(str(chunk.entity_path).lstrip("/"), name)].extend(
                    batch.column(name).to_pylist()
                )
    return out


class _Event:
    def __init__(self, time_s, kind, detail=""):
        self.time_s, self.kind, self.detail = time_s, kind, detail


@pytest.fixture(scope="module")
def k_recording(tmp_path_factory):
    """A K-scene run through every layer: physics ticks with the camera, then perception on its
    frame and navigation (segmentation, graph, route, RRT) on the scene's structure cloud."""
    path = tmp_path_factory.mktemp("rec") / "k.rrd"
    spec = build_scene("k", 0)
    backend = make_backend("sim", spec, SimConfig(seed=0, camera=True, camera_rate_hz=4.0))
    backend.activate()
    rec = Recorder(path, backend.twin, "inspect-k", 0)
    obs, frame, logged = backend.read(), None, 0
    while obs.time_s < 1.2:
        command = Command()
        backend.write(command)
        rec.log_tick(obs, command)
        if obs.depth is not None:
            logged += rec.log_frame(obs.depth)
            frame = obs.depth
        obs = backend.read()
    backend.deactivate()
    backend.close()
    decision = decide_from_camera(frame.points_camera_m, frame.camera_to_base)
    rec.log_perception(decision, frame=frame)
    cloud = structure_cloud(spec, seed=0, voxel_m=0.025)
    xy = cloud[cloud[:, 2] > -0.5 * spec.truth.params["thickness_m"], :2]
    seg = segment(xy, seed=0)
    graph = build_graph(seg, outline_polygon(xy, cell_m=0.025, close_cells=2))
    pos = graph.positions()
    route = inspection_route(
        graph, graph.nearest_node(np.zeros(2)), graph.farthest_node(np.zeros(2))
    )
    free = FreeSpace(outline_polygon(xy, cell_m=0.025, close_cells=2))
    paths = [plan_member(free, pos[s.u], pos[s.v], RRTParams(seed=0)) for s in route.steps[:2]]
    rec.log_structure_cloud(cloud)
    rec.log_segmentation(seg)
    rec.log_graph(graph)
    rec.log_route(route, graph)
    rec.log_rrt_paths(paths)
    rec.log_transition(1.0, "MOBILE", "STOPPING", "target reached")
    rec.log_safety([_Event(1.1, "wheels_outside_mobile", "front left")])
    rec.close()
    return dict(
        path=path,
        decision=decision,
        seg=seg,
        graph=graph,
        route=route,
        paths=paths,
        logged=logged,
        data=read_rrd(path),
    )


def _recording_verifies_and_holds_every_layer(k_recording):
    verify = subprocess.run(
        [str(RERUN), "rrd", "verify", str(k_recording["path"])],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert verify.returncode == 0, verify.stderr
    data = k_recording["data"]
    present = {(entity, column.split(":")[0]) for entity, column in data}
    missing = [(e, a) for e, a in LAYERS.items() if (e, a) not in present]
    assert not missing
    assert data[("__properties/ara_sim", "rerun_sdk")] in ([rr.__version__], [[rr.__version__]])


def _points(data, entity, archetype="Points3D"):
    rows = data[(entity, f"{archetype}:positions")]
    return np.asarray(rows[-1], float).reshape(-1, 3)


def _perception_layers_hold_the_decision(k_recording):
    data, decision = k_recording["data"], k_recording["decision"]
    assert decision.S  # the K scene's first bar lies in front of the camera
    planes = _points(data, "world/perception/planes")
    assert len(planes) == sum(len(p.inliers) for p in decision.planes)
    plane = decision.planes[decision.target_plane]
    assert np.abs(planes @ plane.normal - plane.offset_m).max() < 0.03
    assert len(_points(data, "world/perception/boundary")) == len(decision.boundary_points)
    chosen = data[("world/perception/foot/chosen", "LineStrips3D:strips")][-1]
    corners = np.asarray(chosen[0], float)[:4]
    # the chosen rectangle's centre is perception's own foot pose (1 mm lift along the normal)
    assert np.linalg.norm(corners.mean(axis=0) - decision.foot_pose.position) < 2e-3
    edges = np.linalg.norm(np.diff(np.asarray(chosen[0], float), axis=0), axis=1)
    assert sorted(np.round(edges, 4)) == sorted(np.round([0.21, 0.19, 0.21, 0.19], 4))
    n_candidates = len(data[("world/perception/foot/candidates", "LineStrips3D:strips")][-1])
    assert n_candidates == len(decision.area.nearest_boundary_xy)
    assert data[("plots/switching/S", "Scalars:scalars")] in ([1.0], [[1.0]])


def _navigation_layers_hold_the_plans(k_recording):
    data, seg, graph, route = (k_recording[k] for k in ("data", "seg", "graph", "route"))
    ids = data[("world/navigation/segmentation", "Points3D:class_ids")][-1]
    assert len(ids) == sum(len(c.points_xy) for c in seg.clusters)
    assert set(ids) == {c.id for c in seg.clusters}
    labels = data[("world/navigation/graph/nodes", "Points3D:labels")][-1]
    assert sorted(int(s.split()[0]) for s in labels) == sorted(graph.graph.nodes)
    assert (
        len(data[("world/navigation/graph/edges", "LineStrips3D:strips")][-1])
        == graph.graph.number_of_edges()
    )
    steps = data[("world/navigation/route", "LineStrips3D:strips")][-1]
    assert len(steps) == len(route.steps)
    pos = graph.positions()
    walked = [np.asarray(s, float)[0, :2] for s in steps] + [np.asarray(steps[-1], float)[1, :2]]
    np.testing.assert_allclose(walked, [pos[n] for n in route.order], atol=1e-9)
    rrt = data[("world/navigation/rrt", "LineStrips3D:strips")][-1]
    assert len(rrt) == sum(p is not None for p in k_recording["paths"])


def _depth_frames_follow_the_frame_rate_and_events_are_text(k_recording):
    data = k_recording["data"]
    frames = data[("world/robot/front_foot/camera", "DepthImage:buffer")]
    assert len(frames) == k_recording["logged"] == 3  # 4 Hz camera, 2 Hz recording, 1.2 s
    assert data[("__properties/recorder", "frames")] in ([3], [[3]])
    ticks = len(data[("plots/joints/joint1_rad", "Scalars:scalars")])
    assert data[("__properties/recorder", "ticks")] in ([ticks], [[ticks]])
    texts = data[("events/state", "TextLog:text")] + data[("events/safety", "TextLog:text")]
    flat = [t[0] if isinstance(t, list) else t for t in texts]
    assert "MOBILE -> STOPPING: target reached" in flat
    assert "wheels_outside_mobile: front left" in flat


def _default_blueprint_has_3d_depth_and_time_series_views(k_recording):
    blueprint = read_rrd(k_recording["path"], "blueprints")
    kinds = {
        v[0] if isinstance(v, list) else v
        for (_, col), rows in blueprint.items()
        if col.endswith("class_identifier")
        for v in rows
    }
    assert {"3D", "2D", "TimeSeries"} <= kinds


def test_k_recording_holds_every_layer(k_recording):
    """One recording (built once: it costs seconds) checked layer by layer."""
    _recording_verifies_and_holds_every_layer(k_recording)
    _perception_layers_hold_the_decision(k_recording)
    _navigation_layers_hold_the_plans(k_recording)
    _depth_frames_follow_the_frame_rate_and_events_are_text(k_recording)
    _default_blueprint_has_3d_depth_and_time_series_views(k_recording)


def test_inspect_k_recording_holds_every_layer(tmp_path):
    """The issue's check on the real scenario, once `inspect-k` is registered."""
    from ara_sim.scenarios import all_scenarios

    if "inspect-k" not in all_scenarios():
        pytest.skip(
            "scenario inspect-k is not registered yet (the K-scene test above covers "
            "the layers from real perception and planner outputs)"
        )
    path = tmp_path / "inspect-k.rrd"
    assert main(["run", "inspect-k", "--seed", "0", "--record", str(path), "--json"]) == 0
    verify = subprocess.run(
        [str(RERUN), "rrd", "verify", str(path)], capture_output=True, text=True, timeout=120
    )
    assert verify.returncode == 0, verify.stderr
    data = read_rrd(path)
    present = {(entity, column.split(":")[0]) for entity, column in data}
    # a run without safety events has nothing to log there
    wanted = {e: a for e, a in LAYERS.items() if e != "events/safety"}
    assert [(e, a) for e, a in wanted.items() if (e, a) not in present] == []
    assert path.stat().st_size <= 50e6


def test_sixty_seconds_stay_within_fifty_megabytes(tmp_path):
    """60 s of 50 Hz ticks, a frame every 0.5 s (a dozen rendered noisy frames in turn),
    perception every 6 s."""
    twin = Twin(build_scene("k", 1))
    camera = DepthCamera(twin, seed=1)
    rendered = [camera.render() for _ in range(12)]
    camera.close()
    path = tmp_path / "long.rrd"
    rec = Recorder(path, twin, "budget", 1)
    backend_obs = _still_observation()
    frame = None
    for tick in range(3000):
        twin.data.time = tick * 0.02
        rec.log_tick(backend_obs, Command())
        if tick % 25 == 0:
            frame = replace(rendered[(tick // 25) % 12], stamp_s=twin.data.time)
            rec.log_frame(frame)
        if tick % 300 == 0:
            rec.log_perception(
                decide_from_camera(frame.points_camera_m, frame.camera_to_base), frame=frame
            )
    rec.close()
    assert path.stat().st_size <= 50e6
    assert len(read_rrd(path)[("world/robot/front_foot/camera", "DepthImage:buffer")]) == 120


def _still_observation():
    from controllers.hardware import FootState, MagnetMode, Observation

    foot = FootState(
        MagnetMode.UNTOUCHED,
        0.001,
        0.0,
        (0.0, 0.0),
        (0.0, 0.0),
        (1.0, 0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0),
        (0.0, 0.0, 9.81),
    )
    return Observation(0.0, (0.0,) * 6, (0.0,) * 6, (foot, foot))


def test_unwritable_recording_paths_are_one_line(tmp_path, capsys):
    a_dir = tmp_path / "dir.rrd"
    a_dir.mkdir()
    for bad in (tmp_path / "missing" / "x.rrd", a_dir):
        with pytest.raises(OutputError):
            Recorder(bad, Twin(build_scene("k", 0)))
        code = main(["run", "drive-wall", "--record", str(bad)])
        out, err = capsys.readouterr()
        assert code == 2 and out == "" and len(err.strip().splitlines()) == 1


def test_abort_leaves_nothing_behind(tmp_path):
    rec = Recorder(tmp_path / "a.rrd", Twin(build_scene("k", 0)))
    rec.abort()
    assert list(tmp_path.iterdir()) == []


def test_a_recorder_that_fails_to_open_leaves_nothing_behind(tmp_path):
    class NotATwin:  # the scene's geometry cannot be logged: __init__ fails after the temp file
        model = None

    with pytest.raises(AttributeError):
        Recorder(tmp_path / "a.rrd", NotATwin())
    assert list(tmp_path.iterdir()) == []


def test_two_recordings_of_the_same_run_have_their_own_ids(tmp_path):
    """The viewer merges recordings that share an id: a run on another backend or with faults,
    same scenario and seed, must not land on the first one's timeline."""
    ids = []
    for k in range(2):
        rec = Recorder(tmp_path / f"{k}.rrd", Twin(build_scene("k", 0)), "inspect-k", 0)
        rec.close()
        ids.append(RrdReader(tmp_path / f"{k}.rrd").recordings()[0].recording_id)
    assert ids[0] != ids[1]


def test_each_tick_is_stamped_with_the_time_its_values_were_read(tmp_path):
    """The joint series at sim time t holds the joint angle read at t (the recorder logs a tick
    before the write steps the twin, not one control period late)."""
    from ara_sim.runner import run_loop

    class Swing:
        done = False
        wants_depth = False

        def __init__(self):
            self.seen: dict[float, float] = {}

        def update(self, obs):
            self.seen[round(obs.time_s, 9)] = obs.joint_pos_rad[0]
            self.done = obs.time_s >= 0.3
            return Command(joint_target_rad=(0.4, 0.0, 0.0, 0.0, 0.0, 0.0))

    backend = make_backend("sim", build_scene("k", 0), SimConfig(seed=0, camera=False))
    backend.activate()
    swing = Swing()
    rec = Recorder(tmp_path / "t.rrd", backend.twin, "swing", 0)
    run_loop(backend, swing, 1.0, recorder=rec)
    backend.deactivate()
    backend.close()
    rec.close()
    reader = RrdReader(tmp_path / "t.rrd")
    logged = {}
    for chunk in reader.stream(store=reader.recordings()[0]):
        if str(chunk.entity_path).lstrip("/") != "plots/joints/joint1_rad":
            continue
        batch = chunk.to_record_batch()
        times = batch.column("sim_time").to_pylist()
        values = batch.column(next(n for n in batch.schema.names if "Scalars" in n)).to_pylist()
        for t, v in zip(times, values, strict=True):
            seconds = t.total_seconds() if hasattr(t, "total_seconds") else t * 1e-9
            logged[round(seconds, 9)] = np.ravel(v)[0]
    assert len(logged) == len(swing.seen) > 10
    assert max(swing.seen.values()) > 0.01  # the joint moved: a late stamp would show
    for t, q in swing.seen.items():
        assert logged[t] == pytest.approx(q, abs=1e-12)
