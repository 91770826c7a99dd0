"""Weighted PCA frames and normals: both solvers, gradients, degenerate patches."""

import pytest
import torch

from ablate.geometry import pca
from ablate.geometry.pca import map_chunks, pca_frame, pca_normals, weighted_covariance

DT = torch.float64


def _anisotropic(batch=64, n=30, seed=0):
    g = torch.Generator().manual_seed(seed)
    rot = torch.linalg.qr(torch.randn(batch, 3, 3, generator=g, dtype=DT)).Q
    local = torch.randn(batch, n, 3, generator=g, dtype=DT) * torch.tensor([3.0, 1.5, 0.2], dtype=DT)
    return local @ rot.transpose(-1, -2) + torch.randn(batch, 1, 3, generator=g, dtype=DT), rot


def _assert_rotation(frame):
    eye = torch.eye(3, dtype=DT).expand_as(frame)
    torch.testing.assert_close(frame.transpose(-1, -2) @ frame, eye, atol=1e-10, rtol=0)
    torch.testing.assert_close(torch.linalg.det(frame), torch.ones(frame.shape[0], dtype=DT))


def test_covariance_matches_numpy_style_definition():
    points, _ = _anisotropic(batch=4)
    w = torch.rand(4, 30, dtype=DT)
    mean = (w[..., None] * points).sum(1, keepdim=True) / w.sum(1)[:, None, None]
    d = points - mean
    expected = torch.einsum("bn,bni,bnj->bij", w, d, d) / w.sum(1)[:, None, None]
    torch.testing.assert_close(weighted_covariance(points, w), expected)
    torch.testing.assert_close(weighted_covariance(points), weighted_covariance(points, torch.ones(4, 30)))


@pytest.mark.parametrize("grad", [False, True])
def test_frame_axes_sorted_right_handed(grad):
    points, rot = _anisotropic()
    points.requires_grad_(grad)
    frame = pca_frame(points)
    _assert_rotation(frame.detach())
    cov = weighted_covariance(points).detach()
    var = torch.einsum("bia,bij,bja->ba", frame.detach(), cov, frame.detach())
    assert (var[:, 0] >= var[:, 1]).all() and (var[:, 1] >= var[:, 2]).all()
    # The exact eigenvalues agree with LAPACK's.
    torch.testing.assert_close(var, torch.linalg.eigvalsh(cov).flip(-1))


def test_closed_form_matches_eigh():
    points, _ = _anisotropic(batch=500, seed=1)
    cov = weighted_covariance(points)
    closed, ref = pca._closed_form_frame(cov), pca._eigh_frame(cov)
    cos = (closed * ref).sum(-2).abs()  # per axis, sign-free
    assert (1 - cos).max() < 1e-12


@pytest.mark.parametrize("gap", [0.5, 1e-2, 1e-3, 1e-5])
def test_closed_form_accurate_near_repeated_eigenvalues(gap):
    # Known axes, eigenvalues (1, gap, 0) and (1, 1 - gap, 0): a nearly collinear and a nearly
    # isotropic (disc) spread, on both sides of the refinement threshold.
    g = torch.Generator().manual_seed(5)
    axes = torch.linalg.qr(torch.randn(2000, 3, 3, generator=g, dtype=DT)).Q
    axes = axes * torch.linalg.det(axes)[:, None, None]  # right-handed, like the frames
    for eigenvalues in ([1.0, gap, 0.0], [1.0, 1 - gap, 0.0]):
        cov = axes @ torch.diag(torch.tensor(eigenvalues, dtype=DT)) @ axes.transpose(1, 2)
        frame = pca._closed_form_frame(cov)
        for axis in (0, 2):
            u, v = frame[..., axis], axes[..., axis]
            angle = torch.atan2(torch.linalg.cross(u, v).norm(dim=-1), (u * v).sum(-1).abs())
            assert angle.max() < 1e-9
        torch.testing.assert_close(pca._closed_form_normal(cov), frame[..., 2], atol=0, rtol=0)


def test_normal_of_noisy_plane_and_weights():
    points, rot = _anisotropic(batch=8)
    normals = pca_normals(points)
    assert ((normals * rot[..., 2]).sum(-1).abs() > 0.99).all()
    # A far outlier with zero weight does not move the normal.
    outlier = torch.cat([points, points[:, :1] + 50 * rot[..., 2:].transpose(-1, -2)], 1)
    w = torch.ones(8, 31, dtype=DT)
    w[:, -1] = 0
    torch.testing.assert_close((pca_normals(outlier, w) * normals).sum(-1).abs(), torch.ones(8, dtype=DT))
    assert pca_normals(points.float()).dtype == torch.float32


