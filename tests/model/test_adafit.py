"""AdaFit as released (+experiment=adafit, adafit_ms): offsets from the weight head's hidden layer
with the query point fixed (update=head_offset), the offset penalty (loss.offset) and the Cascaded
Scale Aggregation (backbone.scales)."""

from __future__ import annotations

import functools

import pytest
import torch
from hydra.utils import instantiate
from support import compose_config

from ablate.model import (
    DeepFitWeighting,
    JetFitter,
    NormalEstimator,
    NoSelection,
    PointNetBackbone,
    UniformWeighting,
)
from ablate.model.backbone import CascadeStage
from ablate.model.estimator import build_estimator
from ablate.model.offset import HeadOffsetUpdate

PATCH = {"adafit": 256, "adafit_ms": 700}


def adafit(experiment: str):
    """The experiment's estimator and loss at the smoke budget's width, seeded."""
    cfg = compose_config([f"+experiment={experiment}", "budget=smoke"])
    torch.manual_seed(0)
    return build_estimator(cfg), instantiate(cfg.loss)


def unit(*shape: int, seed: int) -> torch.Tensor:
    return torch.nn.functional.normalize(torch.randn(*shape, generator=torch.Generator().manual_seed(seed)), dim=-1)


def release_loss(estimator, points, out, normal_gt, point_normals_gt) -> torch.Tensor:
    """compute_loss of Runsong123/AdaFit (train_n_est_single_scale.py, train_n_est_multi_scale.py;
    normal_loss sin, use_consistency, con_reg log), term by term, the offsets made as its model
    makes them (bias = conv_bias(x) on the weight head's last hidden layer x, bias[:, :, 0] = 0)."""
    mse = torch.nn.MSELoss()
    w = out.weights  # (B, M): the release's point_weights, of the 175 points at multi-scale
    m = w.shape[1]
    normal_loss = 0.5 * torch.linalg.cross(out.normal, normal_gt, dim=-1).norm(dim=1).mean()
    consistency = 0.25 * (w * torch.linalg.cross(out.point_normals, point_normals_gt[:, :m], dim=-1).norm(dim=2)).mean()
    regularizer = -0.05 * w.log().mean()
    rotation, feature = out.transforms["point"], out.transforms["feature"]
    trans = 0.1 * mse(rotation * rotation.transpose(1, 2), torch.eye(3).expand_as(rotation)) \
        + 0.01 * mse(feature * feature.transpose(1, 2), torch.eye(feature.shape[1]).expand_as(feature))
    backbone = estimator.backbone(points)  # training mode: the batch's statistics, as in the forward
    _, hidden = estimator.weighting(backbone.point_features, backbone.global_feature, hidden=True)
    bias = estimator.update.offset(hidden).clone()
    bias[:, 0] = 0
    torch.testing.assert_close(out.updated_points, out.patch_points + bias)
    return consistency + regularizer + trans + normal_loss + 0.1 * mse(bias, torch.zeros_like(bias))


@pytest.mark.parametrize("experiment", list(PATCH))
def test_the_loss_is_the_releases_on_a_fixed_batch(experiment, quadric_patches):
    estimator, loss = adafit(experiment)
    points = quadric_patches(6, PATCH[experiment], noise=0.02)
    normal_gt, point_normals_gt = unit(6, 3, seed=1), unit(6, PATCH[experiment], 3, seed=2)
    out = estimator(points)
    losses = loss(out, normal_gt, point_normals_gt)
    assert losses["offset"] > 1e-3  # the points start moved (PyTorch's initialisation, as the release's)
    torch.testing.assert_close(losses["total"], release_loss(estimator, points, out, normal_gt, point_normals_gt))


def test_the_multi_scale_model_keeps_the_nearest_175_of_700():
    estimator, _ = adafit("adafit_ms")
    points = torch.randn(3, 700, 3)
    out = estimator(points)
    assert out.weights.shape == (3, 175) and out.point_normals.shape == (3, 175, 3)
    torch.testing.assert_close(out.patch_points, (points @ out.transforms["point"])[:, :175])


@pytest.mark.parametrize("experiment", list(PATCH))
def test_the_query_point_does_not_move(experiment, quadric_patches):
    """Row 0 of a patch, the query, keeps its position bit for bit and takes no gradient through
    the offsets; every other point moves. With rows, a row 0 among them stays too."""
    estimator, _ = adafit(experiment)
    out = estimator(quadric_patches(4, PATCH[experiment], noise=0.02))
    assert torch.equal(out.updated_points[:, 0], out.patch_points[:, 0])
    assert ((out.updated_points - out.patch_points)[:, 1:].abs().sum(-1) > 0).all()
    out.updated_points[:, 0].sum().backward()
    assert not estimator.update.offset.weight.grad.any() and not estimator.update.offset.bias.grad.any()
    update = estimator.update.eval()
    points, head = torch.randn(2, 9, 3), torch.randn(2, 9, update.offset.in_features)
    rows = torch.tensor([[0, 3, 8], [5, 0, 1]])
    every = update(points, head)
    assert torch.equal(update(points, head, rows=rows), every.gather(1, rows.unsqueeze(-1).expand(-1, -1, 3)))
    assert torch.equal(every[:, 0], points[:, 0])


def test_a_points_offset_reads_the_global_feature(quadric_patches):
    """The offsets branch from the weight head, which sees the patch: moving another point of the
    patch moves this point's offset (update=offset reads only the point's own feature)."""
    estimator, _ = adafit("adafit")
    estimator.eval()
    points = quadric_patches(1, 256, noise=0.02)
    moved = points.clone()
    moved[0, -1] += torch.tensor([0.0, 0.0, 3.0])  # a far point, which sets the max-pool
    with torch.no_grad():
        before, after = (estimator(p) for p in (points, moved))
    offset = lambda out: (out.updated_points - out.patch_points)[0, 1:50]  # noqa: E731
    assert not torch.allclose(offset(before), offset(after))


