"""Lenssen et al.'s fit as released (fit=lenssen, model/lenssen.py): its network's state-dict
keys, its edge features against a direct computation, exact planes, invariance to the order of
the neighbours, and the pruned computation against one of every node; its loss and config."""

import numpy as np
import pytest
import torch

from ablate.core.config import ConfigError
from ablate.geometry.graph import edge_offsets, knn_graph, point_pair_features, rms_edge_length
from ablate.geometry.pca import pca_normals, sym3eig_sign
from ablate.model import NoSelection, NormalEstimator, NoUpdate, UniformWeighting
from ablate.model.lenssen import LenssenFit
from ablate.model.losses import NormalLoss
from ablate.pipeline.checks import validate
from support import compose_config

# The release's stored files (trained_models/network_k*.pt), as read from networks/gnn.py
# (GNNFixedK) and its scripts (NormalEstimation.stepWeights): key -> shape.
RELEASE_KEYS = {
    f"stepWeights.{layer}.{index}.{kind}": shape
    for layer, sizes in [("layer1", (8, 32, 16)), ("layerg", (19, 32, 8)), ("layer2", (24, 32, 16)),
                         ("layerg2", (16, 32, 8)), ("layer3", (24, 32, 16)), ("layerg3", (16, 32, 12)),
                         ("layer4", (27, 64, 1))]
    for index, (inputs, outputs) in [(0, sizes[:2]), (2, sizes[1:])]
    for kind, shape in [("weight", (outputs, inputs)), ("bias", (outputs,))]
}


def surface_patches(batch: int, n: int, seed: int = 0, noise: float = 0.0) -> torch.Tensor:
    """Patches (batch, n, 3) as the data layer makes them: the n points nearest to a query at the
    origin of z = a x² + b y² (+ noise), by ascending distance, the query first."""
    g = torch.Generator().manual_seed(seed)
    xy = torch.rand(batch, 4 * n, 2, generator=g) * 2 - 1
    ab = torch.rand(batch, 1, 2, generator=g) - 0.5
    z = (ab * xy.square()).sum(-1) + noise * torch.randn(batch, 4 * n, generator=g)
    points = torch.cat([xy, z.unsqueeze(-1)], -1)
    points[:, 0] = 0
    order = points.norm(dim=-1).argsort(1)[:, :n]
    return torch.gather(points, 1, order.unsqueeze(-1).expand(-1, -1, 3))


def randomise(module):
    """Every parameter drawn at random: a network far from its start. (Spread wider, e.g. std 0.5,
    its softmax puts all weight on one point of a neighbourhood, which spans no plane.)"""
    for p in module.parameters():
        torch.nn.init.normal_(p, std=0.2)
    return module


def test_the_state_dict_is_the_releases_and_its_files_load_with_weights_only(tmp_path):
    fit = LenssenFit()
    assert {key: tuple(value.shape) for key, value in fit.state_dict().items()} == RELEASE_KEYS
    g = torch.Generator().manual_seed(0)
    stored = {key: torch.randn(shape, generator=g) for key, shape in RELEASE_KEYS.items()}
    torch.save(stored, tmp_path / "network_k64.pt")
    fit.load_state_dict(torch.load(tmp_path / "network_k64.pt", weights_only=True))
    assert all(torch.equal(value, stored[key]) for key, value in fit.state_dict().items())


def _release_sign(normal: np.ndarray) -> np.ndarray:
    largest = int(np.argmax(np.abs(normal)))
    return normal if np.sign(normal[largest]) == (1, -1, 1)[largest] else -normal


def _pca_normal(points: np.ndarray) -> np.ndarray:
    centred = points - points.mean(0)
    return _release_sign(np.linalg.eigh(centred.T @ centred)[1][:, 0])


def _cosine(a: np.ndarray, b: np.ndarray) -> float:
    norms = np.linalg.norm(a) * np.linalg.norm(b)
    return 0.0 if norms < 1e-8 else float(a @ b / norms)


