"""Loggers and callbacks are config groups; the loggers get the run's settings and final metrics."""

from __future__ import annotations

import importlib.util

import pandas as pd
import pytest
import torch
import yaml
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from ablate.config import ConfigError
from support import compose_with_hydra, run


def test_tensorboard_and_csv_get_settings_and_final_metrics(tiny_data, tmp_path):
    summary = run(["+experiment=topk", "k=20", "budget=smoke", *tiny_data, "logger=[tensorboard,csv]"], tmp_path)
    # hparams.yaml holds the settings a table selects by, and the choices.
    hparams = yaml.safe_load((tmp_path / "tensorboard" / "hparams.yaml").read_text())
    assert hparams["choice/selection"] == "topk" and hparams["selection.k"] == 20 and hparams["seed"] == 0
    # TensorBoard's HParams view: a session with the settings, and the final metrics as scalars.
    events = EventAccumulator(str(tmp_path / "tensorboard")).Reload()
    assert "_hparams_/session_start_info" in events.summary_metadata
    assert events.Scalars("test/rmse")[-1].value == pytest.approx(summary.average["rmse"])
    csv = pd.read_csv(tmp_path / "csv" / "metrics.csv")
    assert csv["test/rmse"].dropna().iloc[-1] == pytest.approx(summary.average["rmse"])
    assert yaml.safe_load((tmp_path / "csv" / "hparams.yaml").read_text())["choice/weighting"] == "deepfit"
    # The logger is not part of the run: the same identity with or without it.
    assert summary.config_hash == run(["+experiment=topk", "k=20", "budget=smoke", *tiny_data], tmp_path / "other").config_hash


def test_no_logger(tiny_data, tmp_path):
    # A learned run: its learning-rate monitor (callbacks=default) is dropped, not a failure.
    summary = run(["budget=smoke", *tiny_data, "logger=none"], tmp_path)
    assert summary.status == "complete" and not (tmp_path / "tensorboard").exists()


def test_a_callback_that_is_not_one_is_one_line(tiny_data, tmp_path):
    with pytest.raises(ConfigError, match=r"^callbacks: OrderedDict is not a Lightning Callback"):
        run(["budget=smoke", *tiny_data, "+callbacks.odd._target_=collections.OrderedDict"], tmp_path / "odd")
    with pytest.raises(ConfigError, match=r"^callbacks.bad \(no.such.Callback\): No module named 'no'"):
        run(["budget=smoke", *tiny_data, "+callbacks.bad._target_=no.such.Callback"], tmp_path / "bad")


@pytest.mark.skipif(importlib.util.find_spec("wandb") is not None, reason="wandb is installed")
def test_a_logger_whose_package_is_missing_is_one_line(tiny_data, tmp_path):
    with pytest.raises(ConfigError, match=r'^logger.wandb \(lightning.pytorch.loggers.WandbLogger\): .*pip install "ablate\[wandb\]"'):
        run(["+experiment=pca", "budget=smoke", *tiny_data, "logger=wandb"], tmp_path)


def test_callbacks_group_adds_the_named_callbacks(tiny_data, tmp_path):
    run(["budget=smoke", *tiny_data, "+callbacks.timer._target_=lightning.pytorch.callbacks.Timer"], tmp_path)
    checkpoint = torch.load(tmp_path / "checkpoints" / "last.ckpt", weights_only=False)
    assert "Timer" in checkpoint["callbacks"]  # the added one (it keeps state in the checkpoint)
    # The default group's LearningRateMonitor logged the learning rate.
    assert "lr-Adam" in EventAccumulator(str(tmp_path / "tensorboard")).Reload().Tags()["scalars"]


def test_main_returns_the_average_rmse_for_a_sweeper_to_minimise(tiny_data, tmp_path):
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import open_dict

    from ablate import runs
    from ablate.cli.train import task as main

    cfg = compose_with_hydra(["+experiment=pca", "budget=smoke", *tiny_data])
    with open_dict(cfg):
        cfg.hydra.runtime.output_dir = str(tmp_path)
    HydraConfig.instance().set_config(cfg)
    with open_dict(cfg):
        del cfg["hydra"]
    value = main.__wrapped__(cfg)  # the task function under @hydra.main
    assert value == pytest.approx(runs.read_summary(tmp_path).average["rmse"])
    assert main.__wrapped__(cfg) == value  # complete, skipped: the same value
