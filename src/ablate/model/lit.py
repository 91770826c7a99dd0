"""The LightningModule: trains a NormalEstimator with its loss and predicts
world-frame normals for evaluation. Classic (parameter-free) estimators use
the same predict path without training."""

from __future__ import annotations

import itertools
import signal
from collections.abc import Callable

import hydra
import lightning as L
import numpy as np
import torch
from torch import nn
from torchmetrics import MeanMetric

from ablate.core.stopped import Stopped
from ablate.geometry.frames import to_world
from ablate.model.estimator import build_estimator
from ablate.model.precision import full_precision


def unoriented_angle_deg(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Angle between unit vectors up to sign, degrees. a, b: (B, 3) -> (B,)."""
    cos = (a * b).sum(-1).abs().clamp(max=1.0)
    return torch.rad2deg(torch.arccos(cos))


class NormalEstimationModule(L.LightningModule):
    """Wraps an estimator (model/estimator.py) and its loss for Lightning.

    optimizer / scheduler are factories (Hydra ``_partial_``) taking the
    parameters / the optimizer; scheduler may be None.
    """

    def __init__(
        self,
        estimator: nn.Module,
        loss: nn.Module | None = None,
        optimizer: Callable | None = None,
        scheduler: Callable | None = None,
    ):
        super().__init__()
        self.estimator = estimator
        self.loss = loss
        self.optimizer_factory = optimizer
        self.scheduler_factory = scheduler
        self._epoch_weights: list[torch.Tensor] = []
        # Means over every validation point, whatever the batches (and, under DDP, the ranks).
        self.val_squared_angle = MeanMetric()
        self.val_within_10 = MeanMetric()

    @classmethod
    def from_config(cls, cfg) -> NormalEstimationModule:
        """The module a composed config describes: its estimator groups, loss, optimizer, scheduler;
        with ``compile: true`` the backbone compiled in place by torch.compile (its parameter
        names, and so its checkpoints, unchanged)."""
        estimator = build_estimator(cfg)
        if cfg.get("compile") and estimator.backbone is not None:
            estimator.backbone.compile()
        return cls(
            estimator,
            loss=hydra.utils.instantiate(cfg.loss),
            optimizer=hydra.utils.instantiate(cfg.optimizer),
            scheduler=hydra.utils.instantiate(cfg.scheduler),
        )

    @property
    def trainable(self) -> bool:
        return self.estimator.trainable

    def forward(self, points: torch.Tensor):
        return self.estimator(points)

    def training_step(self, batch, batch_idx):
        out = self.estimator(batch["points"])
        losses = self.loss(out, batch["normal"], batch.get("point_normals"))
        if not torch.isfinite(losses["total"]):
            # Stop here: the weights are about to become NaN, and every later number would be noise.
            raise FloatingPointError(
                f"the training loss is {losses['total'].item()} at epoch {self.current_epoch}, step "
                f"{self.global_step}: the training diverged (lower optimizer.lr?)"
            )
        batch_size = batch["points"].shape[0]
        self.log_dict({f"train/{k}": v for k, v in losses.items()}, batch_size=batch_size, prog_bar=False)
        self.log("train/loss", losses["total"], batch_size=batch_size, prog_bar=True)
        if batch_idx == 0:
            self._epoch_weights.append(out.weights.detach().flatten().cpu())
        return losses["total"]

    def on_train_epoch_end(self):
        experiment = getattr(self.logger, "experiment", None)
        if self._epoch_weights and hasattr(experiment, "add_histogram"):
            experiment.add_histogram("train/weights", torch.cat(self._epoch_weights), self.current_epoch)
        self._epoch_weights.clear()

    def validation_step(self, batch, batch_idx):
        out = self.estimator(batch["points"], fitted_only=True)
        angle = unoriented_angle_deg(out.normal, batch["normal"])
        self.val_squared_angle.update(angle.pow(2))
        self.val_within_10.update((angle < 10).float())

    def on_validation_epoch_end(self):
        # The RMSE of the whole validation set: the root of the mean over all its points. The
        # metrics' compute() already reduces over the processes of a multi-device run, so every
        # rank logs the same value (sync_dist only says so to Lightning).
        self.log("val/rmse", self.val_squared_angle.compute().sqrt(), prog_bar=True, sync_dist=True)
        self.log("val/pgp10_percent", 100.0 * self.val_within_10.compute(), sync_dist=True)
        self.val_squared_angle.reset()
        self.val_within_10.reset()

    def on_predict_batch_start(self, batch, batch_idx, dataloader_idx=0):
        # Lightning's SIGTERM handler only notes the signal, and its prediction loop never looks:
        # a training's test evaluation or an evaluation ran on to its end. Stop at the next batch,
        # as a fit does; the run is then recorded as interrupted.
        if self.trainer.received_sigterm:
            raise Stopped(signal.SIGTERM)

    def predict_step(self, batch, batch_idx, dataloader_idx=0):
        out = self.estimator(batch["points"], fitted_only=True)
        with full_precision(out.normal):  # a float32 rotation under mixed precision
            normal = to_world(out.normal.float(), batch["rotation"])
        return {"shape": batch["shape"].cpu(), "index": batch["index"].cpu(), "normal": normal.cpu()}

    def configure_optimizers(self):
        optimizer = self.optimizer_factory(self.parameters())
        if self.scheduler_factory is None:
            return optimizer
        return {"optimizer": optimizer, "lr_scheduler": self.scheduler_factory(optimizer)}


def predict_all(trainer: L.Trainer, module: NormalEstimationModule, datamodule) -> list[dict] | None:
    """The predict batches of every test point, in the test loader's order: on rank 0, all
    processes' shares interleaved back (batch i was predicted by rank i mod world size); on
    the other ranks, None."""
    batches = trainer.predict(module, datamodule=datamodule)
    if trainer.world_size == 1:
        return batches
    shares: list = [None] * trainer.world_size
    torch.distributed.all_gather_object(shares, batches)
    if trainer.global_rank != 0:
        return None
    return [batch for round_ in itertools.zip_longest(*shares) for batch in round_ if batch is not None]


def gather_predictions(batches: list[dict], datamodule) -> dict[str, np.ndarray]:
    """Predict batches -> shape name -> (M, 3) normals in the order of its evaluation points."""
    shape = torch.cat([b["shape"] for b in batches]).numpy()
    index = torch.cat([b["index"] for b in batches]).numpy()
    normal = torch.cat([b["normal"] for b in batches]).numpy()
    predicted = {}
    for i, name in enumerate(datamodule.test_names):
        rows = shape == i
        expected = datamodule.eval_indices(name)
        if not np.array_equal(index[rows], expected):
            raise RuntimeError(f"predictions for {name} do not cover its evaluation points in order")
        predicted[name] = normal[rows]
    return predicted