def test_each_edge_feature_of_the_first_fit_is_its_direct_computation():
    """The network's inputs at the query, computed here point by point: the offsets to its k
    nearest patch points (and itself) times 0.2 / the RMS distance of every point's 16 nearest
    (self-loops counted), the weights 1/k, and the four point-pair features from the unweighted
    PCA normals (torch_sym3eig's sign) of each point's k + 1 points."""
    k, b, n = 12, 2, 60
    angle = torch.tensor(1.2)  # about x, so that the normals are mostly y, where the sign rule is −
    tilt = torch.tensor([[1.0, 0.0, 0.0], [0.0, angle.cos(), angle.sin()], [0.0, -angle.sin(), angle.cos()]])
    patch = surface_patches(b, n, noise=0.02) @ tilt
    fit = LenssenFit(k_test=k, fits_test=1).eval()
    seen = []
    fit.stepWeights.register_forward_pre_hook(lambda module, args: seen.append(args) if len(args[0]) else None)
    with torch.no_grad():
        fit(patch, torch.ones(b, n))
    (offsets, weights, pair, normals), = seen  # one fit, the query's rows alone
    for q in range(b):
        p = patch[q].double().numpy()
        distance = np.linalg.norm(p[:, None] - p[None], axis=-1)
        nearest = np.argsort(distance, axis=1, kind="stable")  # each point first (distance 0)
        scale = 0.2 / np.sqrt(np.mean(np.take_along_axis(distance, nearest[:, :17], 1) ** 2))
        node_normals = np.stack([_pca_normal(p[nearest[i, :k + 1]]) for i in range(n)])
        neighbours = nearest[0, :k + 1]
        d = p[neighbours] - p[0]
        np.testing.assert_allclose(offsets[q].numpy(), d * scale, atol=1e-5)
        np.testing.assert_allclose(weights[q].numpy(), np.full(k + 1, 1 / k), rtol=1e-6)
        np.testing.assert_allclose(normals[q].numpy(), node_normals[0], atol=1e-5)
        direct = [[_cosine(node_normals[0], d[e]), _cosine(node_normals[j], d[e]),
                   _cosine(node_normals[0], node_normals[j]), np.linalg.norm(d[e]) * scale]
                  for e, j in enumerate(neighbours)]
        np.testing.assert_allclose(pair[q].numpy(), np.array(direct), atol=1e-5)


@pytest.mark.parametrize("training", [False, True], ids=["test", "train"])
def test_every_fit_of_a_noiseless_plane_is_its_normal(training, random_rotation):
    """Whatever the network's weights, a weighted PCA plane of points on a plane is that plane."""
    rotation = random_rotation(1, 1)[0]
    patch = surface_patches(3, 80, seed=1) * torch.tensor([1.0, 1.0, 0.0]) @ rotation
    fit = randomise(LenssenFit(k_train=16, k_test=20)).train(training)
    normal, _, extra = fit(patch, torch.ones(3, 80))
    plane = torch.from_numpy(_release_sign(rotation[2].numpy())).expand(3, 3)  # z in the patch's axes
    assert extra["iterations"].shape == (3, 8 if training else 4, 3)
    torch.testing.assert_close(extra["iterations"], plane.unsqueeze(1).expand_as(extra["iterations"]),
                               atol=1e-5, rtol=0)
    assert torch.equal(normal, extra["iterations"][:, -1])


def test_an_order_of_the_neighbours_leaves_the_normal_unchanged():
    patch = surface_patches(3, 90, seed=2, noise=0.03)
    fit = randomise(LenssenFit(k_test=24)).eval()
    shuffled = torch.cat([patch[:, :1], patch[:, 1:][:, torch.randperm(89)]], 1)
    with torch.no_grad():
        a, b = fit(patch, torch.ones(3, 90))[2]["iterations"], fit(shuffled, torch.ones(3, 90))[2]["iterations"]
    torch.testing.assert_close(a, b, atol=2e-6, rtol=0)


