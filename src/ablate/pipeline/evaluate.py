"""``ablate evaluate``: a trained run, or another method's results, on any benchmark.

``run=RUN_DIR data=pcpnet data.root=DIR``: no training; the source run's estimator (checked as
``ablate predict`` checks it) predicts the test shapes of any PCPNet-layout folder (no training
list needed; any of the six test lists). The evaluation's identity is the source run's with the
data and evaluation points replaced and the checkpoint's SHA-256 added, so its summary records
the source's choices and settings: a table on the other benchmark selects it like any run,
which gives "trained on A, tested on B" columns. ``source`` names the run, its identity and the
checkpoint digest.

``normals_dir=DIR label=NAME budget_name=BUDGET``: another method's ``NAME.normals`` per test shape
(PCPNet's result layout: one line per point of the cloud, or per line of a ``NAME.pidx`` beside
it), scored the same way; a table column ``{label: ..., external: NAME}`` shows it.
"""

from __future__ import annotations

import functools
import hashlib
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import lightning as L
import numpy as np
from omegaconf import DictConfig, OmegaConf

from ablate.core.config import PLAIN_NAME, ConfigError, boolean, integer, plain_name
from ablate.model.precision import INFERENCE_PRECISIONS, inference_precision, warn_where_emulated
from ablate.runs.identity import data_inputs, evaluation_inputs, external_inputs, identity_hash
from ablate.runs.schema import SUMMARY, Summary




@dataclass
class Source:
    """What is evaluated: its identity inputs, the summary fields it brings, its folder name,
    its patch size and a function from the prepared datamodule to the predicted normals."""

    identity: dict
    fields: dict
    folder: Path  # under RUNS_DIR/<data>
    points_per_patch: int
    batch_size: int
    predict: Callable
    ball: dict | None = None  # the run's datamodule.ball: its patches are balls (data/ball.py)
    seed: int = 0             # the run's datamodule.seed, which seeds the balls' subsets


def _eval_points(cfg: DictConfig) -> int | None:
    return None if cfg.eval_points is None else integer(cfg, "eval_points", 1, hint=", or null (every .pidx point)")


def trained_source(cfg: DictConfig) -> Source:
    from ablate.model.lit import gather_predictions, predict_all
    from ablate.pipeline.trained import load_run, trusted

    precision = inference_precision(cfg)
    if precision == "bf16":  # its Trainer runs on the CPU
        warn_where_emulated("precision=bf16")
    trained = load_run(cfg.run, trusted(cfg))
    summary = trained.summary
    if not PLAIN_NAME.fullmatch(str(summary.budget)):  # it names the evaluation's folder under runs_dir
        raise ConfigError(f"{trained.run_dir / SUMMARY}: budget {summary.budget!r} is no plain name (edited or damaged?); "
                          "it would name a folder outside runs_dir")
    identity = evaluation_inputs(summary.identity, data_inputs(cfg.data), _eval_points(cfg), trained.checkpoint_sha256,
                                 precision)

    def predict(datamodule):
        trainer = L.Trainer(logger=False, enable_checkpointing=False, enable_model_summary=False,
                            enable_progress_bar=sys.stderr.isatty(), accelerator="cpu", devices=1,
                            precision=INFERENCE_PRECISIONS[precision])  # autocast around predict_step only
        return gather_predictions(predict_all(trainer, trained.module, datamodule), datamodule)

    fields = {"experiment": summary.experiment, "seed": summary.seed, "budget": summary.budget,
              "choices": summary.choices,
              "source": {"run_dir": str(trained.run_dir), "config_hash": trained.identity,
                         "checkpoint_sha256": trained.checkpoint_sha256 or None, "data": summary.data}}
    return Source(identity, fields, Path(str(summary.budget)) / "evaluate" / trained.run_dir.name,
                  trained.points_per_patch, int(trained.cfg.datamodule.batch_size), predict,
                  OmegaConf.to_container(trained.cfg.datamodule.ball) if trained.cfg.datamodule.get("ball") else None,
                  int(trained.cfg.datamodule.seed))


