"""One training run, start to end: checked config -> claimed folder -> data, estimator, trainer ->
(train) -> predict -> score and record (ablate.pipeline.scoring)."""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Mapping
from pathlib import Path

import lightning as L
import numpy as np
import torch
from lightning.pytorch.utilities import rank_zero_only
from omegaconf import DictConfig, OmegaConf
from tqdm.contrib.logging import logging_redirect_tqdm

from ablate.core.atomic import atomic_write_text
from ablate.core.config import ConfigError, boolean, integer
from ablate.data.benchmark import benchmark_record
from ablate.model.lit import NormalEstimationModule, gather_predictions, predict_all
from ablate.pipeline.checks import checked_run
from ablate.pipeline.distributed import patient_rank_observer
from ablate.pipeline.figures import figure_shapes, write_figures
from ablate.pipeline.scoring import claimed, score_and_record
from ablate.pipeline.tracking import log_final, log_settings
from ablate.pipeline.trainer import build
from ablate.runs.checkpoints import resume_point
from ablate.runs.identity import identity_hash
from ablate.runs.schema import RESOLVED_CONFIG, Summary

log = logging.getLogger(__name__)


def run_experiment(cfg: DictConfig, run_dir: Path, choices: Mapping[str, str],
                   launch_files: Mapping[str, str] | None = None) -> Summary | None:
    """Runs `cfg` into `run_dir`; returns its summary, or None if it was already complete.

    choices: the config group choices (Hydra's ``runtime.choices``), recorded in the summary;
    launch_files: files for ``.hydra/``, written once the folder is known to be this run's. A bad
    setting is refused before the folder is touched; so is a folder another process uses or
    another config's run is in (RunFolderError); any other failure is recorded in it.
    """
    cfg, inputs = checked_run(cfg)
    threads = torch.get_num_threads()
    pin_threads(cfg)
    try:
        if rank_zero_only.rank != 0:
            return _follow(cfg, Path(run_dir), inputs)
        return _run(cfg, Path(run_dir), inputs, choices, launch_files)
    finally:
        torch.set_num_threads(threads)  # a library caller's setting, as it was


def _run(cfg: DictConfig, run_dir: Path, inputs: dict, choices: Mapping[str, str],
         launch_files: Mapping[str, str] | None) -> Summary | None:
    with claimed(run_dir, inputs, force=boolean(cfg, "force", default=False)) as run:
        if run.skipped:
            return None
        # Checked before anything is written: a foreign or damaged checkpoint leaves the folder as it was.
        resume = resume_point(run_dir, run.identity) if inputs["learned"] else None
        summary = run.start({"experiment": cfg.get("name"), "seed": cfg.get("seed"),
                             "budget": OmegaConf.select(cfg, "budget.name"),
                             "data": {"name": OmegaConf.select(cfg, "data.name")},
                             "choices": {k: v for k, v in choices.items() if not k.startswith("hydra")}}, launch_files)
        atomic_write_text(run_dir / RESOLVED_CONFIG, OmegaConf.to_yaml(cfg))
        module, datamodule, trainer, root = build(cfg, run_dir, run.identity)
        summary.data = benchmark_record(cfg.data.name, root)
        shapes = figure_shapes(cfg, datamodule)  # checked before any training
        log_settings(trainer, summary)
        if module.trainable:
            train(trainer, module, datamodule, run_dir, resume)
            summary.validation = last_validation(trainer, module, datamodule)
        predicted = gather_predictions(predict_all(trainer, module, datamodule), datamodule)
        _refuse_non_finite(predicted)
        summary = score_and_record(run, predicted, datamodule, on_scored=lambda truth: write_figures(
            run_dir, shapes, datamodule, predicted, truth, module, trainer))
        log_final(trainer, summary)
        return summary


def _follow(cfg: DictConfig, run_dir: Path, inputs: dict) -> None:
    """A process of a multi-device run other than the first (started by Lightning, or by the
    cluster): it trains and predicts its share beside rank 0, which holds the run folder and
    writes everything in it."""
    identity = identity_hash(inputs)
    resume = resume_point(run_dir, identity) if inputs["learned"] else None
    module, datamodule, trainer, _ = build(cfg, run_dir, identity)
    if module.trainable:
        train(trainer, module, datamodule, run_dir, resume)
    predict_all(trainer, module, datamodule)


