"""`ara-sim report DIR -o OUT`: a Markdown summary and PNG plots of batch results.

DIR is a batch `--out` directory (it holds `trials.jsonl`) or a directory whose subdirectories
are (searched recursively); trials are grouped by scenario, backend and faults (each batch's
`batch.json`), a trial counted once however many copies of its batch DIR holds. The summary is
recomputed from the trial lines themselves (`batch.summarize`), so an unfinished batch is
reported as far as it got.
OUT (a directory) receives `report.md` and the plots: success rate with Wilson 95 % intervals
per scenario, failure reasons, and, when the trial results carry them, jump durations [s] and
perception and IK timings [ms]. Every file is written whole or not at all.
"""

from __future__ import annotations

import io
import json
import math
import re
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ara_sim import ConfigError, OutputError
from ara_sim.batch import BatchConfig, summarize
from ara_sim.batch_store import META_FILE, SUMMARY_FILE, TRIALS_FILE
from ara_sim.outputs import atomic_path, write_text_atomic

JUMP_DURATION = re.compile(r"jump.*(duration|time)[^.]*_s$")
TIMING = {
    "perception": re.compile(r"(perception|perceive|switching)[^.]*_ms"),
    "IK": re.compile(r"(^|[._])ik(_[^.]*)?_ms"),
}


def _cell(text: str) -> str:
    """`text` as one Markdown table cell: a failure reason can hold an exception's `|` or
    newlines, which would split the row."""
    return " ".join(str(text).split()).replace("|", r"\|")


def _is_trial(trial) -> bool:
    return (
        isinstance(trial, dict)
        and all(
            isinstance(trial.get(k), int) and not isinstance(trial[k], bool)
            for k in ("index", "seed")
        )
        and isinstance(trial.get("success"), bool)
        and isinstance(trial.get("failure_reason"), str | None)
    )


def _read_json(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ConfigError(f"{path} is unreadable: {exc}") from None


def _batch_label(directory: Path, trials: list[dict]) -> str:
    """The row a batch's trials go to: the scenario, with its backend and faults when the batch
    had them (from its `batch.json`; a batch written before it kept them ran on sim, no faults)."""
    meta_path = directory / META_FILE
    meta = _read_json(meta_path) if meta_path.exists() else {}
    if not isinstance(meta, dict):
        raise ConfigError(f"{meta_path} is not a batch's meta (a JSON object)")
    scenario = meta.get("scenario") or trials[0].get("scenario") or directory.name
    label = str(scenario)
    if meta.get("backend") not in (None, "sim"):
        label += f" on {meta['backend']}"
    if meta.get("faults"):
        label += f" with {'+'.join(sorted(map(str, meta['faults'])))}"
    return label


def _trial_lines(path: Path) -> list[dict]:
    """The trials of one `trials.jsonl`. Only its last line may be cut short (an interrupted
    write, without its newline); any other line that is not a trial record is an error."""
    try:
        lines = path.read_bytes().splitlines(keepends=True)
    except OSError as exc:
        raise ConfigError(f"cannot read {path}: {exc.strerror}") from None
    trials = []
    for number, raw in enumerate(lines, 1):
        try:
            trial = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, ValueError):
            if number == len(lines) and not raw.endswith(b"\n"):
                continue  # the line an interruption cut short: its trial never finished
            raise ConfigError(
                f"{path}:{number}: not JSON (a damaged file: rerun the batch with the same "
                "--out and it runs that trial again)"
            ) from None
        if not _is_trial(trial):
            raise ConfigError(
                f"{path}:{number}: not a trial record (a JSON object with an integer "
                "'index' and 'seed', a true/false 'success' and a text 'failure_reason')"
            )
        trials.append(trial)
    return trials


