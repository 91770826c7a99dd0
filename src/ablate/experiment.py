"""One experiment, start to end: data -> estimator -> (train) -> predict -> evaluate -> run folder."""

from __future__ import annotations

import contextlib
import logging
import os
import sys
from collections.abc import Mapping
from pathlib import Path

import hydra
import lightning as L
import numpy as np
import torch
from lightning.pytorch.callbacks import Callback, LearningRateMonitor, ProgressBar, TQDMProgressBar
from lightning.pytorch.loggers import TensorBoardLogger
from lightning.pytorch.utilities import rank_zero_only
from omegaconf import DictConfig, OmegaConf
from tqdm.contrib.logging import logging_redirect_tqdm

from ablate.checks import validate, validate_driving
from ablate.config import ConfigError, boolean, integer
from ablate.data.benchmark import benchmark_record, ensure_benchmark
from ablate.data.pcpnet import SPLIT_LABELS
from ablate.distributed import patient_rank_observer
from ablate.evaluation import evaluate_shapes
from ablate.lit import NormalEstimationModule, gather_predictions, predict_all
from ablate.runs.atomic import atomic_write_text
from ablate.runs.checkpoints import checkpoint_callbacks, resume_point
from ablate.runs.identity import identity_hash, identity_inputs, selected_choices
from ablate.runs.lifecycle import RunLifecycle
from ablate.runs.schema import RESOLVED_CONFIG, Summary

log = logging.getLogger(__name__)


def run_experiment(cfg: DictConfig, run_dir: Path, choices: Mapping[str, str],
                   launch_files: Mapping[str, str] | None = None) -> Summary | None:
    """Runs `cfg` into `run_dir`; returns its summary, or None if it was already complete.

    choices: the config group choices (Hydra's ``runtime.choices``), recorded in the summary;
    launch_files: files for ``.hydra/`` (composed config, overrides), written once the folder
    is known to be this run's. Raises RunFolderError, without touching the folder, when another
    process uses it or another config's run is in it; any other failure is recorded in it.
    """
    run_dir = Path(run_dir)
    inputs = identity_inputs(cfg)
    validate_driving(cfg)
    threads = torch.get_num_threads()
    pin_threads(cfg)
    try:
        return _run(cfg, run_dir, inputs, choices, launch_files)
    finally:
        torch.set_num_threads(threads)  # a library caller's setting, as it was


def _run(cfg: DictConfig, run_dir: Path, inputs: dict, choices: Mapping[str, str],
         launch_files: Mapping[str, str] | None) -> Summary | None:
    if rank_zero_only.rank != 0:
        # A process of a multi-device run other than the first (started by Lightning, or by the
        # cluster): it trains and predicts its share beside rank 0, which holds the run folder
        # and writes everything in it.
        identity = identity_hash(inputs)
        resume = resume_point(run_dir, identity) if inputs["learned"] else None
        module, datamodule, trainer, _ = _build(cfg, run_dir, identity)
        if module.trainable:
            train(trainer, module, datamodule, run_dir, resume)
        predict_all(trainer, module, datamodule)
        return None
    with RunLifecycle(run_dir, inputs, force=boolean(cfg, "force", default=False)) as run:
        if run.skipped:
            return None
        # Checked before anything is written: a foreign or damaged checkpoint leaves the folder as it was.
        resume = resume_point(run_dir, run.identity) if inputs["learned"] else None
        summary = run.start({"experiment": cfg.get("name"), "seed": cfg.get("seed"),
                             "budget": OmegaConf.select(cfg, "budget.name"),
                             "data": {"name": OmegaConf.select(cfg, "data.name")},
                             "choices": {k: v for k, v in choices.items() if not k.startswith("hydra")}}, launch_files)
        validate(cfg)
        atomic_write_text(run_dir / RESOLVED_CONFIG, OmegaConf.to_yaml(cfg, resolve=True))
        module, datamodule, trainer, root = _build(cfg, run_dir, run.identity)
        summary.data = benchmark_record(cfg.data.name, root)
        figure_shapes = _figure_shapes(cfg, datamodule)  # checked before any training
        log_settings(trainer, summary)
        if module.trainable:
            train(trainer, module, datamodule, run_dir, resume)
            summary.validation = last_validation(trainer, module, datamodule)
        predicted = gather_predictions(predict_all(trainer, module, datamodule), datamodule)
        _refuse_non_finite(predicted)
        truth = {name: datamodule.cloud(name).normals[datamodule.eval_indices(name)] for name in datamodule.test_names}
        # One row per (split, shape) at all of its evaluation points: gather_predictions refuses any
        # shape whose predictions do not cover its evaluation points, evaluate_shapes any missing shape.
        per_shape = evaluate_shapes(predicted, truth, datamodule.splits)
        write_figures(run_dir, figure_shapes, datamodule, predicted, truth, module, trainer)
        summary = run.finish(per_shape, predicted, datamodule)
        log_final(trainer, summary)
        return summary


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


