"""The catalogue of runs: run folders (written by the runner), or a report's results.csv, as tidy
DataFrames, for the report (:func:`load_runs`) and for ``ablate runs`` (:func:`runs_frame`,
:func:`select`).

A run folder is any directory under ``runs/`` holding ``summary.json``, ``metrics.csv`` or a
Hydra ``.hydra/`` folder; the last two catch runs killed before they wrote a summary. Nothing in
here raises on a bad run: problems end up in the ``status``/``error`` columns of
:func:`collect_status` so the report can list them. A run's numbers are used only when they
pass the runner's integrity checks (``ablate.runs.read_metrics``): a truncated, edited or
partial result is listed as ``malformed`` with the file named, never averaged.
"""

from __future__ import annotations

import difflib
import json
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from ablate.core.console import missing
from ablate.core.metrics import PGP_FRACTIONS, percent_columns

from ablate.runs.folder import RunFolderError, check_metrics, read_state
from ablate.runs.identity import benchmark_id, selected_choices
from ablate.runs.schema import LAUNCH_DIR, METRICS, METRICS_CSV, SHAPE_COLUMNS, SPLIT_LABELS, SPLITS, SUMMARY, Summary

__all__ = ["METRICS", "SPLITS", "SPLIT_LABELS", "load_runs", "read_results_csv", "canonical", "runs_frame", "select"]
# run_shapes: the rows the run's metrics.csv holds (one per test shape), so that a results.csv
# cut at a line boundary still shows which run lost rows.
# data_id: the benchmark's settings without paths (ablate.runs.identity.benchmark_id), so that runs
# on two variants of one data name are never pooled.
# cpu: the CPU a run was trained on (its summary's machine.cpu): on another kind of CPU a rerun
# of one setting and seed is another draw, not a copy (reports/notes.md).
CONFIG_COLUMNS = (
    "run_dir", "experiment", "budget", "data", "data_id", "builder_version", "data_seed",
    "seed", "config_hash", "git_commit", "cpu", "finished", "run_shapes",
)
# Columns a results.csv written before they existed lacks: read as empty.
ADDED_COLUMNS = ("cpu",)
RESULT_COLUMNS = (*CONFIG_COLUMNS, *SHAPE_COLUMNS)
STATUS_COLUMNS = (*CONFIG_COLUMNS, "status", "error")
# Between the config and the shape columns, a results frame holds one text column per recorded
# group choice (``weighting``: its option) and per setting (``selection.k``: its value as JSON):
# what a table selects runs by (ablate.runs.identity.selected_choices / flat_settings).

# Columns that must stay text when read back from CSV: "None" is a split name, not a missing
# value, "0.00125" is a split name, not a float, and a hash like "1234e567" is not a number.
TEXT_COLUMNS = (
    "run_dir", "experiment", "budget", "data", "data_id", "builder_version",
    "config_hash", "git_commit", "cpu", "finished", "split", "shape",
)
_RUN_MARKERS = (SUMMARY, METRICS_CSV, LAUNCH_DIR)


def find_run_dirs(runs_dir: Path) -> list[Path]:
    """Every folder under ``runs_dir`` that looks like a run folder, sorted."""
    found = {p.parent for marker in _RUN_MARKERS for p in Path(runs_dir).rglob(marker)}
    # A ".hydra" folder inside a run is itself no run.
    found = {d for d in found if d.name != LAUNCH_DIR}
    # Nor is a logger's folder inside one (logger=csv writes csv/metrics.csv).
    return sorted(d for d in found if not any(parent in found for parent in d.parents))


def read_table(path: Path, columns: tuple[str, ...] = RESULT_COLUMNS) -> pd.DataFrame:
    """Read a metrics/results CSV keeping split names, hashes, choices and settings as text."""
    try:
        header = pd.read_csv(path, nrows=0).columns
        known = (set(RESULT_COLUMNS) | set(PGP_FRACTIONS)) - set(TEXT_COLUMNS)
        text = {c: str for c in header if c not in known}
        frame = percent_columns(pd.read_csv(path, dtype=text, keep_default_na=False, na_values=[""]))
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not a results table ({str(exc).strip()})") from None
    for column in ADDED_COLUMNS:
        if column in columns and column not in frame.columns:
            frame.insert(list(columns).index(column), column, pd.Series(pd.NA, index=frame.index, dtype="str"))
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise ValueError(f"{path}: lacks columns {', '.join(missing)}")
    return frame


