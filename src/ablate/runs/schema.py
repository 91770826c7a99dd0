"""What a run folder holds and what ``summary.json`` says: file names, columns, the record.

Every reader and writer of ``summary.json`` goes through :class:`Summary` (:func:`read_summary`,
:func:`write_summary`). A summary carries the schema version it was written with; summaries
written before versions were recorded (version 1) read with the fields they lack absent; those
of versions 1 and 2, which hold PGP as a fraction, read with it in percent.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ablate.core.splits import SPLIT_LABELS, SPLITS
from ablate.core.metrics import METRICS, SHAPE_COLUMNS, percent_from_fractions

from ablate.core.atomic import atomic_write_text

# 2: provenance (dirty tree, diff digest, package versions) and the version itself;
# 3: PGP in percent, named pgp5_percent / pgp10_percent (before: fractions named pgp5 / pgp10).
SCHEMA_VERSION = 3
__all__ = ["METRICS", "SHAPE_COLUMNS", "SPLITS", "SPLIT_LABELS", "Summary", "read_summary", "write_summary"]

# The files of a run folder.
SUMMARY = "summary.json"
METRICS_CSV = "metrics.csv"
NORMALS_DIR = "normals"
ERROR = "error.txt"
LOCK = ".lock"
OWNER = ".owner"  # who holds the lock: read by a second process to say who is in its way
RESOLVED_CONFIG = "resolved_config.yaml"
LAUNCH_DIR = ".hydra"
JOB_LOG = "run.log"  # Hydra's log of the job (conf/config.yaml: hydra.job.name)

STATUSES = ("running", "complete", "failed", "interrupted")


@dataclass
class Summary:
    """A run's record. ``identity`` is the one source of the run's settings: ``config_hash`` is its
    hash and ``settings`` its dotted form (:mod:`ablate.runs.identity`)."""

    status: str
    config_hash: str
    identity: dict
    settings: dict
    experiment: str | None = None
    seed: int | None = None
    budget: str | None = None
    data: dict = field(default_factory=dict)
    choices: dict = field(default_factory=dict)
    source: dict | None = None  # an evaluation's: the run or the results folder it scores
    git_commit: str | None = None  # the commit, "+dirty" when the tree had uncommitted changes
    provenance: dict | None = None  # commit, dirty, diff_sha256, package versions (schema 2)
    machine: dict | None = None
    started: str | None = None
    finished: str | None = None
    error: str | None = None
    metrics: dict | None = None  # metrics.csv's SHA-256, rows and points (ablate.runs.folder)
    splits: dict | None = None  # split -> {rmse, pgp5_percent, pgp10_percent}
    average: dict | None = None  # {rmse, pgp5_percent, pgp10_percent}
    validation: dict | None = None  # a learned run's last-epoch {rmse, pgp10_percent} on the validation shapes
    schema: int = SCHEMA_VERSION

    @classmethod
    def from_json(cls, data: Any, where: str) -> Summary:
        """The record of a parsed summary.json; ValueError naming ``where`` and the key if malformed."""
        if not isinstance(data, dict):
            raise ValueError(f"{where}: not a JSON object")
        known = {f.name for f in dataclasses.fields(cls)}
        values = {k: v for k, v in data.items() if k in known}
        values.setdefault("schema", 1)  # written before the schema had a version
        for key, kind in (("status", str), ("config_hash", str), ("identity", dict), ("settings", dict)):
            if not isinstance(values.get(key), kind):
                raise ValueError(f"{where}: {key} = {values.get(key)!r}: expected {kind.__name__}")
        if values["schema"] not in range(1, SCHEMA_VERSION + 1):
            newer = isinstance(values["schema"], int) and values["schema"] > SCHEMA_VERSION
            raise (NewerSchemaError if newer else ValueError)(
                f"{where}: schema {values['schema']!r}: this ablate reads 1 to {SCHEMA_VERSION}; upgrade ablate to read it")
        if values["schema"] < 3:
            # PGP was a fraction: read in percent, as today's records hold it (``schema`` still says
            # which version wrote the file; a record is never written back as read).
            for key in ("average", "validation"):
                if isinstance(values.get(key), dict):
                    values[key] = percent_from_fractions(values[key])
            if isinstance(values.get("splits"), dict):
                values["splits"] = {split: percent_from_fractions(m) if isinstance(m, dict) else m
                                    for split, m in values["splits"].items()}
        for key in ("data", "choices"):
            if values.get(key) is None:
                values[key] = {}
        return cls(**values)

    def to_json(self) -> dict:
        return dataclasses.asdict(self)

    @property
    def complete(self) -> bool:
        return self.status == "complete"

    @property
    def commit(self) -> str | None:
        """The bare commit hash (None when none was recorded)."""
        return None if not self.git_commit else self.git_commit.removesuffix("+dirty")

    @property
    def dirty(self) -> bool | None:
        """Whether the tree had uncommitted changes (None: unknown, no commit recorded)."""
        if self.provenance is not None and self.provenance.get("dirty") is not None:
            return bool(self.provenance["dirty"])
        return None if not self.git_commit else self.git_commit.endswith("+dirty")


class NewerSchemaError(ValueError):
    """A summary written by a newer ablate: a run to keep, which this one cannot read."""


def read_summary(run_dir: Path) -> Summary | None:
    """The record of a run folder; None when it has no readable, well-formed summary.json."""
    try:
        return load_summary(run_dir)
    except ValueError:
        return None


def load_summary(run_dir: Path) -> Summary:
    """The record of a run folder, or ValueError saying what is wrong with its summary.json."""
    path = Path(run_dir) / SUMMARY
    if not path.exists():
        raise ValueError(f"{path}: missing (the run was killed before it started, or this is no run folder)")
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{path}: unreadable ({err})") from None
    return Summary.from_json(data, str(path))


def write_summary(run_dir: Path, summary: Summary) -> None:
    atomic_write_text(Path(run_dir) / SUMMARY, json.dumps(summary.to_json(), indent=2) + "\n")