def _build(cfg: DictConfig, run_dir: Path, identity: str):
    """(module, datamodule, trainer, benchmark root) of a run, every setting checked; the same in
    every process of a multi-device run."""
    # Seed before the network is built, so its initial weights depend on the seed alone and not
    # on what ran earlier in the process (a multirun runs its jobs one after another in one process).
    L.seed_everything(int(cfg.seed), workers=True, verbose=False)
    module = NormalEstimationModule.from_config(cfg)
    if module.trainable:
        try:  # built once here, so that a bad value is named before any data is read
            module.configure_optimizers()
        except Exception as err:  # noqa: BLE001 - torch raises many kinds for bad settings
            raise ConfigError(f"optimizer/scheduler settings ({_given(cfg, 'optimizer', 'scheduler')}): {err}") from None
    if module.trainable != cfg.learned:
        raise ConfigError(
            f"learned={cfg.learned} but the estimator has {'' if module.trainable else 'no '}parameters to train: "
            f"set learned={str(module.trainable).lower()}"
        )

    root = ensure_benchmark(cfg.data)
    datamodule = hydra.utils.instantiate(cfg.datamodule, root=str(root))
    datamodule.setup("fit")
    datamodule.check_sizes("points_per_patch (neighbors + 1 for classic runs)", "datamodule.eval_points")

    loggers = _group(cfg, "logger", save_dir=str(run_dir))
    callbacks = _group(cfg, "callbacks")
    strays = [type(c).__name__ for c in callbacks if not isinstance(c, Callback)]
    if strays:
        raise ConfigError(f"callbacks: {', '.join(strays)} is not a Lightning Callback; give callbacks.NAME._target_ "
                          "a lightning.pytorch.callbacks.Callback subclass")
    if not loggers:  # a learning-rate monitor has nowhere to log to: Lightning would refuse the run
        callbacks = [c for c in callbacks if not isinstance(c, LearningRateMonitor)]
    try:
        trainer = _trainer(cfg, run_dir, identity, loggers, callbacks)
    except Exception as err:  # noqa: BLE001 - Lightning raises many kinds for bad trainer settings
        raise ConfigError(f"trainer settings ({_given(cfg, 'trainer')}): {_reason(err)}") from None
    _check_nodes(trainer)
    return module, datamodule, trainer, root


def _check_nodes(trainer: L.Trainer) -> None:
    """A run on several nodes waits, silently and without end, until every node has joined: one
    that cannot be joined is refused, and the wait is announced."""
    from lightning.fabric.plugins.environments import LightningEnvironment

    nodes = trainer.num_nodes
    environment = getattr(trainer.strategy, "cluster_environment", None)
    if nodes <= 1 or environment is None:
        return
    # Lightning's own environment (no SLURM, torchrun, LSF, MPI or Kubeflow job): without
    # MASTER_PORT each node picks a free port of its own, so no other node can ever join.
    if isinstance(environment, LightningEnvironment) and "MASTER_PORT" not in os.environ:
        raise ConfigError(f"trainer.num_nodes={nodes}: no other node can join this one (MASTER_PORT is not set, and "
                          "no SLURM or torchrun job starts them); set MASTER_ADDR (node 0's address), MASTER_PORT and "
                          "NODE_RANK on every node, or run under SLURM or torchrun; on one machine leave "
                          "trainer.num_nodes out")
    if trainer.local_rank == 0:
        log.info("trainer.num_nodes=%d: waiting until every node (%d process(es) each) has joined at %s:%d "
                 "(MASTER_ADDR:MASTER_PORT; this node: NODE_RANK=%d)", nodes, trainer.num_devices,
                 environment.main_address, environment.main_port, environment.node_rank())