def _refuse_non_finite(predicted: dict[str, np.ndarray]) -> None:
    broken = {name: int((~np.isfinite(normals)).any(axis=1).sum()) for name, normals in predicted.items()}
    if any(broken.values()):
        first = next(name for name, count in broken.items() if count)
        raise RuntimeError(
            f"the estimator predicted non-finite normals for {sum(broken.values())} points (first in {first}): "
            "its weights are broken (a diverged training or a damaged checkpoint)"
        )


def pin_threads(cfg: DictConfig) -> int:
    """Set torch's intra-op threads to ``threads`` (null: every CPU this process may use).

    Float sums depend on how many threads split them, and Hydra's launchers leave different
    counts behind (joblib's workers get OMP_NUM_THREADS = CPUs / jobs): without this, a run's
    numbers would depend on how it was launched. The count is recorded in summary.json
    (machine.torch_threads).
    """
    if cfg.get("threads") is None:
        threads = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
        devices = OmegaConf.select(cfg, "trainer.devices")
        if isinstance(devices, int) and devices > 1:  # the processes of one multi-device run share the CPUs
            threads = max(1, threads // devices)
    else:
        threads = integer(cfg, "threads", 1, hint=", or null (every CPU this process may use)")
    torch.set_num_threads(threads)
    return threads


def train(trainer: L.Trainer, module: NormalEstimationModule, datamodule, run_dir: Path,
          resume: tuple[Path, dict] | None) -> None:
    """Fit, from ``resume`` (checkpoints.resume_point) if given; refuses a training that takes no step."""
    batches = len(datamodule.train_dataloader())
    if batches == 0:
        raise ConfigError(
            f"the training set yields no full batch: {len(datamodule.train_names)} training clouds x "
            f"datamodule.patches_per_shape={datamodule.patches_per_shape} patches < "
            f"datamodule.batch_size={datamodule.batch_size}; lower the batch size or draw more patches"
        )
    world = trainer.world_size
    if world > 1:  # every process needs a batch of each loop: Lightning stops on an empty one
        counts = {"training": batches, "validation": len(datamodule.val_dataloader()),
                  "test": len(datamodule.test_dataloader())}
        short = {loop: count for loop, count in counts.items() if count < world}
        if short:
            loop, count = next(iter(short.items()))
            raise ConfigError(f"trainer.devices={world}: the {count} {loop} batches per epoch do not give each of "
                              f"{world} processes one; use fewer devices or a smaller datamodule.batch_size")
    if resume is not None:
        log.info("resuming %s from %s (saved in epoch %d at step %d)", run_dir, resume[0].relative_to(run_dir),
                 resume[1]["epoch"], resume[1]["step"])
    # With a progress bar on the console, log lines are written above it (tqdm.write), not into it.
    with (logging_redirect_tqdm() if trainer.progress_bar_callback is not None else contextlib.nullcontext(),
          patient_rank_observer()):
        try:
            # Lightning loads the checkpoint again: weights only there too, even under
            # TORCH_FORCE_NO_WEIGHTS_ONLY_LOAD=1 or if the file was replaced since resume_point checked it.
            trainer.fit(module, datamodule=datamodule, ckpt_path=str(resume[0]) if resume else None, weights_only=True)
        except RuntimeError as err:
            # gloo's words for a peer that died (killed, out of memory): say which run and how it goes on.
            if world > 1 and "closed by peer" in str(err):
                raise RuntimeError(f"another process of this {world}-process run stopped ({str(err).splitlines()[0]}); "
                                   f"its log is {run_dir}/train_ddp_process_N.log; the same command resumes from "
                                   "the last checkpoint") from err
            raise
    if trainer.global_step == 0:
        raise RuntimeError("training took no optimizer step (see the trainer settings); the network is untrained")


def last_validation(trainer: L.Trainer, module: NormalEstimationModule, datamodule) -> dict[str, float]:
    """The trained network's {rmse (degrees), pgp10_percent} on the validation shapes: what a search may
    minimise without looking at the test splits. A run resumed after its last epoch validates again."""
    if "val/rmse" not in trainer.callback_metrics:
        trainer.validate(module, datamodule=datamodule, verbose=False)
    return {name: float(trainer.callback_metrics[f"val/{name}"]) for name in ("rmse", "pgp10_percent")}


