"""Loggers and callbacks are config groups; the loggers get the run's settings and final metrics."""

from __future__ import annotations

import json
import struct
import subprocess
import sys
import time

import pandas as pd
import pytest
import torch
import yaml
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from ablate.core.config import ConfigError
from ablate.pipeline.tracking import split_tag
from support import compose_with_hydra, run


def test_tensorboard_and_csv_get_settings_and_final_metrics(tiny_data, tmp_path):
    summary = run(["+experiment=topk", "k=20", "budget=smoke", *tiny_data, "logger=[tensorboard,csv]"], tmp_path)
    # hparams.yaml holds the settings a table selects by, and the choices.
    hparams = yaml.safe_load((tmp_path / "tensorboard" / "hparams.yaml").read_text())
    assert hparams["choice/selection"] == "topk" and hparams["selection.k"] == 20 and hparams["seed"] == 0
    # TensorBoard's HParams view: a session with the settings, and the final metrics as scalars.
    events = EventAccumulator(str(tmp_path / "tensorboard")).Reload()
    assert "_hparams_/session_start_info" in events.summary_metadata
    # Each metric once, at the last step, in whichever of the run's event files (Lightning closes the
    # writer after fitting; the next write opens another file, and their names sort by a per-process
    # counter as text, so a placeholder in the first file could read as the last value).
    (final,) = events.Scalars("test/rmse")
    assert final.value == pytest.approx(summary.average["rmse"]) and final.step > 0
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


def test_a_logger_whose_package_is_missing_is_one_line(tiny_data, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "mlflow", None)  # `import mlflow` fails as if it were not installed
    store = tmp_path / "store" / "mlflow.db"
    with pytest.raises(ConfigError, match=r'^logger.mlflow \(ablate.pipeline.tracking.MLFlowLogger\): .*pip install "ablate\[mlflow\]"'):
        run(["+experiment=pca", "budget=smoke", *tiny_data, "logger=mlflow", f"logger.mlflow.tracking_uri=sqlite:///{store}"],
            tmp_path / "run")
    assert not store.parent.exists()  # named before anything was made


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


def _tiny_runs(tiny_data, tmp_path, *logger):
    """A learned run (top-k, k=20) and a classic one (PCA) with the given logger overrides, one
    after the other in this process as a multirun's jobs are: {name: (summary, run folder)}."""
    runs = {}
    for name, experiment in (("topk", ["+experiment=topk", "k=20"]), ("pca", ["+experiment=pca"])):
        run_dir = tmp_path / name
        runs[name] = run([*experiment, "budget=smoke", *tiny_data, *logger], run_dir), run_dir
    return runs


def _final_metrics(summary) -> dict[str, float]:
    """What every logger gets at the end: the Average and per-split test metrics."""
    return {**{f"test/{m}": v for m, v in summary.average.items()},
            **{f"test/{split_tag(split)}/rmse": v["rmse"] for split, v in summary.splits.items()}}


def test_mlflow_runs_share_one_store_with_settings_and_metrics(tiny_data, tmp_path):
    mlflow = pytest.importorskip("mlflow")  # the dev extra installs it
    uri = f"sqlite:///{tmp_path / 'store' / 'mlflow.db'}"
    runs = _tiny_runs(tiny_data, tmp_path, "logger=mlflow", f"logger.mlflow.tracking_uri={uri}")
    client = mlflow.MlflowClient(uri)
    logged = {r.data.tags["run_dir"]: r for r in client.search_runs([client.get_experiment_by_name("ablate").experiment_id])}
    assert set(logged) == {str(run_dir) for _, run_dir in runs.values()}
    for name, (summary, run_dir) in runs.items():
        record = logged[str(run_dir)]
        assert record.info.status == "FINISHED" and record.info.run_name.startswith(f"{name}-")
        assert record.data.params["choice/selection"] == ("topk" if name == "topk" else "none")
        assert record.data.params["seed"] == str(summary.seed)
        for key, value in _final_metrics(summary).items():
            assert record.data.metrics[key] == pytest.approx(value), key
    assert logged[str(runs["topk"][1])].data.params["selection.k"] == "20"
    # The learned run's validation RMSE, once per epoch (budget=smoke: 2).
    history = client.get_metric_history(logged[str(runs["topk"][1])].info.run_id, "val/rmse")
    assert len(history) == 2