def external_source(cfg: DictConfig) -> Source:
    directory = Path(cfg.normals_dir)
    if not directory.is_dir():
        raise ConfigError(f"normals_dir={directory}: no such folder")
    if not cfg.label or not cfg.budget_name:
        raise ConfigError("normals_dir=... needs label=NAME (the table column's `external`) and budget_name=NAME "
                          "(the budget whose tables it joins, e.g. cpu)")
    for key in ("label", "budget_name"):  # they become folder names under runs_dir
        plain_name(cfg, key)

    # The results' bytes are part of the identity: other files in the same folder are another evaluation.
    digest = hashlib.sha256()
    for path in sorted([*directory.glob("*.normals"), *directory.glob("*.pidx")]):
        try:
            digest.update(path.name.encode() + b"\0" + path.read_bytes())
        except OSError as err:  # a folder, a dangling link, an unreadable file
            raise ConfigError(f"{path}: cannot read ({err.strerror}); normals_dir must hold readable files") from None
    identity = external_inputs(cfg.label, digest.hexdigest(), data_inputs(cfg.data), _eval_points(cfg))
    fields = {"experiment": "external", "seed": None, "budget": cfg.budget_name, "choices": {"external": cfg.label},
              "source": {"normals_dir": str(directory), "label": cfg.label}}
    return Source(identity, fields, Path(cfg.budget_name) / "external" / cfg.label, 1, 64,
                  functools.partial(read_normals, directory))


def read_normals(directory: Path, datamodule) -> dict[str, np.ndarray]:
    """Another method's NAME.normals (with NAME.pidx where there is one) at each test shape's evaluation points."""
    from ablate.data.pcpnet import PCPNetFormatError, check_directions, check_indices, parse_table

    predicted = {}
    for name in datamodule.test_names:
        path = directory / f"{name}.normals"
        if not path.is_file():
            raise ConfigError(f"{path}: missing; {directory} must hold NAME.normals for every test shape")
        try:
            normals = check_directions(path, parse_table(path, 3, np.float64))
            pidx_path = path.with_suffix(".pidx")
            n = len(datamodule.cloud(name).points)
            index = (check_indices(pidx_path, parse_table(pidx_path, 1, np.int64), n) if pidx_path.is_file()
                     else np.arange(n))
        except PCPNetFormatError as err:
            raise ConfigError(str(err)) from None
        if len(index) != len(normals):
            raise ConfigError(f"{path}: {len(normals)} normals for {len(index)} points "
                              f"({'its .pidx' if pidx_path.is_file() else 'the cloud'})")
        position = {int(i): row for row, i in enumerate(index)}
        wanted = datamodule.eval_indices(name)
        lacking = [int(i) for i in wanted if int(i) not in position]
        if lacking:
            raise ConfigError(f"{path}: no normal for {len(lacking)} evaluation points (first: point {lacking[0]})")
        predicted[name] = normals[[position[int(i)] for i in wanted]].astype(np.float32)
    return predicted


def evaluate(cfg: DictConfig) -> Summary | None:
    """Evaluate the source into its folder; its summary, or None if it was complete."""
    from ablate.data.benchmark import benchmark_record, ensure_benchmark
    from ablate.data.fetch import located_or_refused
    from ablate.data.datamodule import PatchDataModule
    from ablate.data.protected import protected_folder
    from ablate.pipeline.scoring import claimed, score_and_record

    if (cfg.run is None) == (cfg.normals_dir is None):
        raise ConfigError("give run=RUN_DIR (a trained run) or normals_dir=DIR label=NAME budget_name=NAME (another method's results)")
    source = trained_source(cfg) if cfg.run is not None else external_source(cfg)
    run_dir = Path(cfg.runs_dir) / cfg.data.name / f"{source.folder}-{identity_hash(source.identity)}"
    protected = protected_folder(run_dir)
    if protected is not None:  # before the folder is claimed: nothing is written there
        raise ConfigError(f"runs_dir={cfg.runs_dir}: the evaluation's folder {run_dir} would be {protected}; "
                          "give runs_dir a folder outside it")
    with claimed(run_dir, source.identity, force=boolean(cfg, "force", default=False)) as run:
        if run.skipped:
            return None
        summary = run.start({**source.fields, "data": {"name": cfg.data.name}})
        # A PCPNet folder is read as it is (an evaluation needs only its test lists), or the fetched copy.
        root = ensure_benchmark(cfg.data) if cfg.data.kind != "pcpnet" else \
            located_or_refused("data.root", cfg.data.root, "pcpnet")
        summary.data = benchmark_record(cfg.data.name, root)
        datamodule = PatchDataModule(root, points_per_patch=source.points_per_patch, patches_per_shape=1,
                                     batch_size=source.batch_size, eval_points=_eval_points(cfg), ball=source.ball,
                                     seed=source.seed)
        datamodule.setup("predict")
        datamodule.check_sizes("the model's patch size r", "eval_points")
        return score_and_record(run, source.predict(datamodule), datamodule)