def load_trials(directory: str | Path) -> tuple[dict[str, list[dict]], int]:
    """Every trial under `directory` by batch label (`_batch_label`), and how many repeated
    trials were left out (the same trial seed under the same label, e.g. a copied batch
    directory: counted once). A finished batch's lines beyond its summary's trial count (left
    from a larger earlier run in the same `--out`) are not its trials. Raises ConfigError when
    there is no trial."""
    root = Path(directory)
    if not root.is_dir():
        raise ConfigError(f"{root} is not a directory of batch results")
    by_label: dict[str, dict[int, dict]] = defaultdict(dict)
    repeated = 0
    files = sorted(root.rglob(TRIALS_FILE))
    for path in files:
        trials = _trial_lines(path)
        if not trials:
            continue
        summary_path = path.parent / SUMMARY_FILE
        if summary_path.exists():
            count = _read_json(summary_path)
            count = count.get("trials") if isinstance(count, dict) else None
            if isinstance(count, int):
                trials = [t for t in trials if t["index"] < count]
        label = _batch_label(path.parent, trials)
        for trial in trials:
            if trial["seed"] in by_label[label]:
                repeated += 1
            else:
                by_label[label][trial["seed"]] = trial
    if not any(by_label.values()):
        where = (
            f"{len(files)} {TRIALS_FILE} file(s) without trials" if files else f"no {TRIALS_FILE}"
        )
        raise ConfigError(
            f"{root} holds no batch results ({where}; make some with "
            "'ara-sim batch SCENARIO --trials N --out DIR')"
        )
    grouped = {name: list(t.values()) for name, t in sorted(by_label.items()) if t}
    return grouped, repeated


def collect(trial: dict, pattern: re.Pattern, prefix: str = "") -> list[float]:
    """Every number (or list of numbers) whose key path (`jumps.duration_s`, `ik_ms`, ...)
    matches `pattern`, at any depth of dicts and lists of dicts."""
    found: list[float] = []
    for key, value in trial.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict):
            found += collect(value, pattern, f"{path}.")
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            found += [x for v in value for x in collect(v, pattern, f"{path}.")]
        elif pattern.search(path):
            values = value if isinstance(value, list) else [value]
            found += [
                float(v)
                for v in values
                if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            ]
    return found


def _save(fig: Figure, path: Path) -> None:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    with atomic_path(path) as tmp:
        tmp.write_bytes(buf.getvalue())


def _success_plot(summaries: dict[str, dict], path: Path) -> None:
    names = list(summaries)
    rate = np.array([summaries[n]["success_rate"] for n in names])
    low = np.array([summaries[n]["wilson_low"] for n in names])
    high = np.array([summaries[n]["wilson_high"] for n in names])
    fig = Figure(figsize=(max(4.0, 1.2 * len(names) + 2), 3.5))
    ax = fig.subplots()
    x = np.arange(len(names))
    # a rate of 0 or 1 is its interval's end up to rounding: no negative error bar
    yerr = [np.maximum(rate - low, 0.0), np.maximum(high - rate, 0.0)]
    ax.errorbar(x, rate, yerr=yerr, fmt="o", capsize=6)
    ax.set_xticks(x, [f"{n}\n(n={summaries[n]['trials']})" for n in names])
    ax.set_ylim(min(0.0, float(low.min()) - 0.05), 1.02)
    ax.set_ylabel("success rate")
    ax.set_title("Success rate with Wilson 95 % intervals")
    ax.grid(axis="y", alpha=0.3)
    _save(fig, path)


def _reasons_plot(reasons: Counter, path: Path) -> None:
    top = reasons.most_common(15)[::-1]
    fig = Figure(figsize=(7.0, 0.4 * len(top) + 1.5))
    ax = fig.subplots()
    ax.barh(range(len(top)), [c for _, c in top])
    ax.set_yticks(range(len(top)), [r if len(r) < 60 else r[:57] + "..." for r, _ in top])
    ax.set_xlabel("failed trials")
    ax.set_title("Failure reasons")
    _save(fig, path)


def _distribution_section(data: dict, unit: str, title: str, png: Path) -> list[str]:
    """A report section with a stats table and a distribution plot; none without data."""
    if not data:
        return []
    _distribution_plot(data, unit, title, png)
    return ["", f"## {title}", "", *_stats_rows(data, unit), "", f"![{title.lower()}]({png.name})"]