def every_node(fit: LenssenFit, points: torch.Tensor, k: int, fits: int) -> torch.Tensor:
    """The release's loop on every node of the patch graph, detached between fits: the query's
    normal after each fit (B, fits, 3)."""
    b, n, _ = points.shape
    index = knn_graph(points, k)
    scale = 0.2 / rms_edge_length(edge_offsets(points, knn_graph(points, 16)))
    offsets = edge_offsets(points, index).flatten(0, 1)
    node_scale = scale.repeat_interleave(n).unsqueeze(1)
    normals = sym3eig_sign(pca_normals(offsets))
    weights = torch.full(offsets.shape[:2], 1.0 / k)
    query = []
    for _ in range(fits):
        normals, weights = normals.detach(), weights.detach()
        ends = normals.view(b, n, 3)[torch.arange(b).view(-1, 1, 1), index].flatten(0, 1)
        pair = point_pair_features(offsets, normals.unsqueeze(1), ends, node_scale)
        weights = fit.stepWeights(offsets * node_scale.unsqueeze(-1), weights, pair, normals)
        normals = sym3eig_sign(pca_normals(offsets, weights))
        query.append(normals.view(b, n, 3)[:, 0])
    return torch.stack(query, 1)


def test_the_query_is_that_of_computing_every_node_with_its_gradients():
    """fit t runs on the nodes within fits − t hops and with a gradient on the query only: its
    normals, and the gradient of each fit's loss, are those of the whole graph's loop."""
    patch = surface_patches(2, 70, seed=3, noise=0.03)
    fit = randomise(LenssenFit(k_train=16, fits_train=3, dropout=0.0))
    torch.manual_seed(0)
    gt = torch.nn.functional.normalize(torch.randn(2, 3), dim=-1)
    ours = fit(patch, torch.ones(2, 70))[2]["iterations"]
    reference = every_node(fit, patch, 16, 3)
    torch.testing.assert_close(ours, reference, atol=1e-5, rtol=0)
    for t in range(3):
        grads = [torch.autograd.grad((normals[:, t] * gt).sum(), fit.parameters(), retain_graph=True)
                 for normals in (ours, reference)]
        for mine, theirs in zip(*grads):
            torch.testing.assert_close(mine, theirs, atol=1e-5, rtol=1e-4)


def test_training_and_evaluation_use_their_own_k_and_fits():
    fit = LenssenFit(k_train=10, k_test=20, fits_train=3, fits_test=2)
    seen = []
    fit.stepWeights.register_forward_pre_hook(lambda module, args: seen.append(args[0].shape[1]))
    patch = surface_patches(2, 40, noise=0.02)
    assert fit.train()(patch, None)[2]["iterations"].shape == (2, 3, 3) and set(seen) == {11}
    seen.clear()
    with torch.no_grad():
        assert fit.eval()(patch, None)[2]["iterations"].shape == (2, 2, 3) and set(seen) == {21}


def test_the_estimator_without_a_backbone_trains_it_with_the_per_fit_distance_loss():
    est = NormalEstimator(None, UniformWeighting, NoSelection(), NoUpdate, LenssenFit(k_train=12, fits_train=3))
    assert est.trainable
    patch = surface_patches(4, 50, seed=4, noise=0.02)
    gt = torch.tensor([0.0, 0.0, 1.0]).expand(4, 3)
    out = est(patch)
    losses = NormalLoss(form="distance", iterations=1.0)(out, gt)
    fits = out.extra_normals["iterations"]
    direct = sum(torch.minimum((fits[:, t] - gt).norm(dim=-1), (fits[:, t] + gt).norm(dim=-1)).mean()
                 for t in range(3))
    torch.testing.assert_close(losses["total"], direct)
    losses["total"].backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in est.parameters())


@pytest.mark.parametrize(("overrides", "message"), [
    (["points_per_patch=64"], "fit.k_test=64: a point has only points_per_patch - 1 = 63 other points"),
    (["fit.k_train=1"], "fit.k_train=1: expected an integer >= 2"),
])
def test_a_patch_too_small_for_the_graph_is_one_config_error(overrides, message):
    with pytest.raises(ConfigError, match=message):
        validate(compose_config(["+experiment=lenssen", *overrides]))


@pytest.mark.parametrize(("key", "value"), [("fits_test", 0), ("k_train", 1), ("dropout", 1.0), ("offset_scale", 0)])
def test_a_bad_setting_names_its_key(key, value):
    with pytest.raises(ConfigError, match=f"fit.{key}={value}"):
        LenssenFit(**{key: value})
