"""Point-wise position update (paper Sec. IV-D), or none."""

from __future__ import annotations

import torch
from torch import nn

from ablate.model.precision import full_precision


class NoUpdate(nn.Module):
    """Leave the points where they are. Accepts and ignores ``feature_dim``."""

    def __init__(self, feature_dim: int | None = None):
        super().__init__()

    def forward(self, points: torch.Tensor, point_features: torch.Tensor) -> torch.Tensor:
        return points


def neighbour_indices(points: torch.Tensor, m: int) -> torch.Tensor:
    """Indices (B, N, m) of each point's m nearest other points in its patch (no gradient).

    points: (B, N, 3); m is clamped to N - 1.
    """
    with torch.no_grad(), full_precision(points):
        distance = torch.cdist(points, points)
        distance.diagonal(dim1=1, dim2=2).fill_(float("inf"))  # exclude the point itself
        return distance.topk(min(m, points.shape[1] - 1), dim=-1, largest=False).indices


class PointwiseUpdate(nn.Module):
    """p'_j = p_j + 1/m Σ_s R(f_s − f_j)·(p_s − p_j) over the m nearest neighbours s of j.

    R is one linear layer feature_dim -> 1 (the paper's single 1x1 conv). Since
    R is affine, R(f_s − f_j) = r_s − r_j + b with r = W·f: the scalar per point
    is computed once and differenced, instead of on (B, N, m, C) differences.
    R starts at zero, so the update starts as the identity.
    forward: points (B, N, 3), point_features (B, N, C) -> points (B, N, 3).
    """

    def __init__(self, feature_dim: int, m: int = 16):
        super().__init__()
        if m < 1:
            raise ValueError(f"point update needs m >= 1 neighbours, got {m}")
        self.m = m
        self.relation = nn.Linear(feature_dim, 1)
        nn.init.zeros_(self.relation.weight)
        nn.init.zeros_(self.relation.bias)

    def forward(self, points: torch.Tensor, point_features: torch.Tensor) -> torch.Tensor:
        index = neighbour_indices(points, self.m)  # (B, N, m)
        batch = torch.arange(points.shape[0], device=points.device).view(-1, 1, 1)
        r = (point_features @ self.relation.weight.squeeze(0)).float()  # (B, N)
        with full_precision(points):  # the offsets in float32 under mixed precision
            edge_weight = r[batch, index] - r.unsqueeze(-1) + self.relation.bias  # R(f_s − f_j): (B, N, m)
            edges = points[batch, index] - points.unsqueeze(2)  # p_s − p_j: (B, N, m, 3)
            return points + (edge_weight.unsqueeze(-1) * edges).mean(dim=2)