def test_the_offsets_need_the_weight_heads_hidden_layer():
    backbone = PointNetBackbone(width=0.125)
    with pytest.raises(ValueError, match="use weighting=deepfit"):
        NormalEstimator(backbone, UniformWeighting(), NoSelection(), functools.partial(HeadOffsetUpdate), JetFitter(3))
    head = lambda point_dim, global_dim: DeepFitWeighting(point_dim, global_dim, width=0.125)  # noqa: E731
    with pytest.raises(ValueError, match="give it built, or as a class or functools.partial"):
        NormalEstimator(backbone, head, NoSelection(), lambda feature_dim: HeadOffsetUpdate(16), JetFitter(3))
    built = NormalEstimator(backbone, head, NoSelection(), HeadOffsetUpdate, JetFitter(3))
    assert built.update.offset.in_features == built.weighting.hidden_dim == 16


def _randomise_norm(norm: torch.nn.BatchNorm1d, g: torch.Generator) -> None:
    c = norm.num_features
    norm.running_mean.copy_(torch.randn(c, generator=g))
    norm.running_var.copy_(torch.rand(c, generator=g) + 0.5)
    norm.weight.data.copy_(torch.randn(c, generator=g))  # some negative: PooledLayer's min branch
    norm.bias.data.copy_(torch.randn(c, generator=g))


def test_a_cascade_stage_is_the_releases_variable_scale_layer():
    """VariableScaleLayer of the release, in evaluation: g = BF(max_n BC(x_n)) and each of the
    kept points' features BC([x_j, g, context]), BC a 1x1 conv + BatchNorm + ReLU, BF its linear form."""
    g = torch.Generator().manual_seed(4)
    stage = CascadeStage(8, 12, keep=5, context_dim=3)
    for norm in (stage.pool.norm, stage.summary.norms[0], stage.out.norms[0]):
        _randomise_norm(norm, g)
    stage.eval()
    x, context = torch.randn(2, 9, 8, generator=g), torch.randn(2, 3, generator=g)

    def bc(norm, linear, z):
        return torch.relu((z @ linear.weight.T - norm.running_mean) / torch.sqrt(norm.running_var + norm.eps)
                          * norm.weight + norm.bias)

    patch = bc(stage.summary.norms[0], stage.summary.linears[0],
               bc(stage.pool.norm, stage.pool.linear, x).amax(dim=1))
    joined = torch.cat([x[:, :5], patch.unsqueeze(1).expand(-1, 5, -1), context.unsqueeze(1).expand(-1, 5, -1)], -1)
    with torch.no_grad():
        features, got_patch = stage(x, context)
    torch.testing.assert_close(got_patch, patch)
    torch.testing.assert_close(features, bc(stage.out.norms[0], stage.out.linears[0], joined))


def test_the_multi_scale_layers_have_the_releases_sizes():
    """models/AdaFit_multi_scale.py at width 1: the encoder's VariableScaleLayer(700,350,128,256)
    and (350,175,256,256, with the previous global feature), the transformers' (…,128,256) and
    (…,256,128), conv3 from 256 (encoder) or 128 (transformers) to 1024, the head's 1280 inputs."""
    estimator = build_estimator(compose_config(["+experiment=adafit_ms", "backbone.width=1"]))
    shapes = {name: tuple(p.shape) for name, p in estimator.named_parameters() if name.endswith("weight")
              and p.dim() == 2}
    expected = {
        "backbone.cascade.stages.0.pool.linear.weight": (256, 128),
        "backbone.cascade.stages.0.summary.linears.0.weight": (64, 256),
        "backbone.cascade.stages.0.out.linears.0.weight": (256, 128 + 64),
        "backbone.cascade.stages.1.pool.linear.weight": (512, 256),
        "backbone.cascade.stages.1.summary.linears.0.weight": (128, 512),
        "backbone.cascade.stages.1.out.linears.0.weight": (256, 256 + 128 + 64),
        "backbone.pool.linear.weight": (1024, 256),
        "backbone.qstn.net.cascade.stages.1.out.linears.0.weight": (128, 256 + 128),
        "backbone.qstn.net.pool.linear.weight": (1024, 128),
        "backbone.fstn.net.cascade.stages.0.pool.linear.weight": (256, 128),
        "backbone.fstn.net.cascade.stages.1.out.linears.0.weight": (128, 256 + 128),
        "weighting.global_in.weight": (512, 1024),
        "weighting.point_in.weight": (512, 256),
        "update.offset.weight": (3, 128),
    }
    assert {name: shapes[name] for name in expected} == expected


def test_the_cascade_reads_the_far_points_only_through_its_first_pool():
    """Points past the first scale change the outputs (the first stage pools over all N) but their
    order does not (a max); the outputs are those of the scales[-1] nearest points."""
    torch.manual_seed(1)
    backbone = PointNetBackbone(width=0.125, scales=(8, 4)).eval()
    points = torch.randn(2, 16, 3)
    shuffled = torch.cat([points[:, :8], points[:, 8:][:, torch.randperm(8)]], dim=1)
    changed = points.clone()
    changed[:, 12] += 2.0
    with torch.no_grad():
        a, b, c = (backbone(p) for p in (points, shuffled, changed))
    assert a.points.shape == (2, 4, 3) and a.point_features.shape == (2, 4, backbone.point_dim)
    torch.testing.assert_close(a.points, (points @ a.rotation)[:, :4])
    for name in ("point_features", "global_feature", "rotation"):
        torch.testing.assert_close(getattr(a, name), getattr(b, name))
    assert not torch.allclose(a.global_feature, c.global_feature)
