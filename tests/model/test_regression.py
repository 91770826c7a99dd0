"""Direct regression (fit=regression, PCPNet's idea) and its losses (loss=pcpnet, loss=sin)."""

import pytest
import torch

from ablate.model import NoSelection, NormalEstimator, NoUpdate, PointNetBackbone, UniformWeighting
from ablate.model.losses import NormalLoss
from ablate.model.regression import RegressionFit

Z = torch.tensor([0.0, 0.0, 1.0])


def regression(width=0.125, **backbone):
    return NormalEstimator(PointNetBackbone(width=width, **backbone), UniformWeighting, NoSelection(), NoUpdate,
                           lambda point_dim, global_dim: RegressionFit(point_dim, global_dim, width=width))


def perturb(est):
    """Move the transformers' zero-initialised output layers off the identity."""
    for module in [est.backbone.qstn.net.out, est.backbone.fstn.net.out]:
        torch.nn.init.normal_(module.weight, std=0.05)
        torch.nn.init.normal_(module.bias, std=0.05)
    return est


def test_the_regressed_normal_is_the_heads_output_turned_back_from_the_qstn_frame(quadric_patches):
    """A head that outputs v whatever the patch: the estimator's normal is v/|v| in the QSTN frame,
    v/|v| Rᵀ in the input frame, and every fitted point gets it."""
    est = perturb(regression()).eval()
    last = est.fit.head[-1]
    torch.nn.init.zeros_(last.weight)
    last.bias.data = torch.tensor([0.0, 3.0, 4.0])
    patch = quadric_patches(3, 40)
    out = est(patch)
    rotation = est.backbone(patch).rotation
    expected = (torch.tensor([0.0, 0.6, 0.8]).expand(3, 1, 3) @ rotation.transpose(1, 2)).squeeze(1)
    assert not torch.allclose(rotation, torch.eye(3).expand_as(rotation), atol=0.01)
    torch.testing.assert_close(out.normal, expected)
    torch.testing.assert_close(out.point_normals, expected.unsqueeze(1).expand(-1, 40, -1))
    # The head's raw output v, turned back from the QSTN frame, for a loss on it (PCPNet's).
    torch.testing.assert_close(out.extra_normals["raw"], 5 * expected.unsqueeze(1))


@pytest.mark.parametrize("form", ["sin", "unoriented"])
def test_on_a_plane_the_loss_is_zero_for_its_normal_either_way_round(form, quadric_patches):
    """The regression's target on a plane patch is its normal: the estimator's normal made ±z
    gives loss 0 exactly against +z, the unoriented form is PCPNet's min over ±n of the squared
    distance, and a normal in the plane costs 1 (sin) or 2 (unoriented)."""
    est = regression().eval()
    patch = quadric_patches(4, 32)
    patch[..., 2] = 0
    out = est(patch)
    loss = NormalLoss(form=form, feature_transform=0.0)
    for sign in (1.0, -1.0):
        out.normal = sign * Z.expand(4, 3)
        assert loss(out, Z.expand(4, 3))["total"].item() == 0
    out.normal = torch.tensor([1.0, 0.0, 0.0]).expand(4, 3)
    assert loss(out, Z.expand(4, 3))["total"].item() == pytest.approx(1.0 if form == "sin" else 2.0)
    g = torch.Generator().manual_seed(0)
    n, t = (torch.nn.functional.normalize(torch.randn(6, 3, generator=g), dim=-1) for _ in range(2))
    out.normal, out.transforms = n, {}
    pcpnet = torch.min((n - t).pow(2).sum(1), (n + t).pow(2).sum(1)).mean()  # train_pcpnet.py, ms_euclidean
    expected = pcpnet if form == "unoriented" else torch.linalg.cross(n, t).norm(dim=-1).mean()
    torch.testing.assert_close(loss(out, t)["center"], expected)


def test_gradients_reach_every_parameter(quadric_patches):
    est = perturb(regression())
    losses = NormalLoss(form="unoriented")(est(quadric_patches(6, 32, noise=0.01)), Z.expand(6, 3))
    assert set(losses) == {"total", "center", "reg"} and losses["reg"] > 0
    losses["total"].backward()
    missing = [name for name, p in est.named_parameters() if p.grad is None or not p.grad.abs().sum() > 0]
    assert missing == [] and any(name.startswith("fit.") for name, _ in est.named_parameters())


def test_the_regression_needs_a_backbone():
    with pytest.raises(ValueError, match="RegressionFit asks for global_feature"):
        NormalEstimator(None, UniformWeighting(), NoSelection(), NoUpdate(), RegressionFit(8, 32))


def test_the_loss_falls_when_overfitting_a_batch(quadric_patches):
    torch.manual_seed(1)
    est, loss_fn = regression(), NormalLoss(form="unoriented")
    patch = quadric_patches(16, 48, noise=0.05, seed=1)
    optimizer = torch.optim.Adam(est.parameters(), lr=3e-3)
    history = []
    for _ in range(30):
        optimizer.zero_grad()
        loss = loss_fn(est(patch), Z.expand(16, 3))["total"]
        loss.backward()
        optimizer.step()
        history.append(loss.item())
    assert sum(history[-5:]) < 0.5 * sum(history[:5]), history[::5]


def test_unknown_loss_form_is_refused_by_key():
    with pytest.raises(ValueError, match="loss.form='cos': expected one of sin, unoriented"):
        NormalLoss(form="cos")


def test_pcpnets_release_loss_is_its_ms_euclidean_on_the_raw_output_without_a_regulariser(quadric_patches):
    """loss=pcpnet_release: mean min(|o - t|^2, |o + t|^2) on the raw output o (train_pcpnet.py,
    compute_loss with its defaults), whatever the unit normal and the transforms say."""
    est = perturb(regression())
    out = est(quadric_patches(6, 32, noise=0.01))
    g = torch.Generator().manual_seed(2)
    raw, t = torch.randn(6, 3, generator=g) * 3, torch.nn.functional.normalize(torch.randn(6, 3, generator=g), dim=-1)
    out.extra_normals = {"raw": raw.unsqueeze(1)}
    losses = NormalLoss(form="unoriented", raw=True, feature_transform=0.0)(out, t)
    expected = torch.min((raw - t).pow(2).sum(1), (raw + t).pow(2).sum(1)).mean()
    torch.testing.assert_close(losses["total"], expected)
    assert losses["reg"].item() == 0 and out.transforms["feature"] is not None


def test_the_raw_loss_needs_a_regression_and_the_squared_distance():
    with pytest.raises(ValueError, match=r"loss.raw=true with loss.form=sin: .*set loss.form=unoriented"):
        NormalLoss(form="sin", raw=True)
    with pytest.raises(ValueError, match=r"loss.raw=1: expected true"):
        NormalLoss(form="unoriented", raw=1)
    out = regression().eval()(torch.zeros(2, 16, 3))
    out.extra_normals = {}
    with pytest.raises(ValueError, match=r"loss.raw=true reads the raw output that only a regression gives"):
        NormalLoss(form="unoriented", raw=True)(out, Z.expand(2, 3))