def _given(cfg: DictConfig, *groups: str) -> str:
    """``group.key=value; ...`` of the settings of ``groups`` (not their ``_target_``), for a message."""
    return "; ".join(f"{group}.{key}={value!r}" for group in groups
                     for key, value in OmegaConf.to_container(cfg.get(group) or {}, resolve=True).items()
                     if not key.startswith("_"))


def _cause(err: BaseException) -> BaseException:
    """The error that says what went wrong: Hydra wraps the error of the object it builds."""
    while err.__cause__ is not None:
        err = err.__cause__
    return err


def _reason(err: Exception) -> str:
    """The first line of what ``err``'s cause says."""
    cause = _cause(err)
    return (str(cause).splitlines() or [type(cause).__name__])[0]


def _trainer(cfg: DictConfig, run_dir: Path, identity: str, loggers: list, callbacks: list) -> L.Trainer:
    bar = OmegaConf.select(cfg, "trainer.enable_progress_bar", default=sys.stderr.isatty())
    if bar and not any(isinstance(callback, ProgressBar) for callback in callbacks):
        # tqdm's bar, whatever is installed: Lightning would take rich's where rich is (W&B and
        # MLflow bring it), and log lines are written above a tqdm bar (train()), not into it.
        callbacks = [*callbacks, TQDMProgressBar()]
    return hydra.utils.instantiate(
        cfg.trainer,
        default_root_dir=str(run_dir),
        logger=loggers or False,
        callbacks=[*checkpoint_callbacks(run_dir, identity, OmegaConf.select(cfg, "checkpoint.every_n_train_steps")),
                   *callbacks],
        enable_checkpointing=True,
        enable_progress_bar=bar,
        # Lightning's table of modules (with an empty FLOPs column): the progress callback's first
        # line gives the parameters instead.
        enable_model_summary=OmegaConf.select(cfg, "trainer.enable_model_summary", default=False),
        use_distributed_sampler=False,  # the datamodule's batch plans shard themselves (they own the epoch's draw)
    )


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
    """The trained network's {rmse (degrees), pgp10} on the validation shapes: what a search may
    minimise without looking at the test splits. A run resumed after its last epoch validates again."""
    if "val/rmse" not in trainer.callback_metrics:
        trainer.validate(module, datamodule=datamodule, verbose=False)
    return {name: float(trainer.callback_metrics[f"val/{name}"]) for name in ("rmse", "pgp10")}


def _figure_shapes(cfg: DictConfig, datamodule) -> list[str]:
    """The test shapes that get pictures (``figures.shapes``)."""
    chosen = OmegaConf.select(cfg, "figures.shapes", default=[])
    if chosen == "first":
        return datamodule.test_names[:1]
    if chosen == "all":
        return list(datamodule.test_names)
    if not OmegaConf.is_list(chosen) and not isinstance(chosen, list):
        raise ConfigError(f"figures.shapes={chosen!r}: expected first, all, [] or a list of test shape names")
    unknown = [name for name in chosen if name not in datamodule.test_names]
    if unknown:
        raise ConfigError(f"figures.shapes: {', '.join(map(str, unknown))} not among the test shapes "
                          f"(e.g. {', '.join(datamodule.test_names[:3])})")
    return list(chosen)


