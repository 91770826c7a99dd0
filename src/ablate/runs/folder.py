"""A run's folder: one writer at a time, whose run it is, and whether its results are complete.

A folder belongs to one identity (ablate/runs/identity.py): the hash in its ``summary.json``. A
run of another config never resumes, skips or overwrites it. Its results count as complete only
while ``metrics.csv`` is byte for byte the file the run wrote (its SHA-256 is in the summary)
and has one row per test shape.
"""

from __future__ import annotations

import hashlib
import io
import logging
import os
import platform
import shutil
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import filelock
import numpy as np
import pandas as pd

from ablate.core.atomic import atomic_write_bytes, atomic_write_text, is_temporary, remove_leftovers
from ablate.core.metrics import METRICS, percent_columns, summarize
from .provenance import now
from .identity import flat_settings, identity_hash
from .schema import ERROR, JOB_LOG, LAUNCH_DIR, LOCK, METRICS_CSV, OWNER, SHAPE_COLUMNS, NewerSchemaError, SUMMARY, Summary, load_summary, read_summary, write_summary


# What the evaluation can give: an unoriented angle error in degrees, a share of points.
METRIC_RANGES = {"rmse": (0.0, 90.0), "pgp5_percent": (0.0, 100.0), "pgp10_percent": (0.0, 100.0)}


class RunFolderError(RuntimeError):
    """A run folder this run may not use, or cannot read; the message says the way out."""


# ----------------------------------------------------------------------------- metrics.csv


def metrics_bytes(per_shape: pd.DataFrame) -> bytes:
    """The bytes of ``metrics.csv`` for per-shape results (one row per test shape)."""
    return per_shape[list(SHAPE_COLUMNS)].to_csv(index=False, float_format="%.6f").encode()


def metrics_record(data: bytes, per_shape: pd.DataFrame) -> dict[str, Any]:
    """What ``summary.json`` keeps about ``metrics.csv``: digest, rows per split, points."""
    return {
        "sha256": hashlib.sha256(data).hexdigest(),
        "rows": int(len(per_shape)),
        "shapes_per_split": {str(k): int(v) for k, v in per_shape.groupby("split", sort=False).size().items()},
        "n_points": int(per_shape["n_points"].sum()),
    }


def read_metrics(run_dir: Path, summary: Summary) -> pd.DataFrame:
    """The per-shape results of a complete run, checked against its summary.

    Raises RunFolderError naming the file when metrics.csv is missing, differs from the file
    the run wrote (truncated, edited), has a non-number or does not cover the test shapes.
    """
    path = Path(run_dir) / METRICS_CSV
    record = summary.metrics
    if not isinstance(record, dict) or "sha256" not in record:
        raise RunFolderError(f"{path.parent / SUMMARY}: no metrics digest (written by an older ablate?); run it again")
    try:
        data = path.read_bytes()
    except OSError as err:
        raise RunFolderError(f"{path}: cannot read ({err.strerror or err})") from None
    if hashlib.sha256(data).hexdigest() != record["sha256"]:
        raise RunFolderError(f"{path}: not the file the run wrote (truncated or edited: its SHA-256 differs from summary.json)")
    frame = check_metrics(pd.read_csv(io.BytesIO(data), dtype={"split": str, "shape": str},
                                      keep_default_na=False, na_values=[""]), str(path))
    counts = {str(k): int(v) for k, v in frame.groupby("split", sort=False).size().items()}
    if counts != record.get("shapes_per_split") or int(frame["n_points"].sum()) != record.get("n_points"):
        raise RunFolderError(f"{path}: rows per split {counts} or points do not match summary.json")
    return frame


