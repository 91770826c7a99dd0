"""The PCA frame's handedness (README "Differences from the paper's text"): DeepFit's release uses
the raw SVD basis, so some patches come mirrored; ablate's frames are right-handed
(geometry/pca.py). A mirror cannot change the fit: it changes only what the network sees."""

from __future__ import annotations

import pytest
import torch

from ablate.geometry.jet import fit_jet
from ablate.geometry.pca import pca_frame
from ablate.model.backbone import PointNetBackbone
from ablate.model.update import PointwiseUpdate
from ablate.model.weighting import DeepFitWeighting

MIRRORS = [(-1.0, 1.0, 1.0), (1.0, -1.0, 1.0), (1.0, 1.0, -1.0)]  # a tangent axis or the normal axis


def curved_patches(quadric_patches, random_rotation, batch=16, n=128):
    """Noisy cubic patches, query at the origin, turned off the axes (world coordinates)."""
    p = quadric_patches(batch, n, seed=1, noise=0.02).double()
    p[..., 2] += 0.3 * p[..., 0] ** 3 - 0.2 * p[..., 0] * p[..., 1] ** 2
    p = p - p[:, :1]
    return p @ random_rotation(2, batch).double().transpose(1, 2)


@pytest.mark.parametrize("order", [1, 2, 3, 4])
@pytest.mark.parametrize("mirror", MIRRORS)
def test_the_jet_fit_gives_the_same_unoriented_normals_in_a_mirrored_frame(order, mirror, quadric_patches, random_rotation):
    """Flipping x (or y) flips the sign of every monomial odd in it: M' = M D, so β' = D β (the
    ridge sees the same diagonal) and the normal (−β_x, −β_y, 1) mapped back is the same;
    flipping z flips β and the normal's sign. Bit for bit, up to that sign."""
    world = curved_patches(quadric_patches, random_rotation)
    frame = pca_frame(world)
    assert torch.allclose(torch.linalg.det(frame), torch.ones(len(world), dtype=frame.dtype))  # right-handed
    mirrored = frame @ torch.diag(torch.tensor(mirror, dtype=frame.dtype))  # det -1, like a raw SVD basis
    w = torch.rand(world.shape[:2], generator=torch.Generator().manual_seed(3), dtype=world.dtype)
    a, b = fit_jet(world @ frame, w, order), fit_jet(world @ mirrored, w, order)
    for n_a, n_b in ((a.normal.unsqueeze(1) @ frame.transpose(1, 2), b.normal.unsqueeze(1) @ mirrored.transpose(1, 2)),
                     (a.point_normals @ frame.transpose(1, 2), b.point_normals @ mirrored.transpose(1, 2))):
        sign = torch.sign((n_a * n_b).sum(-1, keepdim=True))
        assert torch.equal(n_a, n_b * sign)


def test_the_point_update_moves_mirrored_points_to_the_mirrored_place(quadric_patches):
    """Given the same features, the update's neighbours (distances) and offsets (sums of edge
    vectors) follow a mirror: handedness reaches the update only through the features."""
    points = quadric_patches(4, 40, seed=2, noise=0.01)
    features = torch.randn(4, 40, 8, generator=torch.Generator().manual_seed(4))
    update = PointwiseUpdate(feature_dim=8, m=6)
    torch.nn.init.normal_(update.relation.weight)
    mirror = torch.diag(torch.tensor(MIRRORS[0]))
    moved = update(points, features)
    assert not torch.allclose(moved, points)
    torch.testing.assert_close(update(points @ mirror, features), moved @ mirror)


def test_the_network_sees_a_mirrored_patch_as_another_input(quadric_patches):
    """The QSTN rotates (det +1) and cannot undo a mirror, and PointNet is not mirror-invariant:
    a learned run's weights, and so its normals, can depend on the frame's handedness."""
    torch.manual_seed(0)
    net = PointNetBackbone(width=0.125, stn_init="default")
    head = DeepFitWeighting(point_dim=net.point_dim, global_dim=net.global_dim, width=0.125)
    points = quadric_patches(8, 64, seed=3, noise=0.01)
    out = net(points)
    head(out.point_features, out.global_feature)  # BatchNorm statistics
    net.eval()
    head.eval()
    mirrored = points @ torch.diag(torch.tensor(MIRRORS[0]))
    weights = [head(o.point_features, o.global_feature) for o in (net(points), net(mirrored))]
    assert not torch.allclose(*weights, atol=1e-4)
