"""`ara-sim perceive`: one JSON object on good input, one line and exit 2 on bad input."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from shapely.geometry import box

from perception.cloud import PointCloud, save_cloud
from tests.perception.segmentation_truth import scene_cloud
from tests.perception.synthetic import Surface, camera_to_base, render, sample_polygon


def _run(*args: str, cwd=None) -> subprocess.CompletedProcess:
    """The command in this process (as the console script calls it), captured."""
    import contextlib
    import io
    import os

    from ara_sim.cli import main

    out, err = io.StringIO(), io.StringIO()
    here = os.getcwd()
    try:
        if cwd is not None:
            os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(["perceive", *args])
            except SystemExit as exc:  # argparse usage errors
                code = int(exc.code or 0)
    finally:
        os.chdir(here)
    return subprocess.CompletedProcess(args, code, out.getvalue(), err.getvalue())


def test_console_script_exit_codes(tmp_path):
    """The real process: exit 2 and one line on a bad file, exit 0 on a good one."""
    bad = subprocess.run(
        [sys.executable, "-m", "ara_sim.cli", "perceive", str(tmp_path / "none.ply"), "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode == 2 and bad.stdout == "" and bad.stderr.count("\n") == 1
    pts = sample_polygon(box(0, -0.3, 1.0, 0.3), 0.0, np.random.default_rng(0), spacing_m=0.01)
    save_cloud(PointCloud(pts, "robot"), tmp_path / "plate.npy")
    good = subprocess.run(
        [sys.executable, "-m", "ara_sim.cli", "perceive", str(tmp_path / "plate.npy"), "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert good.returncode == 0, good.stderr
    assert json.loads(good.stdout)["switch"]["plane_available"]


@pytest.fixture(scope="module")
def structure_file(tmp_path_factory):
    truth, poly, _ = scene_cloud("t", 4)
    pts = sample_polygon(poly, 0.0, np.random.default_rng(0), spacing_m=0.01)
    path = tmp_path_factory.mktemp("clouds") / "t.ply"
    save_cloud(PointCloud(pts, "robot"), path)
    return path, truth


def test_structure_cloud_json(structure_file):
    path, truth = structure_file
    res = _run(str(path), "--json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert res.stdout.count("\n") == 1
    plane = out["planes"][0]
    assert abs(abs(plane["normal"][2]) - 1) < 1e-4 and abs(plane["offset"]) < 0.002
    sw = out["switch"]
    assert set(sw) >= {"plane_available", "area_available", "height_ok", "S", "foot_pose"}
    assert sw["S"] and len(sw["foot_pose"]["orientation"]) == 3
    seg = out["segmentation"]
    assert len(seg["bars"]) == len(truth.bars)
    assert len(seg["cross_areas"]) == len(truth.cross_areas)
    if "graph" in out and out["graph"] is not None:
        nodes = {n["id"] for n in out["graph"]["nodes"]}
        assert out["route"]["order"][0] in nodes and out["route"]["length"] > 0


def test_route_endpoints_override(structure_file):
    path, _ = structure_file
    first = json.loads(_run(str(path), "--json").stdout)
    if first.get("graph") is None:
        pytest.skip("planners give no graph here")
    nodes = [n["id"] for n in first["graph"]["nodes"]]
    res = _run(str(path), "--json", "--start", str(nodes[-1]), "--end", str(nodes[0]))
    out = json.loads(res.stdout)
    assert out["route"]["order"][0] == nodes[-1] and out["route"]["order"][-1] == nodes[0]


def test_camera_frame_with_transform(tmp_path):
    T = camera_to_base()
    pts = render([Surface(box(-0.5, -0.3, 1.5, 0.3), -0.07)], T, np.random.default_rng(0))
    save_cloud(PointCloud(pts), tmp_path / "f.pcd")
    np.save(tmp_path / "T.npy", T)
    res = _run(
        str(tmp_path / "f.pcd"),
        "--frame",
        "camera",
        "--camera-to-base",
        str(tmp_path / "T.npy"),
        "--json",
    )
    assert res.returncode == 0, res.stderr
    sw = json.loads(res.stdout)["switch"]
    assert not sw["height_ok"] and not sw["S"] and abs(sw["plane_height_m"] + 0.07) < 0.005


def _bad_files(tmp_path):
    files = {}
    np.save(tmp_path / "empty.npy", np.zeros((0, 3)))
    files["empty"] = tmp_path / "empty.npy"
    np.save(tmp_path / "nan.npy", np.full((50, 3), np.nan))
    files["nan"] = tmp_path / "nan.npy"
    np.save(tmp_path / "two.npy", np.zeros((2, 3)))
    files["two points"] = tmp_path / "two.npy"
    np.save(tmp_path / "line.npy", np.c_[np.arange(20.0), np.zeros(20), np.zeros(20)])
    files["collinear"] = tmp_path / "line.npy"
    np.save(tmp_path / "flat.npy", np.zeros((20, 2)))
    files["wrong shape"] = tmp_path / "flat.npy"
    good = tmp_path / "good.ply"
    save_cloud(PointCloud(np.random.default_rng(0).normal(size=(300, 3))), good)
    raw = good.read_bytes()
    (tmp_path / "cut.ply").write_bytes(raw[: len(raw) // 2])
    files["truncated"] = tmp_path / "cut.ply"
    (tmp_path / "junk.pcd").write_bytes(b"\x00\x13garbage" * 40)
    files["garbage"] = tmp_path / "junk.pcd"
    files["missing"] = tmp_path / "missing.ply"
    huge = np.random.default_rng(1).uniform(-1e30, 1e30, (2000, 3))  # not metres of a scene
    np.save(tmp_path / "huge.npy", huge)
    files["huge"] = tmp_path / "huge.npy"
    (tmp_path / "a_dir.ply").mkdir()
    files["directory"] = tmp_path / "a_dir.ply"
    # a 2 m x 1.6 m plate saved in millimetres: rasters of the outline would need 60 GB
    plate = np.random.default_rng(2).uniform([0, -800, 0], [2000, 800, 0], (10_000, 3))
    np.save(tmp_path / "mm.npy", plate.astype(np.int32))
    files["millimetres"] = tmp_path / "mm.npy"
    return files


def test_a_transform_that_is_not_numbers_is_one_line(tmp_path):
    save_cloud(PointCloud(np.random.default_rng(0).normal(size=(300, 3))), tmp_path / "f.pcd")
    np.save(tmp_path / "T.npy", np.array(["x"] * 16))
    res = _run(
        str(tmp_path / "f.pcd"), "--frame", "camera", "--camera-to-base", str(tmp_path / "T.npy")
    )
    assert res.returncode == 2 and res.stdout == "" and res.stderr.count("\n") == 1, res.stderr
    assert "T.npy" in res.stderr


def test_bad_input_one_line_exit_2_no_output(tmp_path):
    for name, path in _bad_files(tmp_path).items():
        before = sorted(p.name for p in tmp_path.iterdir())
        res = _run(str(path), "--json", cwd=tmp_path)
        assert res.returncode == 2, (name, res.returncode, res.stderr)
        assert res.stdout == "", name
        assert res.stderr.count("\n") == 1 and "error" in res.stderr, (name, res.stderr)
        assert sorted(p.name for p in tmp_path.iterdir()) == before, name


@pytest.mark.parametrize(
    "args",
    [
        ["--foot", "0", "0.2"],
        ["--foot", "-1", "1"],
        ["--frame", "world"],
        ["--seed", "-3"],
        ["--start", "99999"],
        ["--foot", "1e308", "1e308"],
        ["--foot", "nan", "0.2"],
    ],
)
def test_bad_options(structure_file, args):
    path, _ = structure_file
    res = _run(str(path), "--json", *args)
    assert res.returncode == 2 and res.stdout == "" and res.stderr.count("\n") == 1
