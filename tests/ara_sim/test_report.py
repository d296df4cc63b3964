"""Reports: numbers in the Markdown against an independent count, plots written, bad input."""

import json
import re

import matplotlib.image
import numpy as np
import pytest
from scipy.stats import binomtest

from ara_sim import ConfigError
from ara_sim.batch import run_trial
from ara_sim.cli import main
from ara_sim.report import build_report


def _write_trials(directory, trials):
    directory.mkdir(parents=True)
    (directory / "trials.jsonl").write_text("".join(json.dumps(t) + "\n" for t in trials))


def _jump_trials(n, failures):
    """`n` synthetic jump trials; `failures` of them fail, with two reasons in turn."""
    rng = np.random.default_rng(3)
    trials = []
    for i in range(n):
        ok = i >= failures
        trials.append(
            {
                "index": i,
                "seed": 1000 + i,
                "scenario": "jump-random",
                "success": ok,
                "falls": 0 if ok or i % 2 else 1,
                "refused": int(i % 5 == 0),
                "failure_reason": None if ok else ("no contact" if i % 2 else "slipped"),
                "jumps": [{"duration_s": float(d)} for d in rng.uniform(2.0, 4.0, 2)],
                "timings": {
                    "perception_ms": float(rng.uniform(50, 90)),
                    "ik_ms_median": float(rng.uniform(0.2, 0.9)),
                },
            }
        )
    return trials


def _table_row(markdown, scenario):
    row = next(ln for ln in markdown.splitlines() if ln.startswith(f"| {scenario} |"))
    return [c.strip() for c in row.strip("|").split("|")]


def test_report_counts_and_plots(tmp_path):
    jump = _jump_trials(40, failures=7)
    _write_trials(tmp_path / "runs" / "jump", jump)
    drive = [run_trial("drive-wall", i, 100 + i) for i in range(2)]  # real trial lines
    _write_trials(tmp_path / "runs" / "nested" / "drive", drive)
    (tmp_path / "runs" / "jump" / "trials.jsonl").open("a").write('{"index": 40, "se')
    path, plots = build_report(tmp_path / "runs", tmp_path / "out")
    md = path.read_text()

    cells = _table_row(md, "jump-random")
    assert cells[1:4] == ["40", "33", f"{33 / 40:.1%}"]  # the cut-short line is not a trial
    ci = binomtest(33, 40).proportion_ci(method="wilson")
    assert cells[4] == f"[{ci.low:.1%}, {ci.high:.1%}]"
    assert cells[5] == str(sum(t["falls"] for t in jump))
    assert cells[6] == str(sum(t["refused"] for t in jump))
    assert _table_row(md, "drive-wall")[1:3] == ["2", str(sum(t["success"] for t in drive))]
    assert "| jump-random: slipped | 4 |" in md and "| jump-random: no contact | 3 |" in md
    assert re.search(r"jump-random failed seeds: 1000, 1001, 1002", md)
    unfinished = next(ln for ln in md.splitlines() if ln.startswith("Unfinished batches"))
    assert unfinished.endswith(": jump, nested/drive")  # neither has a summary.json

    durations = [j["duration_s"] for t in jump for j in t["jumps"]]
    row = next(ln for ln in md.splitlines() if ln.startswith("| jump-random | 80 |"))
    assert f"{np.median(durations):.3g}" in row
    assert "| jump-random perception | 40 |" in md and "| jump-random IK | 40 |" in md
    assert set(plots) == {
        "success_rate.png",
        "failure_reasons.png",
        "jump_durations.png",
        "timings.png",
    }
    for name in plots:
        image = matplotlib.image.imread(tmp_path / "out" / name)
        assert image.ndim == 3 and min(image.shape[:2]) > 100
    assert not list((tmp_path / "out").glob(".*.part"))


def test_report_of_results_without_failures_or_timings_has_only_what_exists(tmp_path):
    trials = [t for t in _jump_trials(6, failures=0)]
    for t in trials:
        del t["jumps"], t["timings"]
    _write_trials(tmp_path / "one", trials)
    _, plots = build_report(tmp_path / "one", tmp_path / "out")
    assert plots == ["success_rate.png"]
    assert "No trial failed." in (tmp_path / "out" / "report.md").read_text()


