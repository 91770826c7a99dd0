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
  ``cov - λI``, refined once by a Rayleigh quotient where λ is close to another eigenvalue. It
  is several times faster than batched LAPACK eigh on CPU and within ~1e-10 rad of the exact
  axes on non-degenerate patches; eigenvalues within 1e-6 of the spread count as repeated and
  their axes are completed arbitrarily (orthonormal, right-handed).
"""

from __future__ import annotations

import math

import torch

_EPS = 1e-12
# Jitter for the differentiable path: relative to the covariance's trace, plus an absolute floor.
_JITTER_REL = 1e-10
_JITTER_ABS = 1e-20
# Closed-form solver: eigenvalues closer than this fraction of the spread count as repeated;
# below _REFINE_GAP an eigenvalue is refined before its eigenvector is taken (see _eigenvector),
# above it the unrefined eigenvector is within ~3e-11 rad.
_REPEATED = 1e-6
_REFINE_GAP = 0.02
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


def _components(cov: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """The six distinct entries (a, b, c, d, e, f) of [[a, b, c], [b, d, e], [c, e, f]] as
    contiguous (B,) tensors, from (B, 3, 3): the solvers below work on components, because
    reductions over size-3 dims and ops on (B, 3) are several times slower on CPU."""
    rows = cov.reshape(-1, 9).T.contiguous()
    return rows[0], rows[1], rows[2], rows[4], rows[5], rows[8]


def _eigenvalues(comps: tuple[torch.Tensor, ...]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Trigonometric eigenvalues (Smith 1961) (smallest, middle, largest), each (B,)."""
    a, b, c, d, e, f = comps
    q = (a + d + f) / 3
    sa, sd, sf = a - q, d - q, f - q  # the trace-free part
    p = ((sa * sa + sd * sd + sf * sf + 2 * (b * b + c * c + e * e)) / 6).sqrt()
    det = sa * (sd * sf - e * e) - b * (b * sf - e * c) + c * (b * e - sd * c)
    r = (det / torch.where(p > 0, p, torch.ones_like(p)) ** 3 / 2).clamp(-1, 1)
    phi = torch.acos(r) / 3
    lam_max = q + 2 * p * torch.cos(phi)
    lam_min = q + 2 * p * torch.cos(phi + 2 * math.pi / 3)
    return lam_min, 3 * q - lam_max - lam_min, lam_max


