"""Learned offsets applied directly (AdaFit's idea), as an ``update`` option: each point moves by an
offset regressed from its own feature, where the paper's update (update.py) moves it along the
differences to its neighbours. The forward contract, ``rows`` included, is that of update.py."""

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
