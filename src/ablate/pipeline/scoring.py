"""The claim of a run folder and the tail every run shares, a training's and an evaluation's alike:
the truth at the evaluation points -> per-shape metrics -> the normals files -> the record
(``metrics.csv``, the complete ``summary.json``) -> the finished run's lines on the console."""

from __future__ import annotations

import contextlib
import logging
import shlex
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from ablate.core.console import metrics_table
from ablate.core.metrics import evaluate_shapes
from ablate.data.pcpnet import write_table
from ablate.runs.lifecycle import RunLifecycle
from ablate.runs.schema import NORMALS_DIR, Summary

log = logging.getLogger("ablate")


@contextlib.contextmanager
def claimed(run_dir: Path, inputs: dict[str, Any], force: bool) -> Iterator[RunLifecycle]:
    """The run folder held for this run (:class:`RunLifecycle`), saying when it is skipped or redone."""
    with RunLifecycle(run_dir, inputs, force) as run:
        if run.skipped:
            log.info("%s is complete (config %s); pass force=true to run it again", run.path, run.identity)
        elif force:
            log.info("force=true: running %s from scratch (earlier results of this config removed)", run.path)
        yield run


def score_and_record(run: RunLifecycle, predicted: Mapping[str, np.ndarray], datamodule,
                     on_scored: Callable[[dict[str, np.ndarray]], None] | None = None) -> Summary:
    """Score ``predicted`` (test shape -> normals at its evaluation points) against the benchmark's
    normals, call ``on_scored(truth)`` (a training's figures), write the normals and complete the
    run's record. One row per (split, shape) at all of its evaluation points: the predictions
    cover every evaluation point (``gather_predictions`` refuses less), and ``evaluate_shapes``
    refuses a missing shape."""
    truth = {name: datamodule.cloud(name).normals[datamodule.eval_indices(name)] for name in datamodule.test_names}
    per_shape = evaluate_shapes(predicted, truth, datamodule.splits)
    if on_scored is not None:
        on_scored(truth)
    write_normals(run.path, predicted, datamodule)
    summary = run.finish(per_shape)
    log.info("%s", finished(summary, run.path, per_shape.groupby("split", sort=False).size().to_dict()))
    return summary


def write_normals(run_dir: Path, predicted: Mapping[str, np.ndarray], datamodule) -> None:
    """PCPNet's result layout: NAME.normals, one line per evaluated point, with NAME.pidx beside it."""
    out = Path(run_dir) / NORMALS_DIR
    for name, normals in tqdm(predicted.items(), desc="writing normals", leave=False, disable=None):
        write_table(out / f"{name}.normals", normals, "%.6f")
        write_table(out / f"{name}.pidx", datamodule.eval_indices(name)[:, None], "%d")


def finished(summary: Summary, run_dir: Path, shapes: Mapping[str, int]) -> str:
    """What a completed run says last: its Average RMSE and folder, RMSE / PGP5 / PGP10 per split
    (readable names) and the commands that show more. shapes: split -> test shapes scored."""
    run_dir = Path(run_dir)
    data, budget = summary.data.get("name"), summary.budget
    commands = [(["ablate", "runs", "show", str(run_dir)], "its settings, provenance and numbers")]
    if (run_dir / "tensorboard").is_dir():
        commands.append((["tensorboard", "--logdir", str(run_dir)], "losses, validation RMSE, figures"))
    if (run_dir / "figures").is_dir():
        commands.append((["ls", str(run_dir / "figures")], "error maps and patch views"))
    # A run folder of the usual layout, ROOT/<data>/<budget>/<experiment>/<name>: the tables of
    # the runs under ROOT that it is a column of.
    if len(run_dir.parts) > 4 and (run_dir.parents[2].name, run_dir.parents[1].name) == (data, budget):
        root = run_dir.parents[3]
        commands.append((["ablate", "report", "--runs", str(root), "--data", str(data), "--budget", str(budget),
                          "--out", str(root / "report")], "the tables (conf/table/) it is part of"))
    width = max(len(shlex.join(c)) for c, _ in commands)
    return "\n".join([f"Average RMSE {summary.average['rmse']:.2f} deg -> {run_dir}", metrics_table(summary.splits, summary.average, shapes),
                      "look further:", *(f"  {shlex.join(c):<{width}}  {what}" for c, what in commands)])