def write_figures(run_dir: Path, names: list[str], datamodule, predicted: dict, truth: dict, module, trainer) -> None:
    """figures/NAME_errors.png and .ply, and for a learned run NAME_patch.png (the patch of its worst
    point); TensorBoard gets the same images."""
    from ablate import figures
    from ablate.evaluation import angle_errors

    boards = [logger.experiment for logger in trainer.loggers if isinstance(logger, TensorBoardLogger)]
    out = run_dir / "figures"

    def emit(fig, tag: str, path: Path) -> None:
        figures.save(fig, path)
        if boards:  # the written PNG itself: drawing the figure again for TensorBoard took as long as the PNG
            from PIL import Image

            with Image.open(path) as png:
                image = np.asarray(png.convert("RGB"))
            for board in boards:
                board.add_image(tag, image, trainer.global_step, dataformats="HWC")

    for name in names:
        cloud, index = datamodule.cloud(name), datamodule.eval_indices(name)
        errors = angle_errors(predicted[name], truth[name])
        title = figures.shape_title(name, figures.split_label(name, datamodule.splits))
        emit(figures.error_map(cloud.points, index, errors, title), f"errors/{name}", out / f"{name}_errors.png")
        figures.write_error_ply(out / f"{name}_errors.ply", cloud.points[index], errors)
        if module.trainable:
            worst = index[int(np.argmax(errors))]
            patches = datamodule.store.extractor(name).extract(np.array([worst]), datamodule.r)
            module.eval()
            with torch.no_grad():
                result = module.estimator(patches.points)
            selected = None if result.selected_index is None else result.selected_index[0].numpy()
            fig = figures.patch_view(result.patch_points[0].numpy(), result.updated_points[0].numpy(),
                                     result.weights[0].numpy(), selected,
                                     f"{title}, point {worst} (its largest error, {errors.max():.1f}°)")
            emit(fig, f"patch/{name}", out / f"{name}_patch.png")
    for board in boards:
        board.flush()


OPTIONAL_LOGGERS = ("mlflow", "wandb")  # the loggers with an extra of their own in pyproject.toml


def _group(cfg: DictConfig, group: str, **kwargs) -> list:
    """The objects of a config group of named entries (``logger``, ``callbacks``), built."""
    built = []
    for name, node in (cfg.get(group) or {}).items():
        try:
            built.append(hydra.utils.instantiate(node, **kwargs))
        except Exception as err:  # noqa: BLE001 - a missing optional package, a bad key
            cause, reason, hint = _cause(err), _reason(err), ""
            if isinstance(cause, ModuleNotFoundError):
                hint = (f"; install it (pip install \"ablate[{name}]\") or choose another logger" if name in OPTIONAL_LOGGERS
                        else "; is its module on PYTHONPATH?")
            raise ConfigError(f"{group}.{name} ({node.get('_target_')}): {reason}{hint}") from None
    return built


def _hyperparameters(summary: Summary) -> dict:
    """The run's choices and settings as one flat dict of hyper-parameters."""
    return {**{f"choice/{k}": v for k, v in selected_choices(summary.choices).items()},
            **summary.settings, "seed": summary.seed}


def log_settings(trainer: L.Trainer, summary: Summary) -> None:
    """Give every logger the run's choices and settings as hyper-parameters (hparams.yaml)."""
    for logger in trainer.loggers:
        logger.log_hyperparams(_hyperparameters(summary))


def split_tag(split: str) -> str:
    """A split's readable name as a metric key every logger takes (MLflow's names allow no ``(``,
    ``=`` or ``σ``): ``0.00125`` -> ``low_noise``, ``Gradient`` -> ``gradient``."""
    return SPLIT_LABELS.get(split, split).split(" (")[0].lower().replace(" ", "_")


def log_final(trainer: L.Trainer, summary: Summary) -> None:
    """Give every logger the run's final test metrics (Average and per-split RMSE, the splits by
    :func:`split_tag`)."""
    metrics = {f"test/{metric}": value for metric, value in summary.average.items()}
    metrics.update({f"test/{split_tag(split)}/rmse": v["rmse"] for split, v in summary.splits.items()})
    for logger in trainer.loggers:
        if isinstance(logger, TensorBoardLogger):
            # Its HParams view pairs the settings with these metrics in one record, written once they
            # exist: a placeholder value at the start would stay in the run as a second value of each.
            logger.log_hyperparams(_hyperparameters(summary), metrics, step=trainer.global_step)
        else:
            logger.log_metrics(metrics, step=trainer.global_step)
        logger.save()
        logger.finalize("success")
