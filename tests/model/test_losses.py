import pytest
import torch

from ablate.model.estimator import EstimatorOutput
from ablate.model.losses import DeepFitLoss, orthogonality_error


def output(normal, point_normals, weights, transforms=None):
    b, k, _ = point_normals.shape
    return EstimatorOutput(
        normal=normal,
        point_normals=point_normals,
        weights=weights,
        selected_weights=weights,
        selected_index=None,
        fitted_points=torch.zeros(b, k, 3),
        transforms=transforms or {},
        patch_points=torch.zeros(b, k, 3),
        updated_points=torch.zeros(b, k, 3),
    )


def unit(x):
    return x / x.norm(dim=-1, keepdim=True)


def test_terms_match_the_formulas():
    torch.manual_seed(0)
    normal, point_normals, gt = unit(torch.randn(4, 3)), unit(torch.randn(4, 6, 3)), unit(torch.randn(4, 3))
    w = torch.rand(4, 6) + 0.01
    a = torch.randn(4, 5, 5)
    loss = DeepFitLoss(alpha1=2.0, alpha2=3.0)
    got = loss(output(normal, point_normals, w, {"feature": a}), gt)
    center = torch.linalg.cross(gt, normal).norm(dim=-1).mean()
    sin_j = torch.linalg.cross(gt.unsqueeze(1).expand_as(point_normals), point_normals).norm(dim=-1)
    neighbors = 0.25 * (w * sin_j).mean() - 0.05 * w.log().mean()
    reg = 0.01 * (a @ a.transpose(1, 2) - torch.eye(5)).square().mean()
    torch.testing.assert_close(got["center"], center)
    torch.testing.assert_close(got["neighbors"], neighbors)
    torch.testing.assert_close(got["reg"], reg)
    torch.testing.assert_close(got["total"], center + 2 * neighbors + 3 * reg)
    assert all(v.shape == () for v in got.values())


def test_point_transform_uses_its_own_constant():
    a = torch.randn(2, 3, 3)
    out = output(torch.tensor([[0.0, 0, 1]] * 2), torch.tensor([[[0.0, 0, 1]]] * 2), torch.ones(2, 1), {"point": a})
    torch.testing.assert_close(DeepFitLoss()(out, out.normal)["reg"], 0.1 * orthogonality_error(a))


def test_unoriented_and_zero_when_exact():
    n = unit(torch.randn(3, 3))
    out = output(n, n.unsqueeze(1).expand(3, 4, 3), torch.ones(3, 4))
    for gt in (n, -n):
        got = DeepFitLoss()(out, gt)
        assert got["center"].item() == pytest.approx(0, abs=1e-6)
        assert got["neighbors"].item() == pytest.approx(0, abs=1e-6)  # w = 1: log w = 0


def test_orthogonality_error_vanishes_on_rotations_only():
    q, _ = torch.linalg.qr(torch.randn(2, 4, 4))
    assert orthogonality_error(q).item() == pytest.approx(0, abs=1e-6)
    assert orthogonality_error(2 * q).item() > 1
