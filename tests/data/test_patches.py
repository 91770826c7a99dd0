from __future__ import annotations

import numpy as np
import pytest
import torch

from ablate.data.patches import _SMALL_K, PatchExtractor, make_patches
from ablate.geometry.frames import to_world
from ablate.geometry.knn import morton_order, nearest_neighbors


@pytest.fixture
def cloud():
    return np.random.default_rng(0).normal(size=(500, 3))


# Both k-NN backends (pykdtree up to _SMALL_K, cKDTree above), queries out of and in spatial order.
@pytest.mark.parametrize("r", [32, _SMALL_K + 1])
@pytest.mark.parametrize("in_space_order", [False, True])
def test_frame_and_contents(cloud, r, in_space_order):
    extractor = PatchExtractor(cloud)
    query = np.sort(extractor.spatial_order[:4]) if not in_space_order else extractor.spatial_order[:4]
    if not in_space_order:
        assert (np.diff(extractor.spatial_rank[query]) < 0).any()
    patches = extractor.extract(query, r)
    assert patches.points.shape == (4, r, 3) and patches.points.dtype == torch.float32
    assert patches.rotation.shape == (4, 3, 3) and patches.neighbor_idx.dtype == torch.int64
    rot = patches.rotation.double()
    torch.testing.assert_close(rot.transpose(1, 2) @ rot, torch.eye(3, dtype=torch.float64).expand(4, 3, 3), atol=1e-6, rtol=0)
    torch.testing.assert_close(torch.linalg.det(rot), torch.ones(4, dtype=torch.float64), atol=1e-6, rtol=0)
    # Neighbours: a brute-force kNN, query first.
    dist = np.linalg.norm(cloud[query][:, None] - cloud[None], axis=-1)
    brute = np.argsort(dist, axis=1)[:, :r]
    idx = patches.neighbor_idx.numpy()
    assert (idx[:, 0] == query).all()
    assert all(set(a) == set(b) for a, b in zip(idx, brute))
    # The convention: ((cloud[idx] - center) / scale) @ rotation, unit size.
    expected = (cloud[idx] - cloud[query][:, None]) / patches.scale.double().numpy()[:, None, None] @ rot.numpy()
    np.testing.assert_allclose(patches.points.numpy(), expected, atol=1e-5)
    np.testing.assert_allclose(patches.points.norm(dim=-1).amax(1).numpy(), 1, atol=1e-5)
    np.testing.assert_allclose(patches.center.numpy(), cloud[query], atol=1e-6)


def test_planar_patch_normal():
    rng = np.random.default_rng(1)
    # A tilted plane with a little noise: the local z axis is its normal.
    normal = np.array([1.0, 2.0, 2.0]) / 3
    basis = np.linalg.svd(normal[None])[2][1:]  # two in-plane directions
    cloud = rng.uniform(-1, 1, (2000, 2)) @ basis + 1e-3 * rng.normal(size=(2000, 1)) * normal
    patches = PatchExtractor(cloud).extract(np.arange(10), 64)
    z = patches.rotation[:, :, 2].double().numpy()
    np.testing.assert_allclose(np.abs(z @ normal), 1, atol=1e-3)
    # The ground-truth normal taken into the local frame and back.
    gt = torch.from_numpy(np.tile(normal, (10, 1))).float()
    local = (gt.unsqueeze(1) @ patches.rotation).squeeze(1)
    assert (local[:, 2].abs() > 0.999).all()  # along local z
    torch.testing.assert_close(to_world(local, patches.rotation), gt, atol=1e-6, rtol=0)
    world_pts = to_world(patches.points, patches.rotation) * patches.scale[:, None, None] + patches.center[:, None]
    np.testing.assert_allclose(world_pts.numpy(), cloud[patches.neighbor_idx.numpy()], atol=1e-5)


def test_duplicates_and_limits(cloud):
    doubled = np.concatenate([cloud, cloud])  # every point has a twin at distance 0
    patches = PatchExtractor(doubled).extract(np.arange(0, 1000, 50), 8)
    assert (patches.neighbor_idx[:, 0].numpy() == np.arange(0, 1000, 50)).all()
    flat = PatchExtractor(np.zeros((5, 3))).extract(np.array([2]), 5)
    assert torch.isfinite(flat.points).all() and flat.scale.item() == 1.0
    with pytest.raises(ValueError, match=r"r=501.*N=500"):
        PatchExtractor(cloud).extract(np.array([0]), 501)


@pytest.mark.parametrize("r", [32, _SMALL_K + 1])
def test_device_knn_gives_the_kd_trees_patches(cloud, r, monkeypatch):
    """nearest_neighbors (distances + top-k, the datamodule.device path) against the KD-trees:
    the same neighbours and distances, so the same patches; in blocks of queries too."""
    extractor = PatchExtractor(cloud)
    query = np.random.default_rng(2).choice(len(cloud), 40, replace=False)
    kd = extractor.extract(query, r)
    monkeypatch.setattr("ablate.geometry.knn._DISTANCE_BLOCK", 7 * len(cloud))  # blocks of 7 queries
    idx, dist = nearest_neighbors(torch.from_numpy(cloud), torch.from_numpy(query), r)
    assert torch.equal(idx, kd.neighbor_idx)  # random points: no ties
    np.testing.assert_allclose(dist.numpy(), extractor.neighbors(query, r)[1], rtol=1e-12)
    device = make_patches(torch.from_numpy(cloud), idx, dist)
    for name in ("points", "rotation", "center", "scale"):
        assert torch.equal(getattr(device, name), getattr(kd, name)), name


def test_device_knn_puts_the_query_first_among_duplicates(cloud):
    doubled = torch.from_numpy(np.concatenate([cloud, cloud]))
    query = torch.arange(0, 1000, 50)
    idx, dist = nearest_neighbors(doubled, query, 8)
    assert torch.equal(idx[:, 0], query) and (dist[:, :2] == 0).all()
    assert (idx[:, 1] - idx[:, 0]).abs().eq(500).all()  # the twin next
    with pytest.raises(ValueError, match=r"r=1001.*N=1000"):
        nearest_neighbors(doubled, query, 1001)


def test_morton_order_is_a_local_permutation(cloud):
    order = morton_order(cloud)
    assert np.array_equal(np.sort(order), np.arange(len(cloud)))
    step = np.linalg.norm(np.diff(cloud[order], axis=0), axis=1)
    shuffled = np.linalg.norm(np.diff(cloud, axis=0), axis=1)  # the cloud is in random order
    assert np.median(step) < 0.3 * np.median(shuffled)
    assert np.array_equal(np.sort(morton_order(np.ones((7, 3)))), np.arange(7))  # no extent
