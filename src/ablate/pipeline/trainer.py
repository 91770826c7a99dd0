"""A training run's Lightning objects, built from its config: the module, the datamodule, the
loggers and callbacks (config groups of named entries) and the trainer, every bad setting a
one-line ConfigError naming it."""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path

import hydra
import lightning as L
from lightning.pytorch.callbacks import Callback, LearningRateMonitor, ProgressBar, TQDMProgressBar
from omegaconf import DictConfig, OmegaConf

from ablate.core.config import ConfigError
from ablate.pipeline.checks import cause, given, reason
from ablate.data.benchmark import ensure_benchmark
from ablate.model.lit import NormalEstimationModule
from ablate.model.precision import warn_where_emulated
from ablate.runs.checkpoints import AtomicCheckpointIO, checkpoint_callbacks

log = logging.getLogger("ablate.pipeline.train")


def build(cfg: DictConfig, run_dir: Path, identity: str):
    """(module, datamodule, trainer, benchmark root) of a run, every setting checked; the same in
    every process of a multi-device run."""
    # Seed before the network is built, so its initial weights depend on the seed alone and not
    # on what ran earlier in the process (a multirun runs its jobs one after another in one process).
    L.seed_everything(int(cfg.seed), workers=True, verbose=False)
    module = NormalEstimationModule.from_config(cfg)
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
        raise ConfigError(f"trainer settings ({given(cfg, 'trainer')}): {reason(err)}") from None
    _check_nodes(trainer)
    if trainer.precision == "bf16-mixed" and trainer.strategy.root_device.type == "cpu" and trainer.is_global_zero:
        warn_where_emulated("trainer.precision=bf16-mixed")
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


def _trainer(cfg: DictConfig, run_dir: Path, identity: str, loggers: list, callbacks: list) -> L.Trainer:
    bar = OmegaConf.select(cfg, "trainer.enable_progress_bar", default=sys.stderr.isatty())
    if bar and not any(isinstance(callback, ProgressBar) for callback in callbacks):
        # tqdm's bar, whatever is installed: Lightning would take rich's where rich is (W&B and
        # MLflow bring it), and log lines are written above a tqdm bar (train()), not into it.
        callbacks = [*callbacks, TQDMProgressBar()]
    plugins = [*(OmegaConf.select(cfg, "trainer.plugins", default=None) or []), AtomicCheckpointIO()]
    return hydra.utils.instantiate(
        cfg.trainer,
        plugins=plugins,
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


OPTIONAL_LOGGERS = ("mlflow", "wandb")  # the loggers with an extra of their own in pyproject.toml


def _group(cfg: DictConfig, group: str, **kwargs) -> list:
    """The objects of a config group of named entries (``logger``, ``callbacks``), built."""
    built = []
    for name, node in (cfg.get(group) or {}).items():
        try:
            built.append(hydra.utils.instantiate(node, **kwargs))
        except Exception as err:  # noqa: BLE001 - a missing optional package, a bad key
            hint = ""
            if isinstance(cause(err), ModuleNotFoundError):
                hint = (f"; install it (pip install \"ablate[{name}]\") or choose another logger" if name in OPTIONAL_LOGGERS
                        else "; is its module on PYTHONPATH?")
            raise ConfigError(f"{group}.{name} ({node.get('_target_')}): {reason(err)}{hint}") from None
    return built