def check_metrics(frame: pd.DataFrame, source: str) -> pd.DataFrame:
    """Per-shape rows with numeric metrics and positive point counts, or RunFolderError.

    ``frame`` is (part of) a CSV file read with its default index, so row label i is file
    line i + 2 (after the header); ``source`` names the file in the message.
    """
    frame = percent_columns(frame.copy())
    missing = [c for c in SHAPE_COLUMNS if c not in frame.columns]
    if missing:
        raise RunFolderError(f"{source}: lacks columns {', '.join(missing)}")
    if frame.empty:
        raise RunFolderError(f"{source}: no rows")
    for column in (*METRICS, "n_points"):
        values = pd.to_numeric(frame[column], errors="coerce").astype(float)
        bad = ~np.isfinite(values)
        if column == "n_points":
            bad |= (values <= 0) | (values != values.round())
        if bad.any():
            i = int(bad.to_numpy().argmax())
            raw = frame[column].iloc[i]
            shown = "" if pd.isna(raw) else str(raw)  # an empty cell is read as NaN
            raise RunFolderError(f"{source} line {frame.index[i] + 2}: {column}={shown!r} is not a valid number")
        low, high = METRIC_RANGES.get(column, (-np.inf, np.inf))
        outside = (values < low) | (values > high)
        if outside.any():
            i = int(outside.to_numpy().argmax())
            raise RunFolderError(f"{source} line {frame.index[i] + 2}: {column}={frame[column].iloc[i]} is outside "
                                 f"[{low:g}, {high:g}]: not a result the evaluation can give")
        frame[column] = values.astype(int) if column == "n_points" else values.astype(float)
    duplicated = frame.duplicated(["split", "shape"])
    if duplicated.any():
        i = int(duplicated.to_numpy().argmax())
        raise RunFolderError(f"{source} line {frame.index[i] + 2}: shape {frame['shape'].iloc[i]} of split {frame['split'].iloc[i]} appears twice")
    return frame


# ----------------------------------------------------------------------------- what a folder holds


def inconsistency(summary: Summary) -> str | None:
    """What in a summary disagrees with its recorded identity, if anything.

    The identity hash, the settings a table selects by and the seed are all recorded from one
    source, the identity inputs: an edit to any of them alone shows here.
    """
    identity = summary.identity
    if identity_hash(identity) != summary.config_hash:
        return f"its identity inputs do not hash to its config_hash {summary.config_hash}"
    if flat_settings(identity) != summary.settings:
        return "its settings are not those of its identity inputs"
    if identity.get("learned") and identity.get("seed") != summary.seed:
        return f"its seed {summary.seed} is not its identity's {identity.get('seed')}"
    return None


@dataclass
class RunState:
    """What one run folder holds: its summary (None if missing or unreadable), its status and
    error as listed, and the per-shape metrics of a complete, intact run (else None)."""

    summary: Summary | None
    status: str
    error: str | None
    metrics: pd.DataFrame | None


def read_state(run_dir: Path) -> RunState:
    """The :class:`RunState` of a run folder; never raises for a bad run (its status says it).

    A complete run whose summary disagrees with its identity, or whose metrics.csv is not the
    file it wrote, is ``malformed``: its numbers are never used (the report, ``ablate runs``).
    """
    run_dir = Path(run_dir)
    if not (run_dir / SUMMARY).exists():
        return RunState(None, "no summary", f"{SUMMARY} missing (run killed or still starting)", None)
    try:
        summary = load_summary(run_dir)
    except ValueError as err:
        return RunState(None, "malformed", f"{SUMMARY} unreadable: {err}", None)
    if not summary.complete:
        return RunState(summary, summary.status, summary.error, None)
    edited = inconsistency(summary)
    if edited:
        return RunState(summary, "malformed", f"summary.json edited or damaged: {edited}; run it again (force=true)", None)
    try:
        metrics = read_metrics(run_dir, summary)
    except RunFolderError as err:
        return RunState(summary, "malformed", f"complete but unusable: {err}", None)
    disagreement = numbers_disagree(summary, metrics)
    if disagreement:
        return RunState(summary, "malformed", f"summary.json edited or damaged: {disagreement}; run it again (force=true)", None)
    return RunState(summary, "complete", summary.error, metrics)


