"""The LightningModule: a checkpoint round-trips to identical predictions."""

from __future__ import annotations

import hydra
import lightning as L
import torch

from ablate.lit import NormalEstimationModule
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
