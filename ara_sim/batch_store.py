"""The `--out` directory of a batch: its meta, its finished trials and its summary.

`batch.json` (scenario, seed, backend and faults) is written first and checked on every later run;
`trials.jsonl` gets one JSON line per finished trial, appended and synced as trials finish;
`summary.json` is written whole at the end. On load a line cut short by an interruption (or a
repeat of an index) is dropped and the file rewritten without it. A lock on `.lock` keeps a
second batch from writing the same directory at once.
"""

from __future__ import annotations

import fcntl
import json
import os
from pathlib import Path

from ara_sim import ConfigError, OutputError
from ara_sim.outputs import atomic_path, write_text_atomic

TRIALS_FILE, SUMMARY_FILE, META_FILE = "trials.jsonl", "summary.json", "batch.json"
DEFAULT_OPTIONS = {"backend": "sim", "faults": []}


def _describe(meta: dict) -> str:
    text = f"{meta.get('scenario')!r} seed {meta.get('seed')} on {meta.get('backend')}"
    return text + (f" with faults {', '.join(meta['faults'])}" if meta.get("faults") else "")


class TrialStore:
    """The `--out` directory: meta, finished trials (appended), summary (written whole)."""

    def __init__(self, directory: str | os.PathLike, config):
        """`config` has the batch's `scenario`, `seed` and `options` (a `batch.BatchConfig`)."""
        self.dir = Path(directory)
        if self.dir.exists() and not self.dir.is_dir():
            raise OutputError(f"--out {self.dir} exists and is not a directory")
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"cannot create --out {self.dir}: {exc.strerror}") from exc
        if not os.access(self.dir, os.W_OK):
            raise OutputError(f"cannot write --out {self.dir}: directory is not writable")
        self._lock = (self.dir / ".lock").open("a")
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise OutputError(f"another batch is writing --out {self.dir}") from None
        meta = {"scenario": config.scenario, "seed": config.seed, **config.options}
        meta_path = self.dir / META_FILE
        if meta_path.exists():
            try:
                old = json.loads(meta_path.read_text())
            except (OSError, ValueError) as exc:
                raise OutputError(f"{meta_path} is unreadable: {exc}") from exc
            if not isinstance(old, dict):
                raise OutputError(f"{meta_path} is not a batch's meta (a JSON object)")
            old = {**DEFAULT_OPTIONS, **old}  # written before batches had these options
            if {k: old.get(k) for k in meta} != meta:
                raise ConfigError(
                    f"--out {self.dir} holds a batch of {_describe(old)}, not {_describe(meta)}"
                )
        else:
            write_text_atomic(meta_path, json.dumps(meta) + "\n")
        self.path = self.dir / TRIALS_FILE
        self.finished = self._load()

    def _load(self) -> dict[int, dict]:
        """Finished trials by index; a cut-short, unreadable or incomplete line is dropped (and
        its trial run again)."""
        if not self.path.exists():
            return {}
        done: dict[int, dict] = {}
        kept = []
        try:
            lines = self.path.read_bytes().splitlines(keepends=True)
        except OSError as exc:
            raise OutputError(f"cannot read {self.path}: {exc.strerror}") from None
        for raw in lines:
            try:
                line = raw.decode("utf-8")
                trial = json.loads(line) if line.endswith("\n") else None
            except (UnicodeDecodeError, ValueError):
                trial = None
            if (
                isinstance(trial, dict)
                and isinstance(trial.get("index"), int)
                and isinstance(trial.get("success"), bool)
            ):
                if trial["index"] not in done:
                    done[trial["index"]] = trial
                    kept.append(line)
        with atomic_path(self.path) as tmp:  # rewrite without the dropped lines
            tmp.write_text("".join(kept))
        return done

    def append(self, trial: dict) -> None:
        with self.path.open("a") as f:
            f.write(json.dumps(trial) + "\n")
            f.flush()
            os.fsync(f.fileno())
        self.finished[trial["index"]] = trial

    def stale_summary(self) -> None:
        (self.dir / SUMMARY_FILE).unlink(missing_ok=True)

    def write_summary(self, summary: dict) -> Path:
        return write_text_atomic(self.dir / SUMMARY_FILE, json.dumps(summary, indent=2) + "\n")