def numbers_disagree(summary: Summary, metrics: pd.DataFrame) -> str | None:
    """Where the summary's per-split and Average numbers are not those of its (checked) metrics.csv,
    which every reader trusts instead: the first such number, or None."""
    recorded = {**(summary.splits or {}), "Average": summary.average or {}}
    for split, values in summarize(metrics).items():
        for metric, value in values.items():
            said = recorded.get(split, {}).get(metric)
            # metrics.csv holds each shape's numbers to 6 decimals (PGP to 4 where it was written as a
            # fraction): their means agree to well within 1e-5 (1e-3).
            tolerance = 1e-5 if metric == "rmse" else 1e-3
            if not isinstance(said, (int, float)) or not abs(said - value) <= tolerance:
                return f"{split} {metric} is {said} there but {value:.6g} by metrics.csv"
    return None


# ----------------------------------------------------------------------------- the folder


def is_complete(run_dir: Path, identity: str) -> bool:
    """True when the folder holds finished, intact results of this very configuration."""
    summary = read_summary(run_dir)
    if summary is None or not summary.complete or summary.config_hash != identity:
        return False
    try:
        read_metrics(run_dir, summary)
    except RunFolderError:
        return False
    return True


def planted_link(root: Path) -> Path | None:
    """The first symbolic link inside ``root`` (not followed), if any: a run writes through none."""
    for folder, subfolders, files in os.walk(root):  # os.walk does not descend into linked folders
        for name in sorted([*subfolders, *files]):
            if (Path(folder) / name).is_symlink():
                return Path(folder) / name
    return None


