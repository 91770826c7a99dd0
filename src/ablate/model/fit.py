"""The weighted surface fit that turns selected points and weights into normals."""

from __future__ import annotations

import torch
from torch import nn

from ablate.geometry.jet import FALLBACK_COUNT, FALLBACK_WEIGHT, check_order, fit_jet
from ablate.geometry.pca import pca_normals


class JetFitter(nn.Module):
    """Weighted n-jet fit (paper Sec. IV-E), order 1-4, with geometry/jet.py's uniform-weight
    fallback (fallback_count, fallback_weight).

    forward: points (B, K, 3) in a frame with the query at the origin, weights (B, K)
    -> (normal (B, 3) at the origin, point_normals (B, K, 3) at each point), unit.
    """

    def __init__(self, order: int, fallback_count: int = FALLBACK_COUNT, fallback_weight: float = FALLBACK_WEIGHT):
        super().__init__()
        self.order, self.fallback_count, self.fallback_weight = check_order(order), fallback_count, fallback_weight

    def forward(self, points: torch.Tensor, weights: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        fit = fit_jet(points, weights, self.order, self.fallback_count, self.fallback_weight)
        return fit.normal.to(points.dtype), fit.point_normals.to(points.dtype)


class PCAFitter(nn.Module):
    """Weighted PCA plane: the normal is the smallest-variance axis (unoriented).

    A plane has one normal, so PCA has no per-point normals of its own:
    point_normals is the centre normal broadcast to every point.
    forward: points (B, K, 3), weights (B, K) -> (normal (B, 3), point_normals (B, K, 3)).
    """

    def forward(self, points: torch.Tensor, weights: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        normal = pca_normals(points, weights)
        return normal, normal.unsqueeze(1).expand_as(points)
