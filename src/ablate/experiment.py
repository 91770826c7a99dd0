"""One experiment, start to end: data -> estimator -> (train) -> predict -> evaluate -> run folder."""

from __future__ import annotations

import logging
from pathlib import Path

import hydra
import lightning as L
import numpy as np
import torch
from lightning.pytorch.callbacks import LearningRateMonitor, ModelCheckpoint
from lightning.pytorch.loggers import TensorBoardLogger
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from ablate import runs
from ablate.config import ConfigError, validate
from ablate.data.benchmark import ensure_benchmark
from ablate.data.pcpnet import write_table
from ablate.evaluation import evaluate_shapes, summarize
from ablate.lit import NormalEstimationModule
from ablate.model.estimator import NormalEstimator
from ablate.model.fit import PCAFitter
from ablate.model.selection import TopKSelection
from ablate.model.update import NoUpdate

log = logging.getLogger(__name__)
LAST_CHECKPOINT = "checkpoints/last.ckpt"


def run_identity(cfg: DictConfig, trainable: bool) -> str:
    """The config hash; a classic estimator is deterministic, so its seed is no part of it."""
    if trainable:
        return runs.config_hash(cfg)
    unseeded = cfg.copy()
    unseeded.seed = 0  # through interpolation this also fixes every seed derived from it
    return runs.config_hash(unseeded)


def run_experiment(cfg: DictConfig, run_dir: Path) -> dict | None:
    """Runs `cfg` into `run_dir`; returns its summary, or None if it was already complete."""
    validate(cfg)
    # Seed before the network is built, so its initial weights depend on the seed alone and not
    # on what ran earlier in the process (a multirun runs its jobs one after another in one process).
    L.seed_everything(int(cfg.seed), workers=True, verbose=False)
    module = NormalEstimationModule.from_config(cfg)
    estimator = module.estimator
    identity = run_identity(cfg, module.trainable)
    if runs.is_complete(run_dir, identity) and not cfg.force:
        log.info("%s is complete (config %s); pass force=true to run it again", run_dir, identity)
        return None

    summary = {
        "status": "running",
        "error": None,
        "experiment": cfg.name,
        "config_hash": identity,
        "git_commit": runs.git_commit(Path(__file__).parent),
        "seed": int(cfg.seed),
        "started": runs.now(),
        "finished": None,
        "machine": runs.machine(),
        "budget": cfg.budget.name,
        "data": {"name": cfg.data.name},
        "settings": settings(cfg, estimator),
    }
    runs.atomic_write_json(run_dir / runs.SUMMARY, summary)
    runs.atomic_write_text(run_dir / "resolved_config.yaml", OmegaConf.to_yaml(cfg, resolve=True))

    root = ensure_benchmark(cfg.data)
    summary["data"] = benchmark_identity(cfg, root)
    datamodule = hydra.utils.instantiate(cfg.datamodule, root=str(root))
    datamodule.setup("fit")
    names = [*datamodule.train_names, *datamodule.test_names]
    smallest = min(len(datamodule.cloud(name).points) for name in names)
    if int(cfg.points_per_patch) > smallest:
        raise ConfigError(
            f"points_per_patch={cfg.points_per_patch} (neighbors + 1 for classic runs) is larger than "
            f"the smallest cloud of {root} ({smallest} points)"
        )

    trainer = hydra.utils.instantiate(
        cfg.trainer,
        default_root_dir=str(run_dir),
        logger=TensorBoardLogger(save_dir=str(run_dir), name="tensorboard", version=""),
        callbacks=[
            ModelCheckpoint(dirpath=str(run_dir / "checkpoints"), save_last=True, save_top_k=0),
            LearningRateMonitor(logging_interval="epoch"),
        ],
        enable_checkpointing=True,
    )
    if module.trainable:
        last = run_dir / LAST_CHECKPOINT
        trainer.fit(module, datamodule=datamodule, ckpt_path=str(last) if last.exists() else None)

    batches = trainer.predict(module, dataloaders=datamodule.test_dataloader())
    predicted = gather_predictions(batches, datamodule)
    truth = {name: datamodule.cloud(name).normals[datamodule.eval_indices(name)] for name in datamodule.test_names}
    per_shape = evaluate_shapes(predicted, truth, datamodule.splits)
    write_normals(run_dir, predicted, datamodule)
    runs.atomic_write_text(run_dir / runs.METRICS, per_shape.to_csv(index=False, float_format="%.6f"))

    values = summarize(per_shape)
    summary.update(
        status="complete",
        finished=runs.now(),
        splits={k: v for k, v in values.items() if k != "Average"},
        average=values["Average"],
    )
    runs.atomic_write_json(run_dir / runs.SUMMARY, summary)
    log.info("Average RMSE %.2f deg -> %s", values["Average"]["rmse"], run_dir)
    return summary


def settings(cfg: DictConfig, estimator: NormalEstimator) -> dict:
    """The few settings the reports select runs by, read off the built estimator."""
    learned = estimator.trainable
    return {
        "method": "learned" if learned else ("pca" if isinstance(estimator.fit, PCAFitter) else "jet"),
        "points_per_patch": int(cfg.points_per_patch),
        "k": int(cfg.k),
        "neighbors": int(cfg.neighbors),
        "jet_order": int(cfg.jet_order),
        "update": not isinstance(estimator.update, NoUpdate),
        "selection": "topk" if isinstance(estimator.selection, TopKSelection) else "none",
        "width": float(cfg.backbone.width) if learned else None,
    }


def benchmark_identity(cfg: DictConfig, root: Path) -> dict:
    marker = runs.read_json(root / "ablate_benchmark.json") or {}
    return {
        "name": cfg.data.name,
        "root": str(root),
        "builder_version": marker.get("builder_version"),
        "seed": marker.get("seed"),
        "n_points": marker.get("n_points"),
    }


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


def write_normals(run_dir: Path, predicted: dict[str, np.ndarray], datamodule) -> None:
    """PCPNet's result layout: NAME.normals, one line per evaluated point, with NAME.pidx beside it."""
    out = run_dir / runs.NORMALS_DIR
    for name, normals in tqdm(predicted.items(), desc="writing normals", leave=False):
        write_table(out / f"{name}.normals", normals, "%.6f")
        write_table(out / f"{name}.pidx", datamodule.eval_indices(name)[:, None], "%d")
