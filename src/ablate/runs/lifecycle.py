"""One lifecycle for every kind of run: claim the folder -> skip if complete -> running ->
complete, failed or interrupted, with the metrics and their digest.

Training runs (``ablate.pipeline.train``), evaluations of a trained run and another method's
results (``ablate.pipeline.evaluate``) all go through :class:`RunLifecycle`::

    with RunLifecycle(run_dir, inputs, force) as run:
        if run.skipped:
            return None
        ...                                  # checks that must not touch the folder
        run.start(fields, launch_files)      # from here on a failure is recorded in the folder
        ...                                  # the science
        return score_and_record(run, predicted, datamodule)   # ablate.pipeline.scoring

The lifecycle records; writing the normals and telling the console are the pipeline's.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from ablate.core.atomic import atomic_write_text
from ablate.core.metrics import summarize
from .folder import RunFolder, RunFolderError
from .identity import flat_settings, identity_hash
from .provenance import machine, now, provenance
from .schema import LAUNCH_DIR, Summary

CODE = Path(__file__).resolve().parents[1]  # the package whose commit a run records


class RunLifecycle:
    """A run folder held for one run, from its claim to its end (a context manager).

    ``inputs`` are the run's identity inputs (:mod:`ablate.runs.identity`); the folder is
    refused (RunFolderError, nothing touched) when another process holds it or another
    identity's run is in it. ``skipped`` is true when it already holds this run, complete.
    """

    def __init__(self, run_dir: Path, inputs: dict[str, Any], force: bool):
        self.path = Path(run_dir)
        self.inputs = inputs
        self.identity = identity_hash(inputs)
        self.force = force
        self.summary: Summary | None = None
        self._folder = RunFolder(self.path)

    def __enter__(self) -> RunLifecycle:
        self._folder.__enter__()
        try:
            self.state = self._folder.claim(self.identity, force=self.force)
        except BaseException:
            self._folder.__exit__(None, None, None)
            raise
        return self

    @property
    def skipped(self) -> bool:
        return self.state == "complete"

    def start(self, fields: Mapping[str, Any], launch_files: Mapping[str, str] | None = None) -> Summary:
        """Record the run as running: ``fields`` are the Summary's descriptive fields (experiment,
        seed, budget, data, choices, source); ``launch_files`` go to ``.hydra/``."""
        for name, text in (launch_files or {}).items():
            atomic_write_text(self.path / LAUNCH_DIR / name, text)
        commit, record = provenance(CODE)
        self.summary = Summary(status="running", config_hash=self.identity, identity=self.inputs,
                               settings=flat_settings(self.inputs), git_commit=commit, provenance=record,
                               machine=machine(), started=now(), **fields)
        self._folder.write_summary(self.summary)
        return self.summary

    def finish(self, per_shape: pd.DataFrame) -> Summary:
        """Record the run complete: ``metrics.csv``, then the complete summary (``summary.json`` last)."""
        assert self.summary is not None, "start() the run first"
        self.summary.metrics = self._folder.write_metrics(per_shape)
        values = summarize(per_shape)
        self.summary.status, self.summary.finished = "complete", now()
        self.summary.splits = {k: v for k, v in values.items() if k != "Average"}
        self.summary.average = values["Average"]
        self._folder.write_summary(self.summary)
        return self.summary

    def __exit__(self, kind, error, tb) -> None:
        try:
            if self.summary is not None and self.summary.status == "running":
                try:
                    self._folder.record_failure(self.summary, error if error is not None else RunFolderError(
                        "the run ended without results"))
                except OSError as unrecorded:
                    if error is None:
                        raise
                    # A full disk: the error the run met stays the one raised, and says what happened;
                    # the summary stays `running`, which `ablate runs` and the report read as unfinished.
                    error.add_note(f"(the failure could not be recorded in {self.path}: {unrecorded})")
        finally:
            self._folder.__exit__(kind, error, tb)
