"""Weighted n-jet fitting of height functions (Cazals & Pouget; DeepFit's differentiable form).

A patch already expressed in its local frame (query at the origin, z roughly along the normal)
is fitted by the truncated Taylor expansion

    z = f(x, y) = sum_{s=0..n} sum_{t=0..s} beta_{s-t,t} x^{s-t} y^t,

by weighted least squares, beta = argmin ||W^{1/2} (M beta - z)||^2, with M the (N, N_n)
Vandermonde matrix whose columns are ordered 1, x, y, x^2, xy, y^2, x^3, ...

Numerics (all in float64, results cast back to the input dtype):

* Preconditioning: for order > 1, x and y are divided by h = (mean|x| + mean|y|) / 2 over the
  patch, unweighted, exactly as CGAL's Monge_via_jet_fitting and DeepFit do; the coefficients are
  unscaled afterwards (beta_{a,b} / h^(a+b)). h is floored at 1e-12 so an all-zero patch stays
  finite (its scaled coordinates are zero whatever h is).
* Weight fallback: a patch is fitted with uniform weights when fewer than
  ``min(fallback_count, N)`` of its weights, or fewer than N_n, exceed ``fallback_weight`` -- too
  few points to pin down the jet; all-zero weights are the extreme case. DeepFit's release keeps
  the weights only when *more than* 18 exceed 1e-3 (fallback_count 19); the default keeps them
  at 18.
* Solve: normal equations (M^T W M + lambda I) beta = M^T W z with a Tikhonov ridge
  lambda = 1e-12 * trace(M^T W M) / N_n + 1e-300, solved by batched LU. In the scaled coordinates
  M^T W M is well conditioned for a sensible patch, so the ridge changes beta by ~1e-12
  relatively, while rank-deficient systems (collinear or duplicated points, N < N_n) become
  solvable with finite gradients (the ridge picks the minimum-norm-like solution).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch


FALLBACK_WEIGHT = 1e-3  # defaults of fit_jet's fallback_weight and fallback_count
FALLBACK_COUNT = 18
_RIDGE_REL = 1e-12
_RIDGE_ABS = 1e-300
_H_FLOOR = 1e-12


ORDERS = (1, 2, 3, 4)  # the jet orders the fit implements


def check_order(order: int) -> int:
    """``order`` if it is a jet order the fit implements, else ValueError."""
    if order not in ORDERS:
        raise ValueError(f"jet order must be 1, 2, 3 or 4, got {order!r}")
    return order


def num_coefficients(order: int) -> int:
    """Number of coefficients N_n = (n+1)(n+2)/2 of an n-jet, n in 1..4."""
    order = check_order(order)
    return (order + 1) * (order + 2) // 2


def _exponents(order: int) -> list[tuple[int, int]]:
    """(a, b) exponents of x^a y^b in the coefficient order 1, x, y, x^2, xy, y^2, ..."""
    return [(s - t, t) for s in range(order + 1) for t in range(s + 1)]


def _powers(v: torch.Tensor, order: int) -> list[torch.Tensor]:
    """[v^0, v^1, ..., v^order] for v: (B, N), by repeated products (no pow, grads finite at 0)."""
    out = [torch.ones_like(v)]
    for _ in range(order):
        out.append(out[-1] * v)
    return out


@dataclass
class JetFit:
    """Result of :func:`fit_jet`.

    coefficients: (B, N_n) in the input (unscaled) coordinates, ordered 1, x, y, x², xy, y², ...
    normal: (B, 3) unit normal at the patch centre (x = y = 0), (-beta_x, -beta_y, 1)/||.||.
    point_normals: (B, N, 3) unit normals of the jet at each input point's (x_j, y_j), or None
        when fit_jet was asked not to compute them.
    """

    coefficients: torch.Tensor
    normal: torch.Tensor
    point_normals: torch.Tensor | None


def fit_weights(weights: torch.Tensor, like: torch.Tensor, n_coef: int,
                fallback_count: int = FALLBACK_COUNT, fallback_weight: float = FALLBACK_WEIGHT) -> torch.Tensor:
    """Non-negative float64 weights (B, N), uniform where the fallback rule (module docstring)
    applies. like: (B, N) float64, the shape and dtype of uniform weights."""
    ones = torch.ones_like(like)
    w = weights.double().clamp_min(0)
    valid = (w > fallback_weight).sum(-1, keepdim=True)
    needed = max(min(fallback_count, w.shape[-1]), n_coef)
    return torch.where(valid >= needed, w, ones)


def fit_jet(points: torch.Tensor, weights: torch.Tensor | None, order: int,
            fallback_count: int = FALLBACK_COUNT, fallback_weight: float = FALLBACK_WEIGHT,
            point_normals: bool = True) -> JetFit:
    """Weighted least-squares n-jet of each patch, differentiable w.r.t. points and weights.

    points: (B, N, 3) in the patch's local frame, query at the origin (z = f(x, y)).
    weights: (B, N) non-negative, or None for uniform.
    order: jet order n in 1..4.
    fallback_count, fallback_weight: the uniform-weight fallback (module docstring).
    point_normals: False leaves JetFit.point_normals None (a quarter of the fit's time, which
        only a loss on neighbour normals uses); every other field is the same in every bit.
    Returns a :class:`JetFit`; see the module docstring for preconditioning, fallback and ridge.
    """
    n_coef = num_coefficients(order)
    exps = _exponents(order)
    p = points.double()
    x, y, z = p.unbind(-1)  # (B, N) each
    if order > 1:
        h = ((x.abs().mean(-1) + y.abs().mean(-1)) / 2).clamp_min(_H_FLOOR)  # (B,)
    else:
        h = torch.ones_like(x[:, 0])
    xs, ys = x / h[:, None], y / h[:, None]
    xp, yp = _powers(xs, order), _powers(ys, order)
    m = torch.stack([xp[a] * yp[b] for a, b in exps], -1)  # (B, N, N_n)

    # Uniform weights multiply by 1, which changes no bit: skipped.
    mw = m if weights is None else m * fit_weights(weights, x, n_coef, fallback_count, fallback_weight).unsqueeze(-1)
    lhs = mw.transpose(-1, -2) @ m  # (B, N_n, N_n)
    rhs = mw.transpose(-1, -2) @ z.unsqueeze(-1)  # (B, N_n, 1)
    trace = lhs.diagonal(dim1=-2, dim2=-1).sum(-1)
    ridge = (_RIDGE_REL * trace / n_coef + _RIDGE_ABS)[:, None, None]
    eye = torch.eye(n_coef, dtype=lhs.dtype, device=lhs.device)
    beta_s = torch.linalg.solve(lhs + ridge * eye, rhs).squeeze(-1)  # scaled coords, (B, N_n)

    degree = torch.tensor([a + b for a, b in exps], dtype=p.dtype, device=p.device)
    coefficients = beta_s / h[:, None] ** degree
    normal = _height_normal(coefficients[:, 1:3])
    dtype = points.dtype
    if not point_normals:
        return JetFit(coefficients.to(dtype), normal.to(dtype), None)
    # Gradient of the jet at each point, in scaled coords: d/dx' of x'^a y'^b = a x'^(a-1) y'^b.
    fx = sum(beta_s[:, i : i + 1] * a * xp[a - 1] * yp[b] for i, (a, b) in enumerate(exps) if a)
    fy = sum(beta_s[:, i : i + 1] * b * xp[a] * yp[b - 1] for i, (a, b) in enumerate(exps) if b)
    # Back to input coords: f(x, y) = g(x/h, y/h) so grad f = grad g / h.
    grad = torch.stack([fx, fy], -1) / h[:, None, None]  # (B, N, 2)
    return JetFit(coefficients.to(dtype), normal.to(dtype), _height_normal(grad).to(dtype))


def _height_normal(grad: torch.Tensor) -> torch.Tensor:
    """Unit normal (-f_x, -f_y, 1)/||.|| of a height field from its gradient (..., 2) -> (..., 3).

    The norm is >= 1, so this is finite for any finite gradient.
    """
    n = torch.cat([-grad, torch.ones_like(grad[..., :1])], -1)
    return n / n.norm(dim=-1, keepdim=True)
