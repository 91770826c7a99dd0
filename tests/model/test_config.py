"""The conf/ groups of the model compose and instantiate into working estimators."""

from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate

from ablate.config import register_resolvers
from ablate.model import DeepFitLoss, NormalEstimator, build_estimator
from ablate.model.fit import PCAFitter

CONF = Path(__file__).resolve().parents[2] / "conf"


def composed(overrides):
    register_resolvers()
    # The data group is another layer's; the model configs do not depend on it.
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose("config", overrides=["~data", *overrides])


@pytest.mark.parametrize(
    "overrides",
    [
        ["budget=smoke"],
        ["budget=smoke", "selection=topk", "k=20", "update=pointwise", "jet_order=2"],
        ["budget=smoke", "fit=pca", "backbone.point_transform=false", "backbone.feature_transform=false"],
        ["budget=smoke", "+experiment=full"],
    ],
)
def test_learned_configs_build_and_run(overrides, quadric_patches):
    cfg = composed(overrides)
    est = build_estimator(cfg)
    assert isinstance(est, NormalEstimator) and est.trainable
    out = est(quadric_patches(4, 64))
    assert out.normal.shape == (4, 3)
    loss = instantiate(cfg.loss)
    assert isinstance(loss, DeepFitLoss)
    assert torch.isfinite(loss(out, torch.tensor([0.0, 0.0, 1.0]).expand(4, 3))["total"])


def test_one_override_narrows_backbone_and_head():
    est = build_estimator(composed(["budget=paper", "backbone.width=0.25"]))
    assert est.backbone.global_dim == 256
    assert est.weighting.global_in.out_features == 128  # 512 * 0.25


@pytest.mark.parametrize("experiment", ["pca", "jet"])
def test_classic_experiments_have_no_backbone(experiment, quadric_patches):
    cfg = composed([f"+experiment={experiment}", "budget=cpu"])
    est = build_estimator(cfg)
    assert est.backbone is None and not est.trainable
    assert isinstance(est.fit, PCAFitter) == (experiment == "pca")
    assert est(quadric_patches(2, int(cfg.points_per_patch))).normal.shape == (2, 3)