# Two processes that create one new store at once: each waits for "go" once its imports are done.
_RACER = """
import sys
from ablate.pipeline.tracking import MLFlowLogger
print("ready", flush=True)
sys.stdin.readline()
MLFlowLogger(tracking_uri=sys.argv[1], experiment_name="ablate", run_name=sys.argv[2]).log_hyperparams({"who": sys.argv[2]})
"""


@pytest.mark.slow  # two processes importing Lightning and MLflow, then MLflow's migrations
def test_runs_that_start_at_once_on_a_new_mlflow_store_both_log(tmp_path):
    mlflow = pytest.importorskip("mlflow")
    uri = f"sqlite:///{tmp_path / 'runs' / 'mlflow.db'}"
    racers = [subprocess.Popen([sys.executable, "-c", _RACER, uri, who], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True) for who in ("a", "b")]
    for racer in racers:
        assert racer.stdout.readline() == "ready\n", racer.communicate()[1]
    for racer in racers:
        racer.stdin.write("go\n")
        racer.stdin.flush()
    for racer in racers:
        _, stderr = racer.communicate(timeout=300)
        assert racer.returncode == 0, stderr  # unguarded, MLflow fails one: "table experiments already exists"
    client = mlflow.MlflowClient(uri)
    found = client.search_runs([client.get_experiment_by_name("ablate").experiment_id])
    assert sorted(r.data.params["who"] for r in found) == ["a", "b"]


def _wandb_records(run_dir) -> list:
    """The records of the finished W&B offline run in ``run_dir``: W&B's service writes the file
    after ``wandb.finish()`` returns (read at once, 3 files in 32 were still empty), so this
    waits, up to a minute, for the run's exit record, the last one written."""
    (path,) = (run_dir / "wandb").glob("offline-run-*/run-*.wandb")
    for _ in range(600):
        records = _read_wandb_file(path)
        if records and records[-1].WhichOneof("record_type") == "exit":
            return records
        time.sleep(0.1)
    raise AssertionError(f"{path}: no exit record after a minute: {[r.WhichOneof('record_type') for r in records]}")


def _read_wandb_file(path) -> list:
    """The records in a run-ID.wandb file (W&B's LevelDB-style log, 32 KiB blocks of chunks with a
    7-byte header: CRC, length, type, of protobuf Records); a record still being written is left out."""
    from wandb.proto.wandb_internal_pb2 import Record

    data, pos, block, chunk, records = path.read_bytes(), 7, 32768, b"", []
    while pos + 7 <= len(data):
        if block - pos % block < 7:  # too little left of a block for a header: padding
            pos += block - pos % block
            continue
        _, length, kind = struct.unpack("<IHB", data[pos:pos + 7])
        if pos + 7 + length > len(data):
            break
        chunk, pos = chunk + data[pos + 7:pos + 7 + length], pos + 7 + length
        if kind in (1, 4):  # a whole record, or the last chunk of one
            record = Record()
            record.ParseFromString(chunk)
            records.append(record)
            chunk = b""
    return records


def _items(records, kind: str) -> dict:
    """The latest value of every key in the records of one kind (config, summary, history)."""
    values = {}
    for record in records:
        if record.WhichOneof("record_type") == kind:
            for item in getattr(record, kind).update if kind != "history" else record.history.item:
                values[item.key or "/".join(item.nested_key)] = json.loads(item.value_json)
    return values


def test_wandb_offline_writes_each_run_its_settings_and_metrics(tiny_data, tmp_path, monkeypatch):
    wandb = pytest.importorskip("wandb")
    for name, value in {"WANDB_MODE": "offline", "WANDB_CONSOLE": "off", "WANDB_CONFIG_DIR": tmp_path / "config",
                        "WANDB_CACHE_DIR": tmp_path / "cache", "WANDB_DATA_DIR": tmp_path / "data"}.items():
        monkeypatch.setenv(name, str(value))  # no network, account or home folder
    runs = _tiny_runs(tiny_data, tmp_path, "logger=wandb")
    wandb.finish()  # the last run's (the first was finished when the second began)
    for name, (summary, run_dir) in runs.items():
        records = _wandb_records(run_dir)  # each run its own W&B run, in its own folder
        config, final = _items(records, "config"), _items(records, "summary")
        assert config["choice/selection"] == ("topk" if name == "topk" else "none") and config["seed"] == summary.seed
        for key, value in _final_metrics(summary).items():
            assert final[key] == pytest.approx(value), key
    assert _items(_wandb_records(runs["topk"][1]), "config")["selection.k"] == 20
    assert "val/rmse" in _items(_wandb_records(runs["topk"][1]), "history")
