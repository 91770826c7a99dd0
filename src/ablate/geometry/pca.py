"""Weighted PCA of point patches: the local frame and the normal.

Batched over patches, float64 inside for conditioning. Two eigen-solvers sit behind one API:

* when a gradient is needed (``points`` or ``weights`` require grad and grad mode is on),
  ``torch.linalg.eigh`` on the covariance plus a small *anisotropic* jitter
  ``(1e-10 * trace + 1e-20) * diag(1, 2, 3)``. eigh's backward divides by eigenvalue gaps, which
  are zero for degenerate patches (all points equal, collinear, isotropic); the jitter makes the
  gaps at least ~1e-10 of the trace (plus an absolute floor for an all-zero covariance) so the
  gradient stays finite. Trade-off: the axes of a patch whose eigenvalues are within ~1e-10·trace
  of each other are decided by the jitter rather than the data (they are arbitrary there anyway),
  and such gradients, while finite, can be as large as 1/gap.
* otherwise (the data layer's per-patch frames, the classic baselines) a closed-form 3x3 solver:
  eigenvalues by the trigonometric formula, eigenvectors as cross products of rows of
  ``cov - λI`` refined once by a Rayleigh quotient. It is faster than batched LAPACK eigh on CPU
  and agrees with it to ~1e-12 rad on non-degenerate patches; eigenvalues within 1e-6 of the
  spread count as repeated and their axes are completed arbitrarily (orthonormal, right-handed).
"""

from __future__ import annotations

import math

import torch

_EPS = 1e-12
# Jitter for the differentiable path: relative to the covariance's trace, plus an absolute floor.
_JITTER_REL = 1e-10
_JITTER_ABS = 1e-20
# Closed-form solver: eigenvalues closer than this fraction of the spread count as repeated.
_REPEATED = 1e-6
# Patches per chunk for large batches: temporaries of a few MB are recycled by the allocator,
# whereas 100k-patch temporaries fault in fresh pages on every op (5-10x slower on CPU).
CHUNK = 16384


def map_chunks(fn, points: torch.Tensor, weights: torch.Tensor | None, chunk: int = CHUNK):
    """fn(points, weights) applied to consecutive chunks of the batch, results concatenated.

    points: (B, N, 3); weights: (B, N) or None; fn returns a tensor with leading dim B.
    """
    if points.shape[0] <= chunk:
        return fn(points, weights)
    parts = points.split(chunk)
    w_parts = [None] * len(parts) if weights is None else weights.split(chunk)
    return torch.cat([fn(p, w) for p, w in zip(parts, w_parts)])


def weighted_covariance(points: torch.Tensor, weights: torch.Tensor | None = None) -> torch.Tensor:
    """Covariance of each patch about its weighted mean.

    points: (B, N, 3); weights: (B, N) non-negative or None for uniform.
    Patches whose weights sum to ~0 fall back to uniform weights (the mean is undefined otherwise).
    Returns (B, 3, 3) in float64.
    """
    p = points.double()
    if weights is None:
        d = p - p.mean(-2, keepdim=True)
        return d.transpose(-1, -2) @ d / p.shape[-2]
    w = weights.double().clamp_min(0)
    total = w.sum(-1, keepdim=True)
    w = torch.where(total > _EPS, w, torch.ones_like(w))
    w = (w / w.sum(-1, keepdim=True)).unsqueeze(-1)
    d = p - (w * p).sum(-2, keepdim=True)
    return (w * d).transpose(-1, -2) @ d


def _cross_eigenvector(comps: tuple[torch.Tensor, ...], lam: torch.Tensor) -> torch.Tensor:
    """Unit eigenvector (B, 3) of symmetric 3x3 matrices for a simple eigenvalue lam (B,).

    comps: the six (B,) components (a, b, c, d, e, f) of [[a, b, c], [b, d, e], [c, e, f]].
    The eigenvector is orthogonal to every row of the matrix minus lam·I, so the largest of the
    three pairwise row cross products is the best-conditioned estimate. One Rayleigh-quotient
    update of lam follows: trigonometric eigenvalues lose ~half their digits next to a repeated
    eigenvalue (acos is steep at ±1), and the quotient of the first estimate is accurate to its
    square. Written on (B,) components: reductions over size-3 dims are slow on CPU.
    """
    a0, b, c, d0, e, f0 = comps
    for _ in range(2):
        a, d, f = a0 - lam, d0 - lam, f0 - lam
        r01 = (b * e - c * d, c * b - a * e, a * d - b * b)
        r02 = (b * f - c * e, c * c - a * f, a * e - b * c)
        r12 = (d * f - e * e, e * c - b * f, b * e - d * c)
        n01, n02, n12 = (u * u + v * v + w * w for u, v, w in (r01, r02, r12))
        take01 = (n01 >= n02) & (n01 >= n12)
        take02 = n02 >= n12
        norm = torch.where(take01, n01, torch.where(take02, n02, n12)).sqrt().clamp_min(1e-300)
        vx, vy, vz = (torch.where(take01, p, torch.where(take02, q, r)) / norm for p, q, r in zip(r01, r02, r12))
        lam = a0 * vx * vx + d0 * vy * vy + f0 * vz * vz + 2 * (b * vx * vy + c * vx * vz + e * vy * vz)
    return torch.stack([vx, vy, vz], -1)


