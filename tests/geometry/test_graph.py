"""Fixed-k graphs inside patches and their edge features (geometry/graph.py), the quaternion
rotation (geometry/frames.py) and torch_sym3eig's sign (geometry/pca.py), against direct
computations."""

import math

import numpy as np
import pytest
import torch

from ablate.geometry.frames import quaternion_matrix
from ablate.geometry.graph import edge_offsets, knn_graph, point_pair_features, reach, rms_edge_length
from ablate.geometry.pca import sym3eig_sign


def test_the_graph_is_each_point_then_its_k_nearest_by_distance():
    points = torch.rand(2, 30, 3, generator=torch.Generator().manual_seed(0))
    index = knn_graph(points, 6)
    assert index.shape == (2, 30, 7)
    for b in range(2):
        for i in range(30):
            distance = np.linalg.norm(points[b].numpy() - points[b, i].numpy(), axis=1)
            order = [i] + [j for j in np.argsort(distance, kind="stable") if j != i][:6]
            assert index[b, i].tolist() == order
    assert torch.equal(knn_graph(points, 3), index[..., :4])  # the first m + 1 columns: the m-nearest graph
    with pytest.raises(ValueError, match="at least 31 points"):
        knn_graph(points, 30)


def test_the_rms_edge_length_counts_the_self_loops():
    points = torch.rand(3, 20, 3, generator=torch.Generator().manual_seed(1), dtype=torch.float64)
    index = knn_graph(points, 4)
    offsets = edge_offsets(points, index)
    for b in range(3):
        squares = [float((points[b, j] - points[b, i]).square().sum()) for i in range(20) for j in index[b, i]]
        assert len(squares) == 20 * 5 and squares[0] == 0.0
        assert rms_edge_length(offsets)[b].item() == pytest.approx(math.sqrt(sum(squares) / len(squares)), rel=1e-12)


def test_point_pair_features_on_a_sphere_are_its_analytic_angles():
    """On a sphere of radius ρ with outward normals n = p / ρ, an edge of length |d| has
    cos∠(n_i, d) = −|d| / 2ρ, cos∠(n_j, d) = |d| / 2ρ and cos∠(n_i, n_j) = 1 − |d|² / 2ρ²."""
    rho, g = 2.5, torch.Generator().manual_seed(2)
    p = torch.randn(2, 50, 3, generator=g, dtype=torch.float64)
    p = rho * p / p.norm(dim=-1, keepdim=True)
    index = knn_graph(p, 8)
    offsets = edge_offsets(p, index)
    n = p / rho
    n_j = n[torch.arange(2).view(-1, 1, 1), index]
    pair = point_pair_features(offsets, n.unsqueeze(2), n_j, torch.tensor(0.3, dtype=torch.float64))
    length = offsets.norm(dim=-1)
    edges = length > 0
    torch.testing.assert_close(pair[..., 0][edges], (-length / (2 * rho))[edges])
    torch.testing.assert_close(pair[..., 1][edges], (length / (2 * rho))[edges])
    torch.testing.assert_close(pair[..., 2][edges], (1 - length.square() / (2 * rho**2))[edges])
    torch.testing.assert_close(pair[..., 3], 0.3 * length)
    # A self-loop has a zero offset: its two offset angles count as 0, its normal pair as 1.
    assert torch.equal(pair[:, :, 0, :2], torch.zeros(2, 50, 2)) and torch.allclose(pair[:, :, 0, 2], torch.ones(2, 50).double())


def test_reach_is_the_nodes_within_each_number_of_hops_of_point_0():
    points = torch.rand(2, 40, 3, generator=torch.Generator().manual_seed(3))
    index = knn_graph(points, 3)
    masks = reach(index, 3)
    assert len(masks) == 4
    for b in range(2):
        ring = {0}
        for mask in reversed(masks):
            assert set(mask[b].nonzero().flatten().tolist()) == ring
            ring = {int(j) for i in ring for j in index[b, i]}


def test_quaternion_matrix_is_the_rotation_about_its_axis():
    """q = (cos θ/2, sin θ/2 u) rotates v by θ about the unit axis u (Rodrigues' formula)."""
    g = torch.Generator().manual_seed(4)
    u = torch.nn.functional.normalize(torch.randn(5, 3, generator=g, dtype=torch.float64), dim=-1)
    theta = torch.rand(5, generator=g, dtype=torch.float64) * 2 * math.pi
    q = torch.cat([torch.cos(theta / 2).unsqueeze(-1), torch.sin(theta / 2).unsqueeze(-1) * u], -1)
    v = torch.randn(5, 3, generator=g, dtype=torch.float64)
    c, s = torch.cos(theta).unsqueeze(-1), torch.sin(theta).unsqueeze(-1)
    rodrigues = v * c + torch.linalg.cross(u, v) * s + u * (u * v).sum(-1, keepdim=True) * (1 - c)
    torch.testing.assert_close((quaternion_matrix(q) @ v.unsqueeze(-1)).squeeze(-1), rodrigues)


def test_sym3eig_sign_makes_the_largest_component_positive_in_x_and_z_negative_in_y():
    normals = torch.tensor([[0.8, 0.6, 0.0], [-0.8, 0.6, 0.0], [0.0, 0.8, 0.6], [0.0, -0.8, 0.6],
                            [0.0, 0.6, -0.8], [0.6, 0.0, 0.8]])
    signed = sym3eig_sign(normals)
    assert torch.equal(signed, torch.tensor([[0.8, 0.6, 0.0], [0.8, -0.6, 0.0], [0.0, -0.8, -0.6], [0.0, -0.8, 0.6],
                                             [0.0, -0.6, 0.8], [0.6, 0.0, 0.8]]))
    assert torch.equal(sym3eig_sign(-normals), signed)