def _config(summary: Summary | None, run_dir: str) -> dict:
    """The configuration columns of one run, from its summary (all None without one)."""
    if summary is None:
        return {"run_dir": run_dir, **dict.fromkeys(CONFIG_COLUMNS[1:])}
    metrics = summary.metrics
    return {
        "run_dir": run_dir,
        "experiment": summary.experiment,
        "budget": summary.budget,
        "data": summary.data.get("name"),
        "data_id": benchmark_id(summary.identity),
        "builder_version": summary.data.get("builder_version"),
        "data_seed": summary.data.get("seed"),
        "seed": summary.seed,
        "config_hash": summary.config_hash,
        "git_commit": summary.git_commit,
        "cpu": (summary.machine or {}).get("cpu"),
        "finished": summary.finished,
        "run_shapes": metrics.get("rows") if isinstance(metrics, dict) else None,
    }


def canonical(value) -> str:
    """A setting as the text a results frame holds: a text as itself, else its JSON with keys
    sorted (``auto``, ``50``, ``true``, ``[8, 11]``)."""
    return value if isinstance(value, str) else json.dumps(value, sort_keys=True)


def selection_columns(summary: Summary) -> dict[str, str]:
    """The recorded group choices and settings of a run, as the text columns a table selects by."""
    return {**{group: option for group, option in selected_choices(summary.choices).items() if option is not None},
            **{key: canonical(value) for key, value in summary.settings.items()}}


def read_run(run_dir: Path, runs_dir: Path) -> tuple[dict, pd.DataFrame | None]:
    """Status record of one run folder and, for a complete intact run, its per-shape results."""
    state = read_state(run_dir)
    record = {**_config(state.summary, str(run_dir.relative_to(runs_dir))), "status": state.status,
              "error": state.error}
    if state.metrics is None:
        return record, None
    config = {key: record[key] for key in CONFIG_COLUMNS}
    selection = selection_columns(state.summary)
    return record, state.metrics.assign(**config, **selection)[[*CONFIG_COLUMNS, *selection, *SHAPE_COLUMNS]]


