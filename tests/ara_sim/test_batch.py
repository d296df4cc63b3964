"""Batches: Wilson interval, seeds, failed trials, resume after an interruption, bad input."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from scipy.stats import binomtest

from ara_sim import ConfigError
from ara_sim.batch import (
    BatchConfig,
    TrialStore,
    comparable,
    run_batch,
    run_trial,
    summarize,
    trial_seed,
    wilson_interval,
)
from ara_sim.cli import main
from ara_sim.scenarios import _REGISTRY, Scenario, register

ENV = {**os.environ, "PYTHONHASHSEED": "0"}
ENV.pop("ARA_SIM_DEBUG", None)


def cli(*args, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "ara_sim", *args],
        capture_output=True,
        text=True,
        env=ENV,
        timeout=300,
        **kw,
    )


def assert_one_line_error(capsys, *args) -> None:
    """In-process `ara-sim ARGS`: non-zero exit, one line on stderr, nothing on stdout."""
    try:
        code = main(list(args))
    except SystemExit as exc:  # argparse usage errors
        code = exc.code
    out, err = capsys.readouterr()
    assert code == 2
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err and out == ""


@pytest.mark.parametrize(
    "k, n", [(0, 1), (1, 1), (0, 20), (19, 20), (20, 20), (97, 200), (3, 7), (500, 1000)]
)
def test_wilson_interval_matches_scipy(k, n):
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    low, high = wilson_interval(k, n)
    assert low == pytest.approx(ci.low, abs=1e-12)
    assert high == pytest.approx(ci.high, abs=1e-12)


def test_trial_seeds_are_the_seed_sequence_children():
    children = np.random.SeedSequence(42).spawn(5)
    expected = [int(c.generate_state(1, np.uint32)[0] >> 1) for c in children]
    assert [trial_seed(42, i) for i in range(5)] == expected
    assert len({trial_seed(0, i) for i in range(1000)}) == 1000


def _raising(options):
    if options.seed % 2:
        raise RuntimeError(f"boom {options.seed}")
    return {"success": True, "falls": 0, "refused": 1, "sim_time_s": 1.0, "wall_time_s": 0.1}


def test_a_trial_that_raises_is_a_failed_trial_with_its_reason(monkeypatch):
    monkeypatch.setitem(_REGISTRY, "test-raising", None)
    register("test-raising", "raises on odd seeds")(_raising)
    bad = run_trial("test-raising", 3, 7)
    assert bad["success"] is False and bad["seed"] == 7 and bad["index"] == 3
    assert bad["failure_reason"] == "RuntimeError: boom 7"
    good = run_trial("test-raising", 0, 4)
    trials = [bad, good, {**bad, "index": 5, "seed": 9, "falls": 2}]
    summary = summarize(BatchConfig("test-raising", 3), trials)
    assert summary["trials"] == 3 and summary["successes"] == 1
    assert summary["failed_seeds"] == [7, 9]  # index order
    assert summary["falls"] == 2 and summary["refused"] == 1 and summary["errors"] == 2
    assert summary["failure_reasons"] == {"RuntimeError: boom 7": 2}
    assert (summary["wilson_low"], summary["wilson_high"]) == wilson_interval(1, 3)


def test_comparable_drops_only_machine_timings():
    trial = {
        "seed": 1,
        "sim_time_s": 2.0,
        "wall_time_s": 3.0,
        "timings": {"ik_ms": 1.0, "jump_wall_s": 2.0, "n": 4},
    }
    assert comparable(trial) == {"seed": 1, "sim_time_s": 2.0, "timings": {"n": 4}}


def test_ray_engine_without_ray_is_one_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(ConfigError, match="needs Ray"):
        run_batch(BatchConfig("drive-wall", 1, engine="ray"))


def _lines(path):
    return path.read_text().splitlines(keepends=True)


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_interrupted_batch_resumes_to_exactly_n_trials(tmp_path):
    out = tmp_path / "b"
    first = cli(
        "batch", "drive-wall", "--trials", "1", "--workers", "1", "--out", str(out), "--json"
    )
    assert first.returncode == 0, first.stderr
    assert (out / "summary.json").exists()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "ara_sim",
            "batch",
            "drive-wall",
            "--trials",
            "5",
            "--workers",
            "1",
            "--out",
            str(out),
            "--json",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
        # Ctrl-C as at a terminal: a test run started in the background by a shell without job
        # control inherits SIGINT ignored, and Python then keeps it ignored
        preexec_fn=_default_sigint,
    )
    deadline = time.monotonic() + 120
    while len(_lines(out / "trials.jsonl")) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    stdout, _ = proc.communicate(timeout=120)
    assert proc.returncode != 0 and stdout == ""
    assert not (out / "summary.json").exists()  # no stale or half-written summary
    assert not list(out.glob(".*.part"))
    before = _lines(out / "trials.jsonl")
    assert 2 <= len(before) < 5
    with (out / "trials.jsonl").open("a") as f:
        f.write('{"index": 3, "seed": 5}\n')  # a whole line, but not a finished trial
    with (out / "trials.jsonl").open("ab") as f:
        f.write(b'{"index": 2, "reason": "\xff"}\n')  # a damaged line, not UTF-8
        f.write(b'{"index": 4, "success": tr')  # a line cut short by a kill
    again = cli(
        "batch", "drive-wall", "--trials", "5", "--workers", "2", "--out", str(out), "--json"
    )
    assert again.returncode == 0, again.stderr
    summary = json.loads(again.stdout)
    after = _lines(out / "trials.jsonl")
    assert summary["trials"] == 5 and summary["resumed"] == len(before)
    assert after[: len(before)] == before  # finished trials kept, not rerun
    indices = [json.loads(line)["index"] for line in after]
    assert sorted(indices) == list(range(5))  # exactly N, none twice
    seeds = {json.loads(line)["index"]: json.loads(line)["seed"] for line in after}
    assert seeds == {i: trial_seed(0, i) for i in range(5)}
    assert json.loads((out / "summary.json").read_text()) == summary


def test_local_and_ray_batches_give_identical_trials(tmp_path):
    pytest.importorskip("ray", reason="Ray (extra 'distributed') is not installed")
    results = {}
    for engine in ("local", "ray"):
        out = tmp_path / engine
        proc = cli(
            "batch",
            "drive-wall",
            "--trials",
            "4",
            "--workers",
            "2",
            "--seed",
            "11",
            "--engine",
            engine,
            "--out",
            str(out),
            "--json",
        )
        assert proc.returncode == 0, proc.stderr
        trials = [json.loads(line) for line in _lines(out / "trials.jsonl")]
        results[engine] = sorted((comparable(t) for t in trials), key=lambda t: t["index"])
    assert [t["seed"] for t in results["local"]] == [trial_seed(11, i) for i in range(4)]
    assert results["local"] == results["ray"]


@pytest.mark.parametrize(
    "args",
    [
        ("--trials", "0"),
        ("--trials", "-3"),
        ("--trials", "2", "--workers", "0"),
        ("--trials", "2", "--engine", "ray", "--address", "127.0.0.1:1"),
        ("--trials", "2", "--engine", "ray", "--address", "nonsense"),
        ("--trials", "2", "--address", "127.0.0.1:6379"),
        ("--trials", "2", "--backend", "usb"),
        ("--trials", "100000000000"),
        ("--trials", "10", "--workers", "500"),
        ("--trials", "2", "--fault", "no-such-fault"),
    ],
)
def test_bad_batch_input_is_one_line(capsys, args):
    assert_one_line_error(capsys, "batch", "drive-wall", *args)


def test_unknown_scenario_and_bad_out_are_one_line(capsys, tmp_path):
    assert_one_line_error(capsys, "batch", "no-such-scenario", "--trials", "2")
    afile = tmp_path / "file"
    afile.write_text("x")
    assert_one_line_error(capsys, "batch", "drive-wall", "--trials", "1", "--out", str(afile))
    busy = tmp_path / "busy"
    holder = TrialStore(busy, BatchConfig("drive-wall", 1))  # a batch still writing there
    assert_one_line_error(capsys, "batch", "drive-wall", "--trials", "1", "--out", str(busy))
    del holder
    other = tmp_path / "other"
    other.mkdir()
    (other / "batch.json").write_text(json.dumps({"scenario": "drive-wall", "seed": 5}))
    assert_one_line_error(capsys, "batch", "drive-wall", "--trials", "1", "--out", str(other))


def test_out_of_one_backend_or_fault_set_refuses_another(capsys, tmp_path):
    """A directory holds one batch: the same scenario and seed on another backend or with other
    faults are other trials, never mixed in (and a directory from before these options was a
    plain in-process batch)."""
    out = tmp_path / "b"
    TrialStore(out, BatchConfig("drive-wall", 1, backend="serial"))._lock.close()
    meta = json.loads((out / "batch.json").read_text())
    assert meta == {"scenario": "drive-wall", "seed": 0, "backend": "serial", "faults": []}
    assert_one_line_error(capsys, "batch", "drive-wall", "--trials", "1", "--out", str(out))
    TrialStore(out, BatchConfig("drive-wall", 1, backend="serial"))._lock.close()  # same: fine
    faulty = ("batch", "drive-wall", "--trials", "1", "--backend", "serial", "--out", str(out))
    assert_one_line_error(capsys, *faulty, "--fault", "weak-magnet")
    old = tmp_path / "old"
    old.mkdir()
    (old / "batch.json").write_text(json.dumps({"scenario": "drive-wall", "seed": 0}))
    TrialStore(old, BatchConfig("drive-wall", 1, backend="sim"))._lock.close()
    with pytest.raises(ConfigError, match="on sim"):
        TrialStore(old, BatchConfig("drive-wall", 1, faults=("weak-magnet",)))


def test_trials_run_with_the_batch_backend_and_faults(monkeypatch):
    seen = []

    def record(options):
        seen.append((options.seed, options.backend, options.faults))
        return {"success": True}

    monkeypatch.setitem(_REGISTRY, "test-options", Scenario("test-options", "records", record))
    trial = run_trial("test-options", 2, 11, backend="serial", faults=("weak-magnet",))
    assert seen == [(11, "serial", ("weak-magnet",))]
    assert trial["success"] and trial["index"] == 2
    config = BatchConfig("test-options", 1, backend="serial", faults=("weak-magnet",))
    summary = summarize(config, [trial])
    assert summary["backend"] == "serial" and summary["faults"] == ["weak-magnet"]
