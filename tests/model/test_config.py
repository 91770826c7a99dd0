"""The conf/ groups of the model compose and instantiate into working estimators."""

from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate

from ablate.runs.resolvers import register_resolvers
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


def test_deepfit_release_experiment_states_every_release_setting():
    """+experiment=deepfit_release: the released loss, fallback, STN init, weight decay and draws;
    everything else as ablate's baseline."""
    release, present = composed(["+experiment=deepfit_release"]), composed(["+experiment=baseline"])
    loss = instantiate(release.loss)
    assert (loss.center, loss.consistency, loss.log_weight) == (0.5, 0.25, 0.05)
    assert (loss.neighbor_target, loss.transform_form) == ("own", "elementwise")
    assert loss.transform_weight == {"point": 0.1, "feature": 0.01}
    est = build_estimator(release)
    assert (est.fit.fallback_count, est.fit.fallback_weight) == (19, 1e-3)
    assert est.backbone.qstn.net.out.weight.abs().sum() > 0  # PyTorch's init, not zero
    optimizer = instantiate(release.optimizer)(est.parameters())
    assert optimizer.defaults["weight_decay"] == 1e-7
    assert release.datamodule.draws == "pooled"
    differ = {k for k in ("loss", "fit", "backbone", "optimizer", "datamodule", "weighting", "selection", "update")
              if release[k] != present[k]}
    assert differ == {"loss", "fit", "backbone", "optimizer", "datamodule"}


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


def test_compile_compiles_the_backbone_in_place_and_keeps_checkpoint_names():
    from ablate.model.lit import NormalEstimationModule

    plain = NormalEstimationModule.from_config(composed(["budget=smoke"]))
    compiled = NormalEstimationModule.from_config(composed(["budget=smoke", "compile=true"]))
    assert compiled.estimator.backbone._compiled_call_impl is not None
    assert plain.estimator.backbone._compiled_call_impl is None
    assert list(compiled.state_dict()) == list(plain.state_dict())


@pytest.mark.parametrize("value, root", [(None, ".cache"), ("", ".cache"), ("/elsewhere", "/elsewhere")])
def test_the_benchmarks_are_built_under_ablate_cache_or_dot_cache_when_it_is_unset_or_empty(monkeypatch, value, root):
    # An empty ABLATE_CACHE is unset, as a shell user means it: not the filesystem's root.
    from support import compose_run

    if value is None:
        monkeypatch.delenv("ABLATE_CACHE", raising=False)
    else:
        monkeypatch.setenv("ABLATE_CACHE", value)
    for name in ("meshes", "procedural"):
        cfg, _ = compose_run([f"data={name}"])
        assert cfg.data.root == f"{root}/benchmarks/{name}"


def test_the_100k_procedural_benchmark_differs_from_the_default_in_its_density_only():
    from support import compose_run

    default, _ = compose_run(["data=procedural"])
    dense, _ = compose_run(["data=procedural_100k"])
    differing = {key for key in default.data if default.data[key] != dense.data[key]}
    assert differing == {"name", "root", "n_points", "n_eval"}
    assert (dense.data.n_points, dense.data.n_eval) == (100_000, 5000)
