"""Learned offsets applied directly, as ``update`` options, where the paper's update (update.py)
moves each point along the differences to its neighbours: OffsetUpdate regresses a point's offset
from its own backbone feature (AdaFit's idea, ablate's variant); HeadOffsetUpdate is AdaFit's
released one, from the weight head's last hidden layer, the query point held fixed. The forward
contract, ``rows`` included, is that of update.py; HeadOffsetUpdate's second input is the weight
head's hidden layer (its forward names it ``head_features``: model/estimator.py passes it)."""

from __future__ import annotations

import torch
from torch import nn

from ablate.model.backbone import SharedMLP, scaled
from ablate.model.precision import full_precision
from ablate.model.update import take_rows


class OffsetUpdate(nn.Module):
    """p'_j = p_j + Δp_j, Δp_j = MLP(f_j): Cp-h (Linear + BatchNorm + ReLU) then h-3 (Linear),
    h = 64 scaled by ``width``. The last layer starts at zero, so the update starts as the identity.
    A point's offset reads only its own feature, so asking for rows moves those points only.
    forward: points (B, N, 3), point_features (B, N, Cp), rows (B, K) or None -> the moved points
    of rows (B, K, 3), or of every point (B, N, 3).
    """

    def __init__(self, feature_dim: int, width: float = 1.0):
        super().__init__()
        hidden = scaled(64, width)
        self.hidden = SharedMLP([feature_dim, hidden])
        self.offset = nn.Linear(hidden, 3)
        nn.init.zeros_(self.offset.weight)
        nn.init.zeros_(self.offset.bias)

    def forward(self, points: torch.Tensor, point_features: torch.Tensor,
                rows: torch.Tensor | None = None) -> torch.Tensor:
        offset = self.offset(self.hidden(take_rows(point_features, rows)))
        with full_precision(points):  # the moved points in float32 under mixed precision
            return take_rows(points, rows) + offset.float()


class HeadOffsetUpdate(nn.Module):
    """AdaFit's offsets as released (Runsong123/AdaFit, ``conv_bias``): p'_j = p_j + W h_j + b, with
    h_j point j's last hidden layer of the weight head (DeepFitWeighting: it reads the patch's
    global feature with the point's own) and W, b one Linear H -> 3 in PyTorch's initialisation,
    as the release's (so the points start moved, and the loss's offset term pulls them back);
    the query point (row 0 of a patch) is not moved: p'_0 = p_0, as the release zeroes its offset.
    feature_dim: H, the head's hidden width (the estimator passes it).
    forward: points (B, N, 3), head_features (B, N, H), rows (B, K) or None -> the moved points of
    rows (B, K, 3), or of every point (B, N, 3); a point moves the same either way.
    """

    def __init__(self, feature_dim: int):
        super().__init__()
        self.offset = nn.Linear(feature_dim, 3)

    def forward(self, points: torch.Tensor, head_features: torch.Tensor,
                rows: torch.Tensor | None = None) -> torch.Tensor:
        offset = self.offset(take_rows(head_features, rows))
        row = torch.arange(points.shape[1], device=points.device).expand(points.shape[0], -1) if rows is None else rows
        offset = offset.masked_fill((row == 0).unsqueeze(-1), 0.0)
        with full_precision(points):  # the moved points in float32 under mixed precision
            return take_rows(points, rows) + offset.float()
