"""What a run gives its loggers (its choices and settings as hyper-parameters, its final test
metrics), and Lightning's MLflow and W&B loggers fixed for many runs sharing one store or one
process (conf/logger/mlflow.yaml, conf/logger/wandb.yaml)."""

from __future__ import annotations

from contextlib import nullcontext
from pathlib import Path

import lightning as L
from filelock import FileLock
from lightning.pytorch.loggers import MLFlowLogger as LightningMLFlowLogger
from lightning.pytorch.loggers import TensorBoardLogger
from lightning.pytorch.loggers import WandbLogger as LightningWandbLogger

from ablate.core.splits import SPLIT_LABELS
from ablate.runs.identity import selected_choices
from ablate.runs.schema import Summary

SQLITE = "sqlite:///"


class MLFlowLogger(LightningMLFlowLogger):
    """Lightning's MLFlowLogger, whose MLflow run is tagged with its run folder (``save_dir``,
    which the runner gives every logger) and is created while other processes wait.

    Runs that start at once on a new SQLite store (a parallel sweep) would each create its tables
    and the experiment, and fail ("table experiments already exists"): a lock file beside the
    store lets one process at a time create them and its MLflow run.
    """

    def __init__(self, *, tracking_uri: str, save_dir: str | None = None, tags: dict | None = None, **kwargs):
        import mlflow  # noqa: F401 - if it is missing, the error comes before any folder or lock is made

        lock = None
        if tracking_uri.startswith(SQLITE):
            store = Path(tracking_uri.removeprefix(SQLITE))
            store.parent.mkdir(parents=True, exist_ok=True)
            lock = FileLock(f"{store}.lock")
        with lock or nullcontext():
            tags = {**(tags or {}), **({"run_dir": str(save_dir)} if save_dir else {})}
            super().__init__(tracking_uri=tracking_uri, tags=tags, **kwargs)
            _ = self.experiment  # the experiment and this run, created now


class WandbLogger(LightningWandbLogger):
    """Lightning's WandbLogger, one W&B run per ablate run: Lightning logs into any W&B run still
    open in the process, and in a multirun (jobs one after another in one process) that is the
    previous job's, which this finishes first. A W&B run the caller opened is left to it."""

    _opened = None  # the W&B run the last of these loggers created

    @property
    def experiment(self):
        import wandb

        if self._experiment is None and wandb.run is not None and wandb.run is WandbLogger._opened:
            wandb.finish()
        creates = self._experiment is None and wandb.run is None
        run = super().experiment
        if creates:
            WandbLogger._opened = run
        return run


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