def _any_unit_orthogonal(v: torch.Tensor) -> torch.Tensor:
    """A unit vector orthogonal to each unit v (B, 3): cross with the least-aligned basis axis."""
    axis = torch.nn.functional.one_hot(v.abs().argmin(-1), 3).to(v.dtype)
    u = torch.linalg.cross(v, axis)
    return u / u.norm(dim=-1, keepdim=True)


def _closed_form_frame(cov: torch.Tensor) -> torch.Tensor:
    """Principal axes of symmetric 3x3 matrices (B, 3, 3) -> (B, 3, 3) columns, largest first.

    Not for autograd (acos/sqrt have infinite derivatives at degenerate inputs).
    """
    flat = cov.reshape(-1, 3, 3)
    comps = tuple(flat.reshape(-1, 9)[:, [0, 1, 2, 4, 5, 8]].T.contiguous())  # a b c d e f, (B,)
    a, b, c, d, e, f = comps
    # Trigonometric eigenvalues (Smith 1961) of the trace-free part, scaled to unit size.
    q = (a + d + f) / 3
    sa, sd, sf = a - q, d - q, f - q
    p = ((sa * sa + sd * sd + sf * sf + 2 * (b * b + c * c + e * e)) / 6).sqrt()
    det = sa * (sd * sf - e * e) - b * (b * sf - e * c) + c * (b * e - sd * c)
    r = (det / torch.where(p > 0, p, torch.ones_like(p)) ** 3 / 2).clamp(-1, 1)
    phi = torch.acos(r) / 3
    lam_max = q + 2 * p * torch.cos(phi)
    lam_min = q + 2 * p * torch.cos(phi + 2 * math.pi / 3)
    lam_mid = 3 * q - lam_max - lam_min

    # Repeated eigenvalues (gap below _REPEATED of the spread, well above the trigonometric
    # formula's ~1e-8 error) leave their axes free: a repeated smallest one (collinear patch) lets
    # z be any vector orthogonal to x, a repeated largest one (disc) x any orthogonal to z, and a
    # spread lost in rounding (isotropic or all-equal points) leaves the whole frame free.
    spread = lam_max - lam_min
    distinct = spread > 1e-12 * q.abs()
    z_ok = distinct & (lam_mid - lam_min > _REPEATED * spread)
    x_ok = distinct & (lam_max - lam_mid > _REPEATED * spread)
    z = _cross_eigenvector(comps, lam_min)
    x = _cross_eigenvector(comps, lam_max)
    first_axis = torch.tensor([1.0, 0.0, 0.0], dtype=flat.dtype, device=flat.device)
    x = torch.where(x_ok[:, None], x, torch.where(z_ok[:, None], _any_unit_orthogonal(z), first_axis))
    z = torch.where(z_ok[:, None], z, _any_unit_orthogonal(x))
    # Re-orthogonalise x against z (they come from separate solves) and complete right-handed.
    x = x - (x * z).sum(-1, keepdim=True) * z
    x = x / x.norm(dim=-1, keepdim=True)
    y = torch.linalg.cross(z, x)
    return torch.stack([x, y, z], -1).reshape(cov.shape)


def _eigh_frame(cov: torch.Tensor) -> torch.Tensor:
    """Differentiable principal axes via jittered eigh: (B, 3, 3) -> (B, 3, 3), largest first."""
    trace = cov.diagonal(dim1=-2, dim2=-1).sum(-1)
    ramp = torch.diag(torch.tensor([1.0, 2.0, 3.0], dtype=cov.dtype, device=cov.device))
    jitter = (_JITTER_REL * trace.detach() + _JITTER_ABS)[..., None, None] * ramp
    _, vectors = torch.linalg.eigh(cov + jitter)  # ascending eigenvalues
    x, y = vectors[..., 2], vectors[..., 1]
    return torch.stack([x, y, torch.linalg.cross(x, y)], dim=-1)


def pca_frame(points: torch.Tensor, weights: torch.Tensor | None = None) -> torch.Tensor:
    """Right-handed principal axes of each patch, largest variance first.

    points: (B, N, 3); weights: (B, N) or None.
    Returns rotation (B, 3, 3) float64 whose columns are the axes, so that
    ``points @ rotation`` expresses points in the PCA frame with z the
    smallest-variance (normal) direction. Axis signs are arbitrary.
    """
    return map_chunks(_frame, points, weights)


def _frame(points: torch.Tensor, weights: torch.Tensor | None) -> torch.Tensor:
    """pca_frame of one chunk, choosing the solver (see the module docstring)."""
    cov = weighted_covariance(points, weights)
    if torch.is_grad_enabled() and cov.requires_grad:
        return _eigh_frame(cov)
    return _closed_form_frame(cov)


def pca_normals(points: torch.Tensor, weights: torch.Tensor | None = None) -> torch.Tensor:
    """Unoriented normal of each patch: the smallest-variance axis.

    points: (B, N, 3); weights: (B, N) or None.
    Returns (B, 3) unit vectors in the dtype of ``points``.
    """
    return pca_frame(points, weights)[..., 2].to(points.dtype)
