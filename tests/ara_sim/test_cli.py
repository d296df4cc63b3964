"""The command line as a user meets it: one JSON object, or one error line and a non-zero exit."""

import json
import os
import subprocess
import sys
from pathlib import Path

import mujoco
import pytest

ENV = {**os.environ, "PYTHONHASHSEED": "0"}
ENV.pop("ARA_SIM_DEBUG", None)


def cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "ara_sim", *args],
        capture_output=True,
        text=True,
        env=ENV,
        cwd=cwd,
        timeout=300,
    )


def assert_one_line_error(proc: subprocess.CompletedProcess) -> None:
    """Bad input: exit 2 with one line, not an internal error (exit 1) nor a traceback."""
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr and "internal error" not in proc.stderr
    assert proc.stdout == ""


def test_help_explains_every_command():
    proc = cli("--help")
    assert proc.returncode == 0
    for command in ("scenarios", "scene", "run", "bench"):
        assert command in proc.stdout


def test_scenarios_lists_drive_wall():
    proc = cli("scenarios", "--json")
    assert proc.returncode == 0
    names = [s["name"] for s in json.loads(proc.stdout)["scenarios"]]
    assert "drive-wall" in names


def test_run_drive_wall_succeeds_and_records(tmp_path):
    record = tmp_path / "dw.rrd"
    proc = cli("run", "drive-wall", "--seed", "1", "--record", str(record), "--json")
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    for key in ("success", "falls", "sim_time_s", "wall_time_s"):
        assert key in result
    assert result["success"] is True and result["falls"] == 0
    assert abs(result["distance_m"] - 0.5) < 0.02
    assert record.stat().st_size > 0
    assert not list(tmp_path.glob(".*.part"))  # nothing half-written left behind
    verify = subprocess.run(
        [str(Path(sys.executable).parent / "rerun"), "rrd", "verify", str(record)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert verify.returncode == 0, verify.stderr


def test_scene_writes_a_world_that_compiles_on_its_own(tmp_path):
    out = tmp_path / "k.xml"
    proc = cli("scene", "k", "--seed", "4", "-o", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.body("ara/front_foot").id > 0
    truth = json.loads(out.with_suffix(".truth.json").read_text())
    assert truth["shape"] == "k" and truth["graph"]["edges"]


@pytest.mark.parametrize(
    "args",
    [
        ("run", "no-such-scenario"),
        ("run", "drive-wall", "--seed", "-3"),
        ("run", "drive-wall", "--seed", "abc"),
        ("run", "drive-wall", "--record", "out.txt"),
        # a scenario refuses what it cannot do rather than ignore it
        ("run", "drive-wall", "--fault", "weak-magnet"),
        ("run", "link-loss", "--backend", "sim"),
        ("run", "link-loss", "--fault", "depth-noise-x3"),
        ("run", "link-loss", "--record", "{tmp}/x.rrd"),
        ("scene", "hexagon", "-o", "{tmp}/x.xml"),
        ("scene", "k", "--width", "3.0", "-o", "{tmp}/x.xml"),
        ("scene", "k", "--thickness", "-1", "-o", "{tmp}/x.xml"),
        ("scene", "wall", "--width", "0.3", "-o", "{tmp}/x.xml"),
        ("scene", "k", "-o", "{tmp}/missing/dir/x.xml"),
        ("scene", "k", "-o", "{tmp}/x.txt"),
        ("bench", "nonsense"),
        ("frobnicate",),
    ],
)
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, args):
    args = tuple(a.replace("{tmp}", str(tmp_path)) for a in args)
    proc = cli(*args, cwd=tmp_path)
    assert_one_line_error(proc)
    assert list(tmp_path.rglob("*")) == []


def test_unwritable_output_path(tmp_path):
    # Root can write into any directory, so use places nobody can create files in.
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    for target in (blocker / "x.xml", Path("/proc/ara-sim-test.xml")):
        proc = cli("scene", "k", "-o", str(target))
        assert_one_line_error(proc)
        assert not target.exists()
    proc = cli("run", "drive-wall", "--record", "/proc/ara-sim-test.rrd")
    assert_one_line_error(proc)


def test_record_into_a_file_that_is_a_directory(tmp_path):
    target = tmp_path / "rec.rrd"
    target.mkdir()
    proc = cli("run", "drive-wall", "--record", str(target))
    assert_one_line_error(proc)


def test_link_check_on_a_missing_port_is_one_line():
    proc = cli(
        "link-check",
        "--arduino",
        "/dev/ara-sim-no-such-port",
        "--dynamixel",
        "/dev/ara-sim-no-such-bus",
    )
    assert_one_line_error(proc)


def test_link_check_takes_a_port_that_starts_with_a_dash():
    """Its arguments are parsed once: `--arduino=-x` is a port named -x (which does not open),
    not a second parse's usage message."""
    proc = cli("link-check", "--arduino=-x", "--connect-timeout", "0.2")
    assert_one_line_error(proc)
    assert "expected one argument" not in proc.stderr
