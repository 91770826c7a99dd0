"""Learned offsets applied directly (update=offset, AdaFit's idea)."""

import pytest
import torch

from ablate.model import DeepFitLoss, DeepFitWeighting, JetFitter, NormalEstimator, NoUpdate, PointNetBackbone, TopKSelection
from ablate.model.offset import OffsetUpdate


def estimator(update, k=10, width=0.125):
    return NormalEstimator(PointNetBackbone(width=width),
                           lambda point_dim, global_dim: DeepFitWeighting(point_dim, global_dim, width=width),
                           TopKSelection(k), update, JetFitter(3))


def perturb(update):
    torch.nn.init.normal_(update.offset.weight, std=0.1)
    torch.nn.init.normal_(update.offset.bias, std=0.1)
    return update


def test_zero_initialised_offsets_are_no_update(quadric_patches):
    """At its start the update is the identity, bit for bit: the points, and every output of the
    estimator, are those of update=none with the same backbone and weights."""
    p, f = quadric_patches(3, 20), torch.randn(3, 20, 6)
    update = OffsetUpdate(feature_dim=6, width=0.25)
    rows = torch.tensor([[4, 0], [1, 2], [19, 3]])
    assert torch.equal(update(p, f), p)
    assert torch.equal(update.eval()(p, f, rows=rows), p.gather(1, rows.unsqueeze(-1).expand(-1, -1, 3)))
    torch.manual_seed(3)
    offsets = estimator(lambda feature_dim: OffsetUpdate(feature_dim, width=0.125))
    plain = NormalEstimator(offsets.backbone, offsets.weighting, offsets.selection, NoUpdate(), offsets.fit)
    patch = quadric_patches(4, 32, noise=0.02)
    a, b = offsets(patch), plain(patch)
    for name in ("normal", "point_normals", "weights", "fitted_points", "updated_points"):
        assert torch.equal(getattr(a, name), getattr(b, name)), name


def test_each_point_moves_by_the_mlp_of_its_own_feature(quadric_patches):
    p, f = quadric_patches(2, 12), torch.randn(2, 12, 5)
    update = perturb(OffsetUpdate(feature_dim=5, width=0.125)).eval()
    moved = update(p, f)
    for b in range(2):
        for j in range(12):
            alone = update(p[b:b + 1, j:j + 1], f[b:b + 1, j:j + 1])  # the point without its patch
            torch.testing.assert_close(moved[b, j], alone[0, 0])
    assert not torch.allclose(moved, p)


def test_rows_move_only_those_points_bit_identically(quadric_patches):
    """The ``rows`` contract of update.py: the rows' points, in the order of rows, as moving every
    point would place them; and the estimator's inference with fitted_only is every bit the same."""
    p, f = quadric_patches(3, 30), torch.randn(3, 30, 6)
    update = perturb(OffsetUpdate(feature_dim=6, width=0.25)).eval()
    rows = torch.stack([torch.randperm(30)[:7] for _ in range(3)])
    every = update(p, f)
    assert torch.equal(update(p, f, rows=rows), every.gather(1, rows.unsqueeze(-1).expand(-1, -1, 3)))
    est = estimator(lambda feature_dim: perturb(OffsetUpdate(feature_dim, width=0.125))).eval()
    with torch.no_grad():
        patch = quadric_patches(5, 40, noise=0.02)
        full, fitted = est(patch), est(patch, fitted_only=True)
    assert fitted.updated_points is None
    for name in ("normal", "point_normals", "fitted_points", "selected_index"):
        assert torch.equal(getattr(full, name), getattr(fitted, name)), name


@pytest.mark.parametrize("start", ["zero", "perturbed"])
def test_gradients_reach_the_offsets(start, quadric_patches):
    """At zero the last layer gets a gradient (so training moves it off the identity), the hidden
    layer's is zero through it; once it has moved, every learned parameter gets one."""
    est = estimator(lambda feature_dim: OffsetUpdate(feature_dim, width=0.125), k=12)
    for module in [est.backbone.qstn.net.out, est.backbone.fstn.net.out] + ([est.update.offset] if start == "perturbed" else []):
        torch.nn.init.normal_(module.weight, std=0.05)
        torch.nn.init.normal_(module.bias, std=0.05)
    losses = DeepFitLoss()(est(quadric_patches(6, 32, noise=0.01)), torch.tensor([0.0, 0.0, 1.0]).expand(6, 3))
    losses["total"].backward()
    reached = {name for name, p in est.named_parameters() if p.grad is not None and p.grad.abs().sum() > 0}
    last = {"update.offset.weight", "update.offset.bias"}
    hidden = {f"update.{name}" for name, _ in est.update.named_parameters()} - last
    if start == "zero":
        assert last <= reached and not hidden & reached
    else:
        assert reached == {name for name, _ in est.named_parameters()}