def _cross_product_eigenvector(comps: tuple[torch.Tensor, ...], lam: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """Unit eigenvector (vx, vy, vz), each (B,), for a simple eigenvalue lam (B,).

    The eigenvector is orthogonal to every row of the matrix minus lam·I, so the largest of the
    three pairwise row cross products is the best-conditioned estimate. It is picked by 0/1
    factors, not torch.where (slow on CPU).
    """
    a0, b, c, d0, e, f0 = comps
    a, d, f = a0 - lam, d0 - lam, f0 - lam
    r01 = (b * e - c * d, c * b - a * e, a * d - b * b)
    r02 = (b * f - c * e, c * c - a * f, a * e - b * c)
    r12 = (d * f - e * e, e * c - b * f, b * e - d * c)
    n01, n02, n12 = (u * u + v * v + w * w for u, v, w in (r01, r02, r12))
    take01 = (n01 >= n02) & (n01 >= n12)
    s01, s02 = take01.to(lam.dtype), (~take01 & (n02 >= n12)).to(lam.dtype)
    s12 = 1 - s01 - s02
    inv_norm = (n01 * s01 + n02 * s02 + n12 * s12).clamp_min(1e-300).rsqrt()
    return tuple((p * s01 + q * s02 + r * s12) * inv_norm for p, q, r in zip(r01, r02, r12))


def _eigenvector(comps: tuple[torch.Tensor, ...], lam: torch.Tensor, refine: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """Unit eigenvector (vx, vy, vz), each (B,), for a trigonometric eigenvalue lam (B,).

    lam's error grows as its gap to the next eigenvalue closes (acos is steep at ±1), and the
    eigenvector's error is that over the gap: measured, about 1e-14 / (gap / spread)^2 rad. The
    rows in ``refine`` (B,) bool, those with small gaps, get one Rayleigh-quotient update of lam,
    accurate to the square of the first estimate's error, and a second estimate.
    """
    v = _cross_product_eigenvector(comps, lam)
    rows = refine.nonzero().squeeze(1)
    if len(rows):
        a, b, c, d, e, f = sub = tuple(x[rows] for x in comps)
        x, y, z = (u[rows] for u in v)
        quotient = a * x * x + d * y * y + f * z * z + 2 * (b * x * y + c * x * z + e * y * z)
        for u, refined in zip(v, _cross_product_eigenvector(sub, quotient)):
            u[rows] = refined
    return v


def _any_unit_orthogonal(v: torch.Tensor) -> torch.Tensor:
    """A unit vector orthogonal to each unit v (B, 3): cross with the least-aligned basis axis."""
    axis = torch.nn.functional.one_hot(v.abs().argmin(-1), 3).to(v.dtype)
    u = torch.linalg.cross(v, axis)
    return u / u.norm(dim=-1, keepdim=True)


def _relative_gaps(lams: tuple[torch.Tensor, ...]) -> tuple[torch.Tensor, torch.Tensor]:
    """Gaps (B,) of the smallest and of the largest eigenvalue to the middle one, as fractions of
    the spread; 0 where the spread is lost in rounding (isotropic or all-equal points)."""
    lam_min, lam_mid, lam_max = lams
    spread = lam_max - lam_min
    distinct = spread > 1e-12 * (lam_min + lam_mid + lam_max).abs() / 3
    inverse = distinct.to(spread.dtype) / spread.clamp_min(1e-300)
    return (lam_mid - lam_min) * inverse, (lam_max - lam_mid) * inverse


def _closed_form_frame(cov: torch.Tensor) -> torch.Tensor:
    """Principal axes of symmetric 3x3 matrices (B, 3, 3) -> (B, 3, 3) columns, largest first.

    Repeated eigenvalues (relative gap below _REPEATED, well above the trigonometric formula's
    error) leave their axes free: a repeated smallest one (collinear patch) lets z be any vector
    orthogonal to x, a repeated largest one (disc) x any orthogonal to z, and a lost spread the
    whole frame. Not for autograd (acos/sqrt have infinite derivatives at degenerate inputs).
    """
    comps = _components(cov)
    lams = _eigenvalues(comps)
    z_gap, x_gap = _relative_gaps(lams)
    z = torch.stack(_eigenvector(comps, lams[0], z_gap < _REFINE_GAP), -1)
    x = torch.stack(_eigenvector(comps, lams[2], x_gap < _REFINE_GAP), -1)
    z_ok, x_ok = z_gap > _REPEATED, x_gap > _REPEATED
    if not (z_ok.all() and x_ok.all()):  # free axes are rare: complete them only when present
        first_axis = torch.tensor([1.0, 0.0, 0.0], dtype=x.dtype, device=x.device)
        x = torch.where(x_ok[:, None], x, torch.where(z_ok[:, None], _any_unit_orthogonal(z), first_axis))
        z = torch.where(z_ok[:, None], z, _any_unit_orthogonal(x))
    # Re-orthogonalise x against z (they come from separate solves) and complete right-handed.
    x = x - (x * z).sum(-1, keepdim=True) * z
    x = x / x.norm(dim=-1, keepdim=True)
    y = torch.linalg.cross(z, x)
    return torch.stack([x, y, z], -1).reshape(cov.shape)


def _closed_form_normal(cov: torch.Tensor) -> torch.Tensor:
    """The smallest-variance axis (B, 3) of symmetric 3x3 matrices (B, 3, 3): the z column of
    _closed_form_frame, computed without the other axes unless z is free."""
    comps = _components(cov)
    lams = _eigenvalues(comps)
    z_gap, _ = _relative_gaps(lams)
    if not (z_gap > _REPEATED).all():  # a free normal is decided by the frame's rule
        return _closed_form_frame(cov)[..., 2]
    return torch.stack(_eigenvector(comps, lams[0], z_gap < _REFINE_GAP), -1)


def _eigh_frame(cov: torch.Tensor) -> torch.Tensor:
    """Differentiable principal axes via jittered eigh: (B, 3, 3) -> (B, 3, 3), largest first."""
    trace = cov.diagonal(dim1=-2, dim2=-1).sum(-1)
    ramp = torch.diag(torch.tensor([1.0, 2.0, 3.0], dtype=cov.dtype, device=cov.device))
    jitter = (_JITTER_REL * trace.detach() + _JITTER_ABS)[..., None, None] * ramp
    _, vectors = torch.linalg.eigh(cov + jitter)  # ascending eigenvalues
    x, y = vectors[..., 2], vectors[..., 1]
    return torch.stack([x, y, torch.linalg.cross(x, y)], dim=-1)


# A patch whose second-largest variance is below this share of its largest spans no plane.
DEGENERATE_RATIO = 1e-12
_CLEARED = 1e3 * DEGENERATE_RATIO


def degenerate(points: torch.Tensor) -> torch.Tensor:
    """Which patches span no plane: all points coincident, or all on one line (no normal exists).

    points: (B, N, 3). Returns (B,) bool: the covariance's second eigenvalue is at most
    ``DEGENERATE_RATIO`` times its largest (both 0 for coincident points).

    Batched LAPACK eigh costs more than everything else here, so it runs only on the patches a
    bound cannot clear: for eigenvalues l1 <= l2 <= l3, the sum of the 2x2 principal minors
    M2 = l1 l2 + l1 l3 + l2 l3 is at most 3 l2 l3 and the trace at least l3, so
    l2 / l3 >= M2 / (3 trace^2). Where that bound exceeds _CLEARED (1e3 times the ratio, far
    above M2's rounding, ~1e-16 trace^2) the patch spans a plane; the answer is the same as
    eigh's on every patch.
    """
    cov = weighted_covariance(points)  # float64
    a, b, c, d, e, f = _components(cov)
    trace = a + d + f
    minors = (a * d - b * b) + (a * f - c * c) + (d * f - e * e)
    unsure = (minors <= _CLEARED * 3 * trace * trace).nonzero().squeeze(1)
    out = torch.zeros(len(cov), dtype=torch.bool, device=cov.device)
    if len(unsure):
        values = torch.linalg.eigvalsh(cov[unsure])  # ascending
        out[unsure] = values[:, 1] <= DEGENERATE_RATIO * values[:, 2]
    return out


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
    Returns (B, 3) unit vectors in the dtype of ``points``; the same as ``pca_frame(...)[..., 2]``.
    """
    return map_chunks(_normal, points, weights).to(points.dtype)


def _normal(points: torch.Tensor, weights: torch.Tensor | None) -> torch.Tensor:
    """pca_normals of one chunk, choosing the solver as _frame does."""
    cov = weighted_covariance(points, weights)
    if torch.is_grad_enabled() and cov.requires_grad:
        return _eigh_frame(cov)[..., 2]
    return _closed_form_normal(cov)


# The sign of each axis's largest component under torch_sym3eig's closed-form solver, which
# Lenssen et al.'s release uses (measured: /work/shared/docs/releases.md): + for x and z, − for y.
_SYM3EIG_SIGNS = (1.0, -1.0, 1.0)


def sym3eig_sign(normals: torch.Tensor) -> torch.Tensor:
    """Unit normals (..., 3) with the sign torch_sym3eig gives them: the largest-magnitude
    component positive when it is x or z, negative when it is y (its first on ties). Lenssen
    et al.'s network reads signed normals, so its weights expect this sign."""
    largest = normals.detach().abs().argmax(-1, keepdim=True)
    wanted = torch.tensor(_SYM3EIG_SIGNS, dtype=normals.dtype, device=normals.device)[largest]
    flip = torch.where(normals.detach().gather(-1, largest) * wanted < 0, -1.0, 1.0)
    return normals * flip.to(normals.dtype)
