"""Which weighted points enter the fit: all of them, or the k with the largest weights."""

from __future__ import annotations

import torch
from torch import nn


class NoSelection(nn.Module):
    """Keep every point. forward: weights (B, N) -> None (meaning: all points)."""

    def forward(self, weights: torch.Tensor) -> None:
        return None


class TopKSelection(nn.Module):
    """Dynamic top-k selection (paper Sec. IV-C), in training and inference alike by default.

    forward: weights (B, N) -> indices (B, min(k, N)) of the largest weights,
    sorted by descending weight. The indices carry no gradient; the estimator
    gathers points and weights with them, so gradients reach the kept weights.
    ``in_training=False`` selects only in eval mode (validation, test) and fits every
    point while training: the paper's Fig. 4 variant of top-k at test time only.
    """

    def __init__(self, k: int, in_training: bool = True):
        super().__init__()
        if k < 1:
            raise ValueError(f"top-k needs k >= 1, got {k}")
        self.k = k
        self.in_training = in_training

    def forward(self, weights: torch.Tensor) -> torch.Tensor | None:
        if self.training and not self.in_training:
            return None
        k = min(self.k, weights.shape[-1])
        return torch.topk(weights.detach(), k, dim=-1, sorted=True).indices
