"""Exactness, differentiability and degenerate-input behaviour of the weighted n-jet fit."""

import pytest
import torch

from ablate.geometry.jet import fit_weights, JetFit, fit_jet, num_coefficients

DT = torch.float64


def _exponents(order):
    return [(s - t, t) for s in range(order + 1) for t in range(s + 1)]


def _height_field(order, batch=3, n=60, seed=0, scale=0.05):
    """Random polynomial height fields of exactly `order`, sampled on random (x, y).

    Returns points (B, N, 3), coefficients (B, N_n), analytic point normals (B, N, 3).
    """
    g = torch.Generator().manual_seed(seed)
    exps = _exponents(order)
    coef = torch.randn(batch, len(exps), generator=g, dtype=DT) * 0.5
    # By default patches of a realistic, non-unit scale so the preconditioning is exercised.
    xy = (torch.rand(batch, n, 2, generator=g, dtype=DT) * 2 - 1) * scale
    x, y = xy.unbind(-1)
    coef = coef / torch.tensor([scale ** (a + b - 1) if a + b > 1 else 1 for a, b in exps], dtype=DT)
    z = sum(coef[:, i : i + 1] * x**a * y**b for i, (a, b) in enumerate(exps))
    fx = sum(coef[:, i : i + 1] * a * x ** (a - 1) * y**b for i, (a, b) in enumerate(exps) if a)
    fy = sum(coef[:, i : i + 1] * b * x**a * y ** (b - 1) for i, (a, b) in enumerate(exps) if b)
    normals = torch.stack([-fx, -fy, torch.ones_like(fx)], -1)
    return torch.stack([x, y, z], -1), coef, normals / normals.norm(dim=-1, keepdim=True)


def _angle(a, b):
    """Unsigned angle (radians) between unit vectors, accurate near 0: atan2(|a×b|, a·b)."""
    return torch.atan2(torch.linalg.cross(a, b).norm(dim=-1), (a * b).sum(-1))


def test_num_coefficients():
    assert [num_coefficients(n) for n in (1, 2, 3, 4)] == [3, 6, 10, 15]
    for bad in (0, 5):
        with pytest.raises(ValueError, match=f"jet order must be 1, 2, 3 or 4, got {bad!r}"):
            num_coefficients(bad)


@pytest.mark.parametrize("order", [1, 2, 3, 4])
@pytest.mark.parametrize("weighted", [False, True])
def test_exact_recovery(order, weighted):
    points, coef, normals = _height_field(order)
    weights = torch.rand(points.shape[:2], dtype=DT, generator=torch.Generator().manual_seed(1))
    weights = weights + 0.05 if weighted else None
    fit = fit_jet(points, weights, order)
    assert isinstance(fit, JetFit)
    assert fit.coefficients.shape == (3, num_coefficients(order))
    torch.testing.assert_close(fit.coefficients, coef, rtol=1e-6, atol=1e-8)
    centre = torch.stack([-coef[:, 1], -coef[:, 2], torch.ones_like(coef[:, 0])], -1)
    centre = centre / centre.norm(dim=-1, keepdim=True)
    assert _angle(fit.normal, centre).max() < 1e-6
    assert _angle(fit.point_normals, normals).max() < 1e-6
    assert (fit.normal[:, 2] > 0).all()


def test_dtype_and_batch_independence():
    points, _, _ = _height_field(3, batch=4)
    fit32 = fit_jet(points.float(), None, 3)
    assert fit32.normal.dtype == torch.float32 and fit32.point_normals.dtype == torch.float32
    single = fit_jet(points[2:3], None, 3)
    torch.testing.assert_close(fit_jet(points, None, 3).normal[2:3], single.normal)


def test_weights_matter_and_zero_weight_drops_outlier():
    points, coef, _ = _height_field(2, batch=1, n=40)
    points[0, 0, 2] += 1.0  # outlier
    weights = torch.ones(1, 40, dtype=DT)
    weights[0, 0] = 0.0
    torch.testing.assert_close(fit_jet(points, weights, 2).coefficients, coef, rtol=1e-6, atol=1e-8)
    assert (fit_jet(points, None, 2).coefficients - coef).abs().max() > 1e-2


