import pytest
import torch

from ablate.geometry.jet import fit_jet
from ablate.model import (
    DeepFitLoss,
    DeepFitWeighting,
    JetFitter,
    NoSelection,
    NormalEstimator,
    NoUpdate,
    PCAFitter,
    PointNetBackbone,
    PointwiseUpdate,
    TopKSelection,
    UniformWeighting,
)
from ablate.geometry.pca import pca_normals


def learned(width=0.125, k=None, update=True, order=3, **backbone):
    """A learned estimator; weighting/update passed as factories as Hydra's _partial_ does."""
    return NormalEstimator(
        backbone=PointNetBackbone(width=width, **backbone),
        weighting=lambda point_dim, global_dim: DeepFitWeighting(point_dim, global_dim, width=width),
        selection=NoSelection() if k is None else TopKSelection(k),
        update=(lambda feature_dim: PointwiseUpdate(feature_dim, m=8)) if update else NoUpdate,
        fit=JetFitter(order),
    )


def perturb(est):
    """Move the identity-initialised parts (QSTN, feature STN, update) off their start."""
    for module in [est.backbone.qstn.net.out, est.backbone.fstn.net.out, est.update.relation]:
        torch.nn.init.normal_(module.weight, std=0.05)
        torch.nn.init.normal_(module.bias, std=0.05)
    return est


def test_output_shapes_with_update_and_topk(quadric_patches):
    out = learned(k=10)(quadric_patches(4, 32))
    assert out.normal.shape == (4, 3) and out.point_normals.shape == (4, 10, 3)
    assert out.weights.shape == (4, 32) and out.selected_weights.shape == (4, 10)
    assert out.selected_index.shape == (4, 10) and out.fitted_points.shape == (4, 10, 3)
    torch.testing.assert_close(out.normal.norm(dim=-1), torch.ones(4))
    torch.testing.assert_close(out.selected_weights, out.weights.gather(1, out.selected_index))
    assert set(out.transforms) == {"point", "feature"}


class OwnUpdate(torch.nn.Module):
    """A user's update written to the contract before ``rows``: forward(points, point_features)."""

    def __init__(self, feature_dim):
        super().__init__()
        self.inner = PointwiseUpdate(feature_dim, m=8)

    def forward(self, points, point_features):
        return self.inner(points, point_features)


@pytest.mark.parametrize("own", [False, True])
def test_fitted_only_moves_the_fitted_points_bit_identically(own, quadric_patches):
    """Inference moves only the top-k points through the update; every bit of the output is the
    same as moving all of them, the neighbour search included (patches with tied distances)."""
    est = perturb(learned(k=10)).eval()
    if own:
        est = NormalEstimator(est.backbone, est.weighting, est.selection, OwnUpdate(est.backbone.point_dim),
                              est.fit).eval()
        est.update.inner.load_state_dict(perturb(learned(k=10)).update.state_dict())
    patch = quadric_patches(6, 40)
    patch[:, 20:] = torch.round(patch[:, 20:] * 4) / 4  # a grid: many equal distances
    with torch.no_grad():
        every, fitted = est(patch), est(patch, fitted_only=True)
    assert every.updated_points.shape == (6, 40, 3)
    assert fitted.updated_points is None if not own else fitted.updated_points.shape == (6, 40, 3)
    for name in ("normal", "point_normals", "fitted_points", "selected_weights", "selected_index"):
        assert torch.equal(getattr(every, name), getattr(fitted, name)), name
    torch.testing.assert_close(every.fitted_points, every.updated_points.gather(
        1, every.selected_index.unsqueeze(-1).expand(-1, -1, 3)), rtol=0, atol=0)
    assert not torch.equal(every.updated_points, every.patch_points)  # the update did move the points


def test_topk_with_k_equal_r_is_no_selection(quadric_patches):
    est = perturb(learned(k=32)).eval()
    patch = quadric_patches(3, 32)
    with_k = est(patch)
    est.selection = NoSelection()
    without = est(patch)
    torch.testing.assert_close(with_k.normal, without.normal, atol=1e-5, rtol=1e-5)


def test_normal_is_rotated_back_to_the_input_frame(quadric_patches):
    """The QSTN's frame is undone: the output equals the fit in that frame times Rᵀ, and a plane keeps ±z."""
    est = learned(update=False, feature_transform=False)
    half = torch.tensor(0.2)  # a 23° turn about x: the plane stays a height field
    est.backbone.qstn.net.out.bias.data = torch.stack([torch.tensor(0.0), half.sin() / half.cos(), *torch.zeros(2)])
    est.eval()
    patch = quadric_patches(2, 40)
    patch[..., 2] = 0  # the plane z = 0 in the input frame
    out = est(patch)
    rotation = est.backbone(patch).rotation
    assert not torch.allclose(rotation, torch.eye(3).expand_as(rotation), atol=0.1)
    in_qstn_frame = fit_jet(out.fitted_points, out.selected_weights, 3).normal.float()
    torch.testing.assert_close(out.normal, (in_qstn_frame.unsqueeze(1) @ rotation.transpose(1, 2)).squeeze(1))
    torch.testing.assert_close(out.normal.abs(), torch.tensor([0.0, 0.0, 1.0]).expand(2, 3), atol=1e-5, rtol=0)