def load_runs(runs_dir: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(per-shape results of complete runs, status of every run folder) under ``runs_dir``."""
    runs_dir = Path(runs_dir)
    records, frames = [], []
    for run_dir in find_run_dirs(runs_dir):
        record, metrics = read_run(run_dir, runs_dir)
        records.append(record)
        if metrics is not None:
            frames.append(metrics)
    return ordered(frames), pd.DataFrame(records, columns=list(STATUS_COLUMNS))


def ordered(frames: list[pd.DataFrame]) -> pd.DataFrame:
    """Concatenated results frames, columns in order: config, selection (sorted), shape."""
    if not frames:
        return empty_results()
    results = pd.concat(frames, ignore_index=True)
    selection = sorted(set(results.columns) - set(RESULT_COLUMNS))
    return results[[*CONFIG_COLUMNS, *selection, *SHAPE_COLUMNS]]


def read_results_csv(path: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(per-shape results of intact runs, status of every run) of a results.csv a report wrote.

    The file must end with a complete line (else it was truncated: ValueError, one line). A run
    whose rows hold a non-number, whose row count differs from its ``run_shapes``, or that lacks
    a test shape other runs of its benchmark and budget have (or has it at another point count),
    is 'malformed' and left out.
    """
    path = Path(path)
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        raise ValueError(f"{path}: the last line is incomplete (the file was truncated); rebuild it from the run folders")
    frame = read_table(path)
    if frame.empty:
        raise ValueError(f"{path}: no result rows below the header (truncated?); rebuild it from the run folders")
    records, checked = {}, {}
    for run_dir, rows in frame.groupby("run_dir", sort=False):
        records[run_dir] = {**{c: rows[c].iloc[0] for c in CONFIG_COLUMNS}, "status": "complete", "error": None}
        try:
            checked[run_dir] = check_metrics(rows, str(path))
        except RunFolderError as exc:
            records[run_dir].update(status="malformed", error=str(exc))
    # Runs of one benchmark and budget share their test shapes and point counts.
    expected: dict[tuple, set] = {}
    for run_dir, rows in checked.items():
        expected.setdefault((rows["data"].iloc[0], rows["budget"].iloc[0]), set()).update(_points(rows))
    good = []
    for run_dir, rows in checked.items():
        lacking = expected[(rows["data"].iloc[0], rows["budget"].iloc[0])] - _points(rows)
        if pd.to_numeric(rows["run_shapes"], errors="coerce").ne(len(rows)).any():
            records[run_dir].update(status="malformed", error=(
                f"{path}: run {run_dir} has {len(rows)} rows but its run_shapes column says "
                f"{rows['run_shapes'].iloc[0]} (truncated?)"))
        elif lacking:
            records[run_dir].update(status="malformed", error=(
                f"{path}: run {run_dir} lacks {len(lacking)} of the test shapes (or point counts) that other "
                "runs of its benchmark and budget have (truncated?)"))
        else:
            good.append(rows)
    records = list(records.values())
    return ordered(good), pd.DataFrame(records, columns=list(STATUS_COLUMNS))


def _points(rows: pd.DataFrame) -> set[tuple]:
    """The (split, shape, n_points) of a run's rows."""
    return set(zip(rows["split"], rows["shape"], rows["n_points"]))


def collect_runs(runs_dir: Path) -> pd.DataFrame:
    """One row per (complete run, test shape) with the run's configuration columns."""
    return load_runs(runs_dir)[0]


def collect_status(runs_dir: Path) -> pd.DataFrame:
    """One row per run folder with its status and error, complete or not."""
    return load_runs(runs_dir)[1]


def empty_results() -> pd.DataFrame:
    """A results frame with no rows but all columns."""
    return pd.DataFrame(columns=list(RESULT_COLUMNS))


def choose_benchmark(frame: pd.DataFrame, data: str | None, budget: str | None
                     ) -> tuple[str | None, str | None, str | None]:
    """(data, budget, note): the given ones, or the (data, budget) pair with the most runs.

    One report mixes no benchmarks or budgets: numbers from a CPU smoke budget next to a full
    training would be meaningless. When the caller chose none and several are present, the
    pair with most run folders wins and the note says which others were left out.
    """
    rows = frame
    if data is not None:
        rows = rows[rows["data"] == data]
    if budget is not None:
        rows = rows[rows["budget"] == budget]
    counts = rows.groupby(["data", "budget"]).size().sort_values(ascending=False, kind="stable")
    if counts.empty or (data is not None and budget is not None):
        return data, budget, None
    chosen = counts.index[0]
    note = None
    if len(counts) > 1:
        others = ", ".join(f"{d}/{b} ({n} runs)" for (d, b), n in counts.iloc[1:].items())
        note = (f"several benchmarks/budgets present; reporting {chosen[0]}/{chosen[1]} "
                f"({counts.iloc[0]} runs), left out: {others} (choose with --data/--budget)")
    return chosen[0], chosen[1], note


def single_variant(results: pd.DataFrame, status: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame, str | None]:
    """(results, status, note) of the benchmark variant (data_id) with most complete runs.

    Runs of one data name on other points, shapes or seeds are not the same benchmark: their
    per-shape numbers cannot be averaged or paired with the others, so they are left out, and
    the note says which runs and how to report them.
    """
    runs = results.drop_duplicates("run_dir")
    counts = runs.groupby("data_id", dropna=False).size().sort_values(ascending=False, kind="stable")
    if len(counts) <= 1:
        return results, status, None
    chosen = counts.index[0]

    def same(frame: pd.DataFrame) -> pd.Series:
        return frame["data_id"].isna() if pd.isna(chosen) else frame["data_id"].eq(chosen)

    left = sorted(runs.loc[~same(runs), "run_dir"])
    keep = same(results)
    note = (f"runs on {len(counts)} variants of benchmark {runs['data'].iloc[0]} (other points, shapes or seeds); "
            f"reported the {counts.iloc[0]} runs of variant {chosen}, left out {', '.join(left)}")
    return results[keep], status[~status["run_dir"].isin(left)], note


def filter_benchmark(frame: pd.DataFrame, data: str | None, budget: str | None,
                     keep_unknown: bool = False) -> pd.DataFrame:
    """Rows of ``frame`` for one benchmark and budget (None keeps all).

    ``keep_unknown`` keeps rows whose benchmark/budget is not known (a run killed before it
    wrote its summary), so the status list still shows them.
    """
    keep = pd.Series(True, index=frame.index)
    for column, wanted in (("data", data), ("budget", budget)):
        if wanted is not None:
            keep &= (frame[column] == wanted) | (keep_unknown & frame[column].isna())
    return frame[keep]


# ----------------------------------------------------------------------------- the frame of ``ablate runs``

FIXED_COLUMNS = ("run", "status", "experiment", "budget", "data", "seed", *METRICS,
                 "commit", "finished", "config_hash", "error")
CHOICE = "choice."  # prefix of the group choice columns (choice.selection: topk)


def short_commit(summary: Summary) -> str | None:
    """The 7-character commit, with ``+dirty`` when the tree had uncommitted changes."""
    if not summary.commit:
        return None
    return summary.commit[:7] + ("+dirty" if summary.dirty else "")


def runs_frame(runs_dir: Path = Path("runs")) -> pd.DataFrame:
    """One row per run folder under ``runs_dir`` (none if it does not exist): the
    :data:`FIXED_COLUMNS`, then ``choice.<group>`` per group choice, then the settings as dotted
    columns holding their Python values. rmse/pgp5_percent/pgp10_percent (the Average) are NaN unless the run
    is complete and intact."""
    runs_dir = Path(runs_dir)
    records = []
    for run_dir in find_run_dirs(runs_dir):
        state = read_state(run_dir)
        record: dict[str, Any] = {"run": str(run_dir.relative_to(runs_dir)), "status": state.status,
                                  "error": state.error}
        summary = state.summary
        if summary is not None:
            average = (summary.average or {}) if state.metrics is not None else {}
            record.update(
                experiment=summary.experiment, budget=summary.budget, data=summary.data.get("name"),
                seed=summary.seed, commit=short_commit(summary), finished=summary.finished,
                config_hash=summary.config_hash, **{m: average.get(m) for m in METRICS},
                **{CHOICE + group: option for group, option in selected_choices(summary.choices).items()},
                **summary.settings,
            )
        records.append(record)
    # Choices and settings in the order runs record them; runs that lack one hold NaN there.
    extra = list(dict.fromkeys(k for r in records for k in r if k not in FIXED_COLUMNS))
    choices = [k for k in extra if k.startswith(CHOICE)]
    settings = [k for k in extra if not k.startswith(CHOICE)]
    # object dtype keeps settings as the runs recorded them (an epoch count stays 48, not 48.0).
    frame = pd.DataFrame(records, columns=[*FIXED_COLUMNS, *choices, *settings], dtype=object)
    frame[list(METRICS)] = frame[list(METRICS)].astype(float)
    return frame


def _parse(text: str) -> Any:
    """A filter value as YAML reads it (``50`` an int, ``true`` a bool, ``null`` None), with
    ``1e-3`` (a string to YAML 1.1) read as the float a learning rate means."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            pass
    return value


def _matches(cell: Any, value: Any, text: str) -> bool:
    """Whether a frame cell equals a filter's parsed value (or its text)."""
    if value is None or missing(cell):
        return value is None and missing(cell)
    if isinstance(cell, bool) == isinstance(value, bool):  # true is no 1, 1 is no true
        try:
            if bool(cell == value):
                return True
        except (TypeError, ValueError):
            pass
    return str(cell) == text


def select(frame: pd.DataFrame, filters: list[str]) -> pd.DataFrame:
    """The rows of ``frame`` matching every ``KEY=VALUE`` filter. KEY is a group choice
    (``selection``, the ``choice.selection`` column) or a column (``seed``, ``selection.k``).
    ValueError for a filter without ``=`` or an unknown key (the message lists known keys)."""
    keep = pd.Series(True, index=frame.index)
    for item in filters:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ValueError(f"filter {item!r}: expected the form KEY=VALUE (e.g. selection=topk, seed=0)")
        column = CHOICE + key if CHOICE + key in frame.columns else key
        if column not in frame.columns:
            known = [c.removeprefix(CHOICE) for c in frame.columns]
            shown = list(dict.fromkeys([*difflib.get_close_matches(key, known, n=3), *known]))[:12]
            raise ValueError(f"unknown filter key {key!r}; known: {', '.join(shown)}"
                             + (", ..." if len(known) > len(shown) else ""))
        value = _parse(text)
        keep &= frame[column].map(lambda cell: _matches(cell, value, text)).astype(bool)
    return frame[keep]