class RunFolder:
    """Exclusive use of one run folder, for as long as the ``with`` block lasts.

    The lock is an OS file lock (``filelock``), released by the kernel when its process dies,
    so a killed run leaves no stale lock. A second process exits at once with a message that
    names the folder and the process holding it.
    """

    def __init__(self, path: Path):
        self.path = Path(path)
        self._lock = filelock.FileLock(self.path / LOCK, timeout=0)

    def __enter__(self) -> RunFolder:
        if (self.path / LOCK).is_symlink():
            raise RunFolderError(f"{self.path / LOCK}: a symbolic link, not the folder's lock file; remove it and run again")
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            self._lock.acquire()
        except filelock.Timeout:
            owner = (self.path / OWNER).read_text().strip() if (self.path / OWNER).is_file() else "another process"
            raise RunFolderError(
                f"{self.path} is in use by {owner}: wait for it to finish, or give this run another folder "
                "(hydra.run.dir=...)"
            ) from None
        except OSError as err:  # (after Timeout, an OSError) a read-only folder: no lock can be made
            raise RunFolderError(
                f"{self.path}: cannot write in this run folder ({err.strerror}); run it where it can write "
                "(hydra.run.dir=..., runs_dir= for ablate evaluate); its results read as they are "
                "(ablate runs show, ablate report --runs, ablate predict run=)"
            ) from None
        atomic_write_text(self.path / OWNER, f"pid {os.getpid()} on {platform.node()} since {now()}\n")
        return self

    def __exit__(self, *exc) -> None:
        (self.path / OWNER).unlink(missing_ok=True)
        self._lock.release()

    def claim(self, identity: str, force: bool) -> str:
        """Whose folder this is: 'complete' (skip), 'resume' or 'new'; RunFolderError if another config's.

        ``force`` makes a run of this config start from scratch: everything the earlier run wrote
        is removed (the folder is emptied but for its lock), whatever loggers and figures it had.
        """
        path = self.path / SUMMARY
        summary = None
        if path.exists() or path.is_symlink():
            try:
                summary = load_summary(self.path)
            except NewerSchemaError as err:  # a newer ablate's run: never advise deleting it
                raise RunFolderError(f"{err}, or give this run another folder (hydra.run.dir=...)") from None
            except ValueError:
                summary = None
            if summary is None:
                raise RunFolderError(
                    f"{path}: unreadable, so it is unknown which config this folder holds; "
                    "delete the folder or give this run another one (hydra.run.dir=...)"
                )
            if summary.config_hash != identity:
                raise RunFolderError(
                    f"{self.path} holds another configuration's run (config {summary.config_hash}, status "
                    f"{summary.status}), this config is {identity}: give this run another folder "
                    "(hydra.run.dir=...) or delete that one"
                )
        if summary is None:
            foreign = self.foreign_entry()
            if foreign is not None:
                raise RunFolderError(
                    f"{self.path} holds {foreign.name}, which no run of ablate wrote, and no {SUMMARY}: it is no run "
                    f"folder, so nothing there is {'removed (force=true empties only a run folder of this config)' if force else 'touched'}; "
                    "give this run an empty or new folder (hydra.run.dir=...)")
        if force:
            self.clear()
            return "new"
        link = planted_link(self.path)
        if link is not None:
            raise RunFolderError(
                f"{link}: a symbolic link (to {os.readlink(link)}) inside the run folder; ablate writes only inside "
                "its run folder: remove the link, or pass force=true to run this config again from an empty folder")
        if is_complete(self.path, identity):
            return "complete"
        remove_leftovers(self.path)  # a run killed inside a write: its temporary file
        return "resume" if summary is not None else "new"

    def foreign_entry(self) -> Path | None:
        """The first entry of a folder without a summary that a run of ablate would not have left
        there before its summary: anything but the lock, the launch files (``.hydra/``), the job's
        log and an atomic write's temporary file."""
        logs = {Path(h.baseFilename) for h in logging.getLogger().handlers if isinstance(h, logging.FileHandler)}
        for entry in sorted(self.path.iterdir()):
            if entry.name in (LOCK, OWNER, LAUNCH_DIR, JOB_LOG) or entry.absolute() in logs or is_temporary(entry):
                continue
            return entry
        return None

    def clear(self) -> None:
        """Remove every entry of the folder but the lock this process holds (a symlink is removed,
        never followed). A log file this process is writing (Hydra's job log) is emptied instead:
        removed, the new run's log would go to a file nobody can open."""
        logging_now = {Path(h.baseFilename) for h in logging.getLogger().handlers if isinstance(h, logging.FileHandler)}
        for entry in self.path.iterdir():
            if entry.name in (LOCK, OWNER):
                continue
            if entry.absolute() in logging_now and not entry.is_symlink():
                os.truncate(entry, 0)
            elif entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry)
            else:
                entry.unlink()

    def write_summary(self, summary: Summary) -> None:
        write_summary(self.path, summary)

    def write_metrics(self, per_shape: pd.DataFrame) -> dict[str, Any]:
        """Write metrics.csv; returns its record for the summary."""
        data = metrics_bytes(per_shape)
        atomic_write_bytes(self.path / METRICS_CSV, data)
        return metrics_record(data, per_shape)

    def record_failure(self, summary: Summary, error: BaseException) -> None:
        """Mark the run failed, with the one-line error in the summary and the traceback beside it.

        Ctrl-C (which Lightning turns into SystemExit after its graceful shutdown) is recorded as
        'interrupted': nothing is wrong with the run, and its command resumes it.
        """
        summary.finished = now()
        if isinstance(error, (KeyboardInterrupt, SystemExit)):
            summary.status, summary.error = "interrupted", "interrupted (Ctrl-C or a signal); run the same command to resume"
            self.write_summary(summary)
            return
        summary.status, summary.error = "failed", f"{type(error).__name__}: {error}".strip().rstrip(":")
        self.write_summary(summary)
        atomic_write_text(self.path / ERROR, "".join(traceback.format_exception(error)))
