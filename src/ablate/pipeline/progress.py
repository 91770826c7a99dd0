"""A training's progress as log lines (conf/callbacks/default.yaml: ``callbacks.progress``)."""

from __future__ import annotations

import logging
import time
from collections.abc import Mapping

from lightning.pytorch.callbacks import Callback
from lightning.pytorch.utilities.model_summary import get_human_readable_count

from ablate.core.console import duration

log = logging.getLogger("ablate")


class EpochProgress(Callback):
    """A line when the training starts (epochs, batches, device, parameters) and one after each
    epoch: ``epoch 3/600: train loss 0.123, validation RMSE 11.82°, 12.3 s, about 2 h 01 min left``.

    Unlike a progress bar, lines read in a log file (nohup, SLURM); on a terminal they show above
    Lightning's bar. The loss is the mean over the epoch's training batches, the RMSE that of the
    whole validation set (none in an epoch without validation), the time left this process's mean
    epoch times the epochs to go. Only the first process of a multi-device run writes.
    """

    def __init__(self):
        self._epoch_seconds: list[float] = []
        self._start = 0.0
        self._loss_sum = 0.0
        self._batches = 0
        self._val_rmse: float | None = None

    def on_train_start(self, trainer, pl_module) -> None:
        self._epoch_seconds.clear()
        if trainer.is_global_zero:
            params = sum(p.numel() for p in pl_module.parameters() if p.requires_grad)
            last = trainer.max_epochs if (trainer.max_epochs or -1) > 0 else "..."
            log.info("training epochs %d-%s, %s batches each, on %s: %s trainable parameters", trainer.current_epoch + 1,
                     last, trainer.num_training_batches, pl_module.device, get_human_readable_count(params))

    def on_train_epoch_start(self, trainer, pl_module) -> None:
        self._start, self._loss_sum, self._batches, self._val_rmse = time.monotonic(), 0.0, 0, None

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx) -> None:
        loss = outputs.get("loss") if isinstance(outputs, Mapping) else outputs
        if loss is not None:
            self._loss_sum = self._loss_sum + loss.detach()  # a tensor: no wait for the device each batch
            self._batches += 1

    def on_validation_end(self, trainer, pl_module) -> None:
        # Here, not at on_validation_epoch_end: Lightning calls the callbacks' epoch end before the
        # module's, which logs val/rmse.
        rmse = trainer.callback_metrics.get("val/rmse")
        if not trainer.sanity_checking and rmse is not None:
            self._val_rmse = float(rmse)

    def on_train_epoch_end(self, trainer, pl_module) -> None:
        seconds = time.monotonic() - self._start
        self._epoch_seconds.append(seconds)
        if not trainer.is_global_zero:
            return
        epoch, epochs = trainer.current_epoch + 1, trainer.max_epochs or -1  # -1: no limit
        parts = [f"epoch {epoch}/{epochs}" if epochs > 0 else f"epoch {epoch}"]
        if self._batches:
            parts.append(f"train loss {float(self._loss_sum) / self._batches:.4g}")
        if self._val_rmse is not None:
            parts.append(f"validation RMSE {self._val_rmse:.2f}°")
        parts.append(duration(seconds))
        if epoch < epochs:
            mean = sum(self._epoch_seconds) / len(self._epoch_seconds)
            parts.append(f"about {duration(mean * (epochs - epoch))} left")
        log.info("%s: %s", parts[0], ", ".join(parts[1:]))
