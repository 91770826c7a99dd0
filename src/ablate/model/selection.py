"""Which weighted points enter the fit: all of them, or the k with the largest weights."""

from __future__ import annotations

import torch
from torch import nn


class NoSelection(nn.Module):
    """Keep every point. forward: weights (B, N) -> None (meaning: all points)."""

    def forward(self, weights: torch.Tensor) -> None:
        return None


class TopKSelection(nn.Module):
    """Dynamic top-k selection (paper Sec. IV-C), in training and inference alike.

    forward: weights (B, N) -> indices (B, min(k, N)) of the largest weights,
    sorted by descending weight. The indices carry no gradient; the estimator
    gathers points and weights with them, so gradients reach the kept weights.
    """

    def __init__(self, k: int):
        super().__init__()
        if k < 1:
            raise ValueError(f"top-k needs k >= 1, got {k}")
        self.k = k

    def forward(self, weights: torch.Tensor) -> torch.Tensor:
        k = min(self.k, weights.shape[-1])
        return torch.topk(weights.detach(), k, dim=-1, sorted=True).indices