def test_report_dir_without_results_is_one_line(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    _write_trials(tmp_path / "blank", [])
    afile = tmp_path / "afile"
    afile.write_text("x")
    _write_trials(tmp_path / "good", _jump_trials(2, 0))
    for args in (
        ["report", str(tmp_path / "empty"), "-o", str(tmp_path / "o1")],
        ["report", str(tmp_path / "blank"), "-o", str(tmp_path / "o2")],
        ["report", str(tmp_path / "missing"), "-o", str(tmp_path / "o3")],
        ["report", str(tmp_path / "good"), "-o", str(afile)],
    ):
        code = main(args)
        out, err = capsys.readouterr()
        assert code == 2 and out == "", args
        assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    with pytest.raises(ConfigError, match="no batch results"):
        build_report(tmp_path / "empty", tmp_path / "o4")


@pytest.mark.slow
def test_a_real_jump_trial_feeds_the_timing_sections(tmp_path):
    trial = run_trial("jump-perpendicular", 0, 3)
    assert trial["success"], trial
    assert 0.0 < trial["jump_duration_s"] <= trial["sim_time_s"]
    assert trial["perception_ms"] > 0.0 and trial["planning_ms"] > 0.0
    assert 0.0 < trial["ik_median_ms"] < 1000.0 * trial["wall_time_s"]
    _write_trials(tmp_path / "runs", [trial])
    path, plots = build_report(tmp_path / "runs", tmp_path / "out")
    md = path.read_text()
    assert f"| jump-perpendicular | 1 | {trial['jump_duration_s']:.3g} |" in md
    assert "| jump-perpendicular perception | 1 |" in md and "| jump-perpendicular IK | 1 |" in md
    assert {"jump_durations.png", "timings.png"} <= set(plots)


@pytest.mark.parametrize(
    "line",
    [
        {"index": 0, "seed": 1, "scenario": "x"},  # no success
        {"index": "0", "seed": 1, "success": True},  # index not an integer
        {"index": 0, "seed": 1, "success": "yes"},
        [1, 2, 3],
    ],
)
def test_a_line_that_is_not_a_trial_is_one_line_and_writes_nothing(tmp_path, capsys, line):
    runs = tmp_path / "runs"
    _write_trials(runs, [*_jump_trials(2, 0), line])
    code = main(["report", str(runs), "-o", str(tmp_path / "out")])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert "trials.jsonl:3" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def _batch(directory, trials, **meta):
    _write_trials(directory, trials)
    meta = {"scenario": "jump-random", "seed": 0, "backend": "sim", "faults": [], **meta}
    (directory / "batch.json").write_text(json.dumps(meta))


def test_batches_with_other_faults_or_backends_are_rows_of_their_own(tmp_path):
    _batch(tmp_path / "runs" / "plain", _jump_trials(10, failures=0))
    weak = _jump_trials(10, failures=10)
    _batch(tmp_path / "runs" / "weak", weak, faults=["weak-magnet", "depth-noise"])
    _batch(tmp_path / "runs" / "serial", _jump_trials(4, failures=1), backend="serial")
    md = build_report(tmp_path / "runs", tmp_path / "out")[0].read_text()
    assert _table_row(md, "jump-random")[1:3] == ["10", "10"]
    assert _table_row(md, "jump-random with depth-noise+weak-magnet")[1:3] == ["10", "0"]
    assert _table_row(md, "jump-random on serial")[1:3] == ["4", "3"]


def test_a_copied_batch_and_lines_beyond_a_finished_batch_count_once(tmp_path):
    trials = _jump_trials(6, failures=2)
    _batch(tmp_path / "runs" / "a", trials)
    _batch(tmp_path / "runs" / "b", trials)  # the same batch copied
    (tmp_path / "runs" / "b" / "summary.json").write_text(json.dumps({"trials": 6}))
    # rerun smaller in the same --out: the summary says 3; lines 3-5 are an earlier run's
    other = [{**t, "seed": 2000 + t["index"]} for t in _jump_trials(6, failures=0)]
    _batch(tmp_path / "runs" / "c", other, seed=7)
    (tmp_path / "runs" / "c" / "summary.json").write_text(json.dumps({"trials": 3}))
    md = build_report(tmp_path / "runs", tmp_path / "out")[0].read_text()
    # a and b are one batch of 6 (4 successes), c one of 3 (3)
    assert _table_row(md, "jump-random")[1:3] == ["9", "7"]
    assert "6 repeated trial(s)" in md


@pytest.mark.parametrize(
    "damage",
    [
        lambda text: text.replace('"seed": 1001', '"se', 1),  # a damaged line mid-file
        lambda text: text.replace('"slipped"', '"\xff"', 1).encode("latin-1"),  # not UTF-8
        lambda text: text.replace('"slipped"', '["slipped"]', 1),  # a reason that is a list
    ],
)
def test_a_damaged_trials_file_is_one_line_and_writes_nothing(tmp_path, capsys, damage):
    runs = tmp_path / "runs"
    _write_trials(runs, _jump_trials(4, failures=2))
    path = runs / "trials.jsonl"
    damaged = damage(path.read_text())
    path.write_bytes(damaged if isinstance(damaged, bytes) else damaged.encode())
    code = main(["report", str(runs), "-o", str(tmp_path / "out")])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1, err
    assert "trials.jsonl:" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_a_reason_with_pipes_and_newlines_stays_one_table_row(tmp_path):
    trials = _jump_trials(4, failures=1)
    trials[0]["failure_reason"] = "ValueError: boom | pipe\nnext line"
    _write_trials(tmp_path / "runs", trials)
    path, _ = build_report(tmp_path / "runs", tmp_path / "out")
    md = path.read_text()
    rows = [ln for ln in md.splitlines() if "boom" in ln]
    assert rows == [r"| jump-random: ValueError: boom \| pipe next line | 1 |"]
    unfinished = next(ln for ln in md.splitlines() if ln.startswith("Unfinished batches"))
    assert unfinished.endswith(f": {tmp_path / 'runs'}")  # the directory itself, not "."