def test_map_chunks_matches_one_batch():
    points, _ = _anisotropic(batch=7)
    w = torch.rand(7, 30, dtype=DT)
    whole = pca._frame(points, w)
    torch.testing.assert_close(map_chunks(pca._frame, points, w, chunk=3), whole)
    torch.testing.assert_close(map_chunks(pca._frame, points, None, chunk=3), pca._frame(points, None))


def test_gradcheck_well_conditioned():
    points, _ = _anisotropic(batch=2, n=12, seed=2)
    points.requires_grad_()
    weights = (torch.rand(2, 12, dtype=DT) + 0.2).requires_grad_()

    def f(p, w):
        frame = pca_frame(p, w)  # sign-free outputs: projectors onto the normal and the x axis
        n, x = frame[..., 2], frame[..., 0]
        return n[:, :, None] * n[:, None], x[:, :, None] * x[:, None]

    assert torch.autograd.gradcheck(f, (points, weights), eps=1e-6, atol=1e-6, rtol=1e-4)


def _degenerate(n=20):
    g = torch.Generator().manual_seed(4)
    t = torch.linspace(-1, 1, n, dtype=DT)
    angle = torch.linspace(0, 2 * torch.pi, n + 1, dtype=DT)[:-1]
    return {
        "all_zero": torch.zeros(n, 3, dtype=DT),
        "all_equal": torch.full((n, 3), 0.7, dtype=DT),
        "collinear": t[:, None] * torch.tensor([0.3, -1.0, 0.5], dtype=DT),
        "disc": torch.stack([angle.cos(), angle.sin(), torch.zeros_like(angle)], -1),  # λ1 = λ2
        "duplicated": torch.rand(3, 3, generator=g, dtype=DT).repeat(7, 1)[:n],
        "cube": torch.tensor([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=DT),  # isotropic
    }


@pytest.mark.parametrize("case", list(_degenerate()))
def test_degenerate_finite_frames_and_gradients(case):
    points = _degenerate()[case][None]
    _assert_rotation(pca_frame(points))
    points = points.clone().requires_grad_()
    weights = torch.rand(points.shape[:2], dtype=DT).requires_grad_()
    frame = pca_frame(points, weights)
    _assert_rotation(frame.detach())
    gp, gw = torch.autograd.grad(frame.sum() + pca_normals(points, weights).sum(), (points, weights))
    assert torch.isfinite(gp).all() and torch.isfinite(gw).all()
    zero_w = torch.zeros_like(weights, requires_grad=True)
    (g,) = torch.autograd.grad(pca_normals(points, zero_w).sum(), (points,))
    assert torch.isfinite(g).all()


def test_collinear_normal_is_orthogonal_to_line():
    line = _degenerate()["collinear"][None]
    direction = torch.nn.functional.normalize(torch.tensor([0.3, -1.0, 0.5], dtype=DT), dim=0)
    frame = pca_frame(line)
    assert (frame[0, :, 0] @ direction).abs() > 1 - 1e-12
    assert (frame[0, :, 2] @ direction).abs() < 1e-12


def test_degenerate_is_the_eigenvalue_rule_on_every_patch():
    # The bound that spares most patches eigh must give eigh's answer, planes to lines to points,
    # including the patches whose second eigenvalue sits at the threshold.
    g = torch.Generator().manual_seed(9)
    batch, n = 2000, 19
    t = torch.randn(batch, n, 1, generator=g, dtype=DT)
    line = t * torch.randn(batch, 1, 3, generator=g, dtype=DT) + 1e3 * torch.randn(batch, 1, 3, generator=g, dtype=DT)
    cases = [torch.randn(batch, n, 3, generator=g, dtype=DT), line, torch.full((batch, n, 3), 5.0, dtype=DT)]
    cases += [line + noise * torch.randn(batch, n, 3, generator=g, dtype=DT) for noise in (1e-3, 1e-5, 1e-6, 1e-7)]
    counts = []
    for points in cases:
        values = torch.linalg.eigvalsh(weighted_covariance(points))
        expected = values[:, 1] <= pca.DEGENERATE_RATIO * values[:, 2]
        assert torch.equal(pca.degenerate(points), expected)
        counts.append(int(expected.sum()))
    assert counts[:3] == [0, batch, batch] and 0 < counts[-2] < batch  # 1e-6: both answers present
