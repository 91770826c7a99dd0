"""The LightningModule: a checkpoint round-trips to identical predictions."""

from __future__ import annotations

import hydra
import lightning as L
import pytest
import torch
from torch.utils.data import DataLoader

from ablate.model.lit import NormalEstimationModule, unoriented_angle_deg
from support import compose_config


def test_checkpoint_round_trips_to_identical_predictions(small_data, tmp_path):
    cfg = compose_config(["+experiment=full", "budget=smoke", *small_data])
    datamodule = hydra.utils.instantiate(cfg.datamodule, root=cfg.data.root)
    L.seed_everything(0, verbose=False)
    trained = NormalEstimationModule.from_config(cfg)
    trainer = L.Trainer(max_epochs=1, logger=False, enable_checkpointing=False, enable_progress_bar=False,
                        default_root_dir=tmp_path)
    trainer.fit(trained, datamodule=datamodule)
    path = tmp_path / "model.ckpt"
    trainer.save_checkpoint(path)

    restored = NormalEstimationModule.from_config(cfg)
    restored.load_state_dict(torch.load(path, weights_only=False)["state_dict"])
    batch = next(iter(datamodule.test_dataloader()))
    trained.eval(), restored.eval()
    with torch.no_grad():
        expected = trained.predict_step(batch, 0)["normal"]
        got = restored.predict_step(batch, 0)["normal"]
    assert torch.equal(expected, got)
    # And the training moved the weights away from a fresh initialisation.
    fresh = NormalEstimationModule.from_config(cfg).eval()
    with torch.no_grad():
        assert not torch.equal(fresh.predict_step(batch, 0)["normal"], expected)


def test_validation_rmse_is_over_the_whole_validation_set(small_data):
    # Batches of unequal size and error: the mean of per-batch RMSEs would differ from the RMSE.
    cfg = compose_config(["+experiment=pca", *small_data])
    datamodule = hydra.utils.instantiate(cfg.datamodule, root=cfg.data.root)
    module = NormalEstimationModule.from_config(cfg)
    batches = list(datamodule.iter_test_patches(batch_size=7))[:16]  # 14 x 7 and 1 x 2 of a shape
    with torch.no_grad():
        angles = torch.cat([unoriented_angle_deg(module(b["points"]).normal, b["normal"]) for b in batches])
    assert len({len(b["points"]) for b in batches}) > 1
    trainer = L.Trainer(logger=False, enable_progress_bar=False, enable_model_summary=False)
    logged = trainer.validate(module, dataloaders=DataLoader(batches, batch_size=None), verbose=False)[0]
    assert logged["val/rmse"] == pytest.approx(angles.pow(2).mean().sqrt().item(), rel=1e-5)
    assert logged["val/pgp10_percent"] == pytest.approx(100 * (angles < 10).float().mean().item(), rel=1e-5)
