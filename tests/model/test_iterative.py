"""The iteratively re-weighted PCA plane (fit=iterative, Lenssen et al.'s idea) and its loss."""

import pytest
import torch

from ablate.pipeline.classic import classic_estimator
from ablate.core.config import ConfigError
from ablate.model import DeepFitWeighting, NoSelection, NormalEstimator, NoUpdate, PointNetBackbone, UniformWeighting
from ablate.model.fit import PCAFitter
from ablate.model.iterative import IterativePCAFitter, local_normals
from ablate.model.losses import NormalLoss, sin_angle

Z = torch.tensor([0.0, 0.0, 1.0])


def iterative(iterations=3, width=0.125, weighting=None, **backbone):
    return NormalEstimator(
        PointNetBackbone(width=width, **backbone),
        weighting or (lambda point_dim, global_dim: DeepFitWeighting(point_dim, global_dim, width=width)),
        NoSelection(), NoUpdate,
        lambda point_dim, global_dim: IterativePCAFitter(point_dim, global_dim, iterations, width=width, local_neighbors=8),
    )


def randomise(module):
    """Every parameter of ``module`` drawn at random (a re-weighting far from any start)."""
    for p in module.parameters():
        torch.nn.init.normal_(p, std=0.5)
    return module


def test_one_iteration_with_uniform_weights_is_classic_pca(quadric_patches):
    """The same patch, bit for bit: the classic PCA estimator, PCAFitter, and the learned estimator
    with uniform weights and one iteration (its transformers start at the identity)."""
    patch = quadric_patches(5, 64, noise=0.05)
    classic = classic_estimator("pca")(patch).normal
    fit = IterativePCAFitter(point_dim=4, global_dim=8, iterations=1)
    normal, point_normals, extra = fit(patch, torch.ones(5, 64), torch.randn(5, 64, 4))
    assert torch.equal(normal, classic) and torch.equal(normal, PCAFitter()(patch, torch.ones(5, 64))[0])
    assert torch.equal(extra["iterations"], classic.unsqueeze(1))
    assert torch.equal(point_normals, classic.unsqueeze(1).expand(-1, 64, -1))
    est = iterative(iterations=1, weighting=UniformWeighting).eval()
    with torch.no_grad():
        assert torch.equal(est(patch).normal, classic)


@pytest.mark.parametrize("seed", [0, 1])
def test_every_iteration_of_a_noiseless_plane_is_its_normal(seed, quadric_patches, random_rotation):
    """Whatever the weights, a weighted PCA plane of points on a plane is that plane: each of the
    iterations gives its normal, with a randomly drawn re-weighting."""
    torch.manual_seed(seed)
    patch = quadric_patches(4, 48, seed=seed)
    patch[..., 2] = 0
    rotation = random_rotation(seed, 4)
    plane = patch @ rotation
    fit = randomise(IterativePCAFitter(point_dim=6, global_dim=8, iterations=4, local_neighbors=8))
    normal, _, extra = fit(plane, torch.rand(4, 48) + 0.01, torch.randn(4, 48, 6))
    truth = (Z @ rotation).unsqueeze(1)  # the plane's normal (B, 1, 3)
    assert extra["iterations"].shape == (4, 4, 3)
    assert sin_angle(extra["iterations"], truth).max() < 1e-5
    torch.testing.assert_close(sin_angle(local_normals(plane, 8), truth), torch.zeros(4, 48), atol=1e-5, rtol=0)
    assert torch.equal(normal, extra["iterations"][:, -1])


def test_reweighting_reads_the_residuals_of_the_current_plane(quadric_patches):
    """An outlier far off the plane: a re-weighting that gives low weight to large distances
    (its logit 5 − 100 |d_j|) all but fits the plane of the other points, where PCA of all is tilted."""
    patch = quadric_patches(1, 40, seed=2)
    patch[..., 2] = 0
    patch[0, 0] = torch.tensor([0.9, 0.0, 0.6])
    fit = IterativePCAFitter(point_dim=1, global_dim=8, iterations=3)
    for p in fit.parameters():
        torch.nn.init.zeros_(p)
    with torch.no_grad():  # h = 1 on the distance (input 1 of [f, |d|, |cos|, w]) through to the logit
        fit.point[0].weight[0, 1] = 1.0
        fit.point[2].weight[0, 0] = 1.0
        fit.weight[0].weight[0, 0] = 1.0
        fit.weight[2].weight[0, 0] = -100.0
        fit.weight[2].bias[0] = 5.0
    _, _, extra = fit(patch, torch.ones(1, 40), torch.zeros(1, 40, 1))
    tilt = sin_angle(extra["iterations"][0], Z.expand(3, 3))
    assert tilt[0] > 0.05 and tilt[-1] < 0.02 * tilt[0]


@pytest.mark.parametrize("each", [0.0, 1.0], ids=["final", "each"])
def test_gradients_reach_every_learned_parameter(each, quadric_patches):
    est = iterative()
    for module in [est.backbone.qstn.net.out, est.backbone.fstn.net.out]:
        torch.nn.init.normal_(module.weight, std=0.05)
        torch.nn.init.normal_(module.bias, std=0.05)
    out = est(quadric_patches(6, 32, noise=0.02))
    losses = NormalLoss(iterations=each)(out, Z.expand(6, 3))
    losses["total"].backward()
    missing = [name for name, p in est.named_parameters() if p.grad is None or not p.grad.abs().sum() > 0]
    assert missing == []
    assert all(torch.isfinite(p.grad).all() for p in est.parameters())
    assert {name.split(".")[0] for name, _ in est.named_parameters()} == {"backbone", "weighting", "fit"}


def test_the_iterations_term_is_the_sum_of_the_earlier_iterations_errors(quadric_patches):
    out = iterative().eval()(quadric_patches(3, 32, noise=0.05))
    normals = out.extra_normals["iterations"]
    assert normals.shape == (3, 3, 3) and torch.equal(normals[:, -1], out.normal)
    gt = Z.expand(3, 3)
    losses = NormalLoss(iterations=0.5, feature_transform=0.0)(out, gt)
    earlier = sum(sin_angle(normals[:, t], gt).mean() for t in range(2))
    torch.testing.assert_close(losses["iterations"], earlier)
    torch.testing.assert_close(losses["total"], sin_angle(out.normal, gt).mean() + 0.5 * earlier)


def test_the_iterations_term_needs_an_iterative_fit(quadric_patches):
    est = NormalEstimator(PointNetBackbone(width=0.125), UniformWeighting, NoSelection(), NoUpdate, PCAFitter())
    with pytest.raises(ValueError, match="only an iterative fit gives"):
        NormalLoss(iterations=1.0)(est(quadric_patches(2, 32)), Z.expand(2, 3))


@pytest.mark.parametrize(("key", "value", "message"), [
    ("iterations", 0, "fit.iterations=0: expected an integer >= 1"),
    ("local_neighbors", 1, "fit.local_neighbors=1: expected an integer >= 2"),
])
def test_bad_settings_are_refused_by_key(key, value, message):
    with pytest.raises(ConfigError, match=message):
        IterativePCAFitter(point_dim=4, global_dim=8, **{key: value})