@pytest.mark.parametrize("fallback_count, kept", [(18, {17: False, 18: True, 19: True}),
                                                   (19, {17: False, 18: False, 19: True})])
def test_fallback_rule_at_17_18_19_valid_weights(fallback_count, kept):
    """ablate's default keeps the weights at 18 valid ones; DeepFit's release (``valid_count > 18``,
    fallback_count 19) only from 19. Weights at 1e-3 or below are not valid."""
    points, _, _ = _height_field(2, batch=1, n=40)
    points[..., 2] += 0.01 * torch.randn(1, 40, dtype=DT)  # noisy: the weights change the fit
    uniform = fit_jet(points, None, 2)
    for valid, weighted in kept.items():
        w = torch.full((1, 40), 1e-3, dtype=DT)  # at the threshold: not valid
        w[0, :valid] = torch.linspace(0.2, 1.0, valid, dtype=DT)
        fit = fit_jet(points, w, 2, fallback_count=fallback_count)
        if weighted:
            assert not torch.allclose(fit.normal, uniform.normal), valid
            torch.testing.assert_close(fit.coefficients, fit_jet(points, w, 2, fallback_count=0).coefficients)
        else:
            torch.testing.assert_close(fit.coefficients, uniform.coefficients, msg=f"{valid} valid weights")
        assert torch.equal(fit_weights(w, w, 6, fallback_count).eq(1).all(), torch.tensor(not weighted))


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_gradcheck(order):
    n = 20  # >= 18 weights above the threshold: the weights are used, not the uniform fallback
    # Unit scale: at scale h the order-4 coefficients are O(1/h^3), beyond gradcheck's atol.
    points, _, _ = _height_field(order, batch=2, n=n, seed=order, scale=1.0)
    points = (points + 0.002 * torch.randn_like(points)).requires_grad_()
    weights = (torch.rand(2, n, dtype=DT) + 0.1).requires_grad_()

    def f(p, w):
        fit = fit_jet(p, w, order)
        return fit.normal, fit.point_normals, fit.coefficients

    # fast_mode checks random projections of the Jacobian (seconds instead of tens of seconds).
    assert torch.autograd.gradcheck(f, (points, weights), eps=1e-7, atol=1e-5, rtol=1e-4, fast_mode=True)


def _degenerate_patches(n):
    g = torch.Generator().manual_seed(3)
    line = torch.linspace(-1, 1, n, dtype=DT)[:, None] * torch.tensor([1.0, 0.5, 0.2], dtype=DT)
    dup = torch.rand(4, 3, generator=g, dtype=DT).repeat(n // 4 + 1, 1)[:n]
    return {
        "collinear": line,
        "duplicated": dup,
        "all_equal": torch.full((n, 3), 0.3, dtype=DT),
        "all_zero": torch.zeros(n, 3, dtype=DT),
        "zero_xy": torch.cat([torch.zeros(n, 2, dtype=DT), torch.rand(n, 1, generator=g, dtype=DT)], 1),
    }


@pytest.mark.parametrize("order", [1, 2, 3, 4])
@pytest.mark.parametrize("case", ["collinear", "duplicated", "all_equal", "all_zero", "zero_xy", "few", "zero_w"])
def test_degenerate_finite(order, case):
    n = 30
    if case == "few":  # fewer points than coefficients
        points = torch.rand(1, num_coefficients(order) - 1, 3, dtype=DT)
    elif case == "zero_w":
        points = _height_field(order, batch=1, n=n)[0]
    else:
        points = _degenerate_patches(n)[case][None]
    points = points.clone().requires_grad_()
    weights = torch.zeros(points.shape[:2], dtype=DT) if case == "zero_w" else torch.rand(points.shape[:2], dtype=DT)
    weights.requires_grad_()
    fit = fit_jet(points, weights, order)
    for t in (fit.normal, fit.point_normals, fit.coefficients):
        assert torch.isfinite(t).all()
    torch.testing.assert_close(fit.normal.norm(dim=-1), torch.ones(1, dtype=DT))
    loss = fit.normal.sum() + fit.point_normals.sum() + fit.coefficients.tanh().sum()
    gp, gw = torch.autograd.grad(loss, (points, weights))
    assert torch.isfinite(gp).all() and torch.isfinite(gw).all()