def _distribution_plot(series: dict[str, list[float]], unit: str, title: str, path: Path) -> None:
    fig = Figure(figsize=(max(4.0, 1.3 * len(series) + 2), 3.5))
    ax = fig.subplots()
    ax.boxplot(list(series.values()), showfliers=True)
    ax.set_xticks(range(1, len(series) + 1), list(series))
    ax.set_ylabel(unit)
    ax.set_title(title)
    ax.grid(axis="y", alpha=0.3)
    _save(fig, path)


def _stats_rows(series: dict[str, list[float]], unit: str) -> list[str]:
    rows = [
        f"| series | n | median [{unit}] | p95 [{unit}] | max [{unit}] |",
        "| --- | ---: | ---: | ---: | ---: |",
    ]
    for name, v in series.items():
        rows.append(
            f"| {name} | {len(v)} | {np.median(v):.3g} | {np.percentile(v, 95):.3g} "
            f"| {np.max(v):.3g} |"
        )
    return rows


def build_report(directory: str | Path, out: str | Path) -> tuple[Path, list[str]]:
    """Write OUT/report.md and its PNGs; returns the Markdown file's path and the plots' names."""
    trials, repeated = load_trials(directory)
    out_dir = Path(out)
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputError(f"-o {out_dir} exists and is not a directory")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create -o {out_dir}: {exc.strerror}") from exc
    summaries = {name: summarize(BatchConfig(name, len(t)), t) for name, t in trials.items()}
    lines = [
        f"# Batch report: {Path(directory)}",
        "",
        "| scenario | trials | successes | success rate | Wilson 95 % | falls | refused "
        "| safety violations |",
        "| --- | ---: | ---: | ---: | --- | ---: | ---: | ---: |",
    ]
    for name, s in summaries.items():
        lines.append(
            f"| {_cell(name)} | {s['trials']} | {s['successes']} | {s['success_rate']:.1%} "
            f"| [{s['wilson_low']:.1%}, {s['wilson_high']:.1%}] | {s['falls']} "
            f"| {s['refused']} | {s.get('safety_violations', 0)} |"
        )
    unfinished = [
        str(p.parent.relative_to(directory)) if p.parent != Path(directory) else str(directory)
        for p in sorted(Path(directory).rglob(TRIALS_FILE))
        if not (p.parent / SUMMARY_FILE).exists()
    ]
    if repeated:
        lines += [
            "",
            f"{repeated} repeated trial(s) (the same seed under the same row) counted once.",
        ]
    if unfinished:
        lines += [
            "",
            f"Unfinished batches (no {SUMMARY_FILE}; reported as far as they got): "
            + ", ".join(unfinished),
        ]
    _success_plot(summaries, out_dir / "success_rate.png")
    lines += ["", "![success rate](success_rate.png)", "", "## Failures", ""]
    reasons = Counter(
        {f"{n}: {r}": c for n, s in summaries.items() for r, c in s["failure_reasons"].items()}
    )
    if reasons:
        _reasons_plot(reasons, out_dir / "failure_reasons.png")
        lines += ["| scenario: reason | trials |", "| --- | ---: |"]
        lines += [f"| {_cell(r)} | {c} |" for r, c in reasons.most_common()]
        lines += ["", "![failure reasons](failure_reasons.png)", ""]
        for name, s in summaries.items():
            if s["failed_seeds"]:
                seeds = ", ".join(str(x) for x in s["failed_seeds"][:50])
                lines.append(f"- {name} failed seeds: {seeds}")
    else:
        lines.append("No trial failed.")
    jumps = {
        n: v
        for n, t in trials.items()
        if (v := [x for tr in t for x in collect(tr, JUMP_DURATION)])
    }
    lines += _distribution_section(jumps, "s", "Jump durations", out_dir / "jump_durations.png")
    timings = {
        f"{n} {kind}": v
        for kind, pattern in TIMING.items()
        for n, t in trials.items()
        if (v := [x for tr in t for x in collect(tr, pattern)])
    }
    lines += _distribution_section(
        timings, "ms", "Perception and IK timings", out_dir / "timings.png"
    )
    plots = re.findall(r"\]\(([^)]+\.png)\)", "\n".join(lines))
    return write_text_atomic(out_dir / "report.md", "\n".join(lines) + "\n"), plots
