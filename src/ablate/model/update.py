"""Point-wise position update (paper Sec. IV-D), or none.

An update's forward is (points (B, N, 3), point_features (B, N, C), rows=None) -> the moved
points: every point (B, N, 3), or with ``rows`` (B, K) only those points (B, K, 3), in the
order of ``rows``. The estimator passes ``rows`` at inference, where only the fitted points
are used; a module without a ``rows`` parameter is always asked for every point.
"""

from __future__ import annotations

import torch
from torch import nn

from ablate.model.precision import full_precision


def take_rows(values: torch.Tensor, rows: torch.Tensor | None) -> torch.Tensor:
    """values (B, N, ...) at rows (B, K) -> (B, K, ...); all of values where rows is None."""
    if rows is None:
        return values
    return values.gather(1, rows.view(*rows.shape, *(1,) * (values.dim() - 2)).expand(-1, -1, *values.shape[2:]))


class NoUpdate(nn.Module):
    """Leave the points where they are. Accepts and ignores ``feature_dim``."""

    def __init__(self, feature_dim: int | None = None):
        super().__init__()

    def forward(self, points: torch.Tensor, point_features: torch.Tensor,
                rows: torch.Tensor | None = None) -> torch.Tensor:
        return take_rows(points, rows)


def neighbour_indices(points: torch.Tensor, m: int, rows: torch.Tensor | None = None) -> torch.Tensor:
    """Indices (B, K, m) of the m nearest other points in its patch of each point in rows (B, K)
    (of every point, K = N, where rows is None); no gradient.

    points: (B, N, 3); m is clamped to N - 1. The distances are those of all pairs, whatever
    the rows: a distance matrix made for fewer rows can round differently (torch.cdist picks
    its kernel by shape), and the neighbours of a point must not depend on which rows are asked.
    """
    with torch.no_grad(), full_precision(points):
        distance = torch.cdist(points, points)
        distance.diagonal(dim1=1, dim2=2).fill_(float("inf"))  # exclude the point itself
        distance = take_rows(distance, rows)
        return distance.topk(min(m, points.shape[1] - 1), dim=-1, largest=False).indices


class PointwiseUpdate(nn.Module):
    """p'_j = p_j + 1/m Σ_s R(f_s − f_j)·(p_s − p_j) over the m nearest neighbours s of j.

    R is one linear layer feature_dim -> 1 (the paper's single 1x1 conv). Since
    R is affine, R(f_s − f_j) = r_s − r_j + b with r = W·f: the scalar per point
    is computed once and differenced, instead of on (B, N, m, C) differences.
    R starts at zero, so the update starts as the identity.
    forward: points (B, N, 3), point_features (B, N, C), rows (B, K) or None -> the moved
    points j of rows (B, K, 3), or of every point (B, N, 3); a point moves the same either way.
    """

    def __init__(self, feature_dim: int, m: int = 16):
        super().__init__()
        if m < 1:
            raise ValueError(f"point update needs m >= 1 neighbours, got {m}")
        self.m = m
        self.relation = nn.Linear(feature_dim, 1)
        nn.init.zeros_(self.relation.weight)
        nn.init.zeros_(self.relation.bias)

    def forward(self, points: torch.Tensor, point_features: torch.Tensor,
                rows: torch.Tensor | None = None) -> torch.Tensor:
        index = neighbour_indices(points, self.m, rows)  # (B, K, m)
        batch = torch.arange(points.shape[0], device=points.device).view(-1, 1, 1)
        r = (point_features @ self.relation.weight.squeeze(0)).float()  # (B, N)
        moved = take_rows(points, rows)  # p_j: (B, K, 3)
        with full_precision(points):  # the offsets in float32 under mixed precision
            edge_weight = r[batch, index] - take_rows(r, rows).unsqueeze(-1) + self.relation.bias  # R(f_s − f_j)
            edges = points[batch, index] - moved.unsqueeze(2)  # p_s − p_j: (B, K, m, 3)
            return moved + (edge_weight.unsqueeze(-1) * edges).mean(dim=2)