def test_identity_qstn_gives_the_jet_normal_of_the_weighted_points(quadric_patches):
    est = learned(update=False).eval()
    patch = quadric_patches(3, 40)
    out = est(patch)
    torch.testing.assert_close(out.normal, fit_jet(patch, out.weights, 3).normal.float())


def test_centre_normal_is_invariant_to_point_order(quadric_patches):
    est = perturb(learned(k=12))
    est(quadric_patches(8, 32, seed=1))  # BatchNorm statistics
    est.eval()
    patch = quadric_patches(2, 32, seed=2, noise=0.02)
    perm = torch.randperm(32)
    torch.testing.assert_close(est(patch[:, perm]).normal, est(patch).normal, atol=1e-4, rtol=1e-4)


def test_gradients_reach_every_parameter(quadric_patches):
    est = perturb(learned(k=12))
    patch = quadric_patches(6, 32, noise=0.01)
    losses = DeepFitLoss()(est(patch), torch.tensor([0.0, 0.0, 1.0]).expand(6, 3))
    losses["total"].backward()
    for name, p in est.named_parameters():
        assert p.grad is not None, name
        assert torch.isfinite(p.grad).all(), name
    nonzero = {name.split(".")[0] for name, p in est.named_parameters() if p.grad.abs().sum() > 0}
    assert nonzero == {"backbone", "weighting", "update"}


@pytest.mark.parametrize(
    ("k", "update"), [(None, False), (None, True), (24, False), (24, True)], ids=["baseline", "update", "topk", "full"]
)
def test_loss_falls_when_overfitting_a_batch(k, update, quadric_patches):
    torch.manual_seed(1)
    est = learned(width=0.125, k=k, update=update)
    loss_fn = DeepFitLoss()
    patch = quadric_patches(16, 48, noise=0.1, seed=1)
    gt = torch.tensor([0.0, 0.0, 1.0]).expand(16, 3)
    optimizer = torch.optim.Adam(est.parameters(), lr=3e-3)
    history = []
    for _ in range(50):
        optimizer.zero_grad()
        loss = loss_fn(est(patch), gt)["total"]
        loss.backward()
        optimizer.step()
        history.append(loss.item())
    first, last = sum(history[:5]) / 5, sum(history[-5:]) / 5
    assert last < 0.85 * first, history[::10]


@pytest.mark.parametrize("order", [1, 2, 3])
def test_classic_jet_is_fit_jet(order, quadric_patches):
    est = NormalEstimator(None, UniformWeighting, NoSelection(), NoUpdate, JetFitter(order))
    assert not est.trainable
    patch = quadric_patches(3, 19, noise=0.01)
    out = est(patch)
    torch.testing.assert_close(out.normal, fit_jet(patch, None, order).normal.float())
    torch.testing.assert_close(out.weights, torch.ones(3, 19))
    assert out.transforms == {} and out.selected_index is None


def test_classic_pca_is_pca_normals(quadric_patches):
    est = NormalEstimator(None, UniformWeighting(), NoSelection(), NoUpdate(), PCAFitter())
    patch = quadric_patches(3, 19)
    torch.testing.assert_close(est(patch).normal, pca_normals(patch))


def test_classic_rejects_learned_parts():
    with pytest.raises(ValueError, match="weighting must be uniform"):
        NormalEstimator(None, DeepFitWeighting(8, 32), NoSelection(), NoUpdate(), PCAFitter())
    with pytest.raises(ValueError, match="update none"):
        NormalEstimator(None, UniformWeighting, NoSelection(), PointwiseUpdate(8), PCAFitter())


def test_learned_estimator_is_trainable():
    assert learned().trainable


def test_under_bf16_autocast_the_geometry_stays_float32_and_the_jet_float64(quadric_patches):
    """Mixed precision runs the networks' layers in bfloat16; the QSTN rotation, the weights, the
    point update, the fit and the rotation back stay float32, and the jet solve is float64: the
    fit of the estimator's own fitted points and weights is the same with autocast on and off."""
    est = perturb(learned(k=20)).eval()
    patch = quadric_patches(4, 32)
    with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16):
        out = est(patch)
        jet_on = est.fit(out.fitted_points, out.selected_weights)
    for tensor in (out.normal, out.point_normals, out.weights, out.fitted_points, out.transforms["point"]):
        assert tensor.dtype == torch.float32
    rotation = out.transforms["point"]
    torch.testing.assert_close(rotation @ rotation.transpose(1, 2), torch.eye(3).expand(4, 3, 3), atol=1e-6, rtol=0)
    with torch.no_grad():
        jet_off = est.fit(out.fitted_points, out.selected_weights)
    for on, off in zip(jet_on, jet_off):
        assert torch.equal(on, off)
