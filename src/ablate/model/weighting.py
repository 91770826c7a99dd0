"""Per-point weights for the weighted fit: DeepFit's learned head, or uniform weights."""

from __future__ import annotations

import torch
from torch import nn

from ablate.core.config import one_of
from ablate.model.backbone import SharedMLP, scaled

HEAD_INITS = ("split", "joint")  # how DeepFitWeighting's first layer starts (weighting.init)
HEAD_BLOCK_BYTES = 1 << 21  # the widest activation of an evaluation's block of patches


class DeepFitWeighting(nn.Module):
    """w_j = offset + sigmoid(h(G ⊕ f_j)), h an MLP (Cg+Cp)-512-256-128-1 with BN + ReLU.

    The first layer of h on the concatenation splits exactly into
    W_g·G + W_p·f_j: the global part (the 1024-wide half) is computed once per
    patch and broadcast over its points instead of being repeated N times.
    DeepFit adds ``offset`` = 0.01 so no weight reaches zero (its log is regularised); the
    paper's text has none (offset 0: a weight may then underflow to 0 and its log to −inf,
    which stops a training with the non-finite-loss error).
    init: how the split first layer starts. "split": W_g and W_p each as its own nn.Linear
    (uniform bounds 1/√Cg and 1/√Cp: 1/32 and 1/8 at full width); "joint": as DeepFit's one
    layer over the Cg + Cp = 1088 inputs, G first, would (bound 1/√1088 for every column):
    the weight of one nn.Linear(Cg + Cp, 512) drawn at once and cut into W_g = its first Cg
    columns and W_p = the rest, value for value under the same seed. (DeepFit's layer also has
    a bias, which the BatchNorm after it cancels; ablate's has none.)
    forward: point_features (B, N, Cp), global_feature (B, Cg) -> weights (B, N); with
    ``hidden``, (weights, the last hidden layer (B, N, hidden_dim)), which reads the global
    feature with each point's own: AdaFit's offsets branch from it (model/offset.py).
    """

    def __init__(self, point_dim: int, global_dim: int, width: float = 1.0, offset: float = 0.01,
                 init: str = "split"):
        super().__init__()
        one_of("weighting.init", init, HEAD_INITS)
        s = lambda c: scaled(c, width)  # noqa: E731
        # No biases before BatchNorm (see backbone.py).
        if init == "split":
            self.global_in = nn.Linear(global_dim, s(512), bias=False)
            self.point_in = nn.Linear(point_dim, s(512), bias=False)
        else:
            joint = nn.Linear(global_dim + point_dim, s(512), bias=False)  # the one draw
            self.global_in = nn.utils.skip_init(nn.Linear, global_dim, s(512), bias=False)
            self.point_in = nn.utils.skip_init(nn.Linear, point_dim, s(512), bias=False)
            with torch.no_grad():
                self.global_in.weight.copy_(joint.weight[:, :global_dim])
                self.point_in.weight.copy_(joint.weight[:, global_dim:])
        self.norm_in = nn.BatchNorm1d(s(512))
        self.hidden = SharedMLP([s(512), s(256), s(128)])
        self.out = nn.Linear(s(128), 1)
        self.offset = offset
        self.hidden_dim = s(128)

    def forward(self, point_features: torch.Tensor, global_feature: torch.Tensor,
                hidden: bool = False) -> torch.Tensor | tuple[torch.Tensor, torch.Tensor]:
        global_part = self.global_in(global_feature).unsqueeze(1)
        if self.training or torch.is_grad_enabled():
            return self._weights(point_features, global_part, hidden)
        # In evaluation, a few patches at a time: their (patches * N, 512) activations stay in the
        # cache through the head's four layers (at width 1, 1.3x faster inference on a CPU). Each
        # row's bits are those of the whole batch, as in backbone._peak (tests/model/test_weighting.py).
        b, n, _ = point_features.shape
        step = max(1, HEAD_BLOCK_BYTES // (n * self.norm_in.num_features * point_features.element_size()))
        blocks = [self._weights(p, g, hidden) for p, g in zip(point_features.split(step), global_part.split(step))]
        return tuple(map(torch.cat, zip(*blocks))) if hidden else torch.cat(blocks)

    def _weights(self, point_features: torch.Tensor, global_part: torch.Tensor,
                 hidden: bool) -> torch.Tensor | tuple[torch.Tensor, torch.Tensor]:
        """point_features (B, N, Cp), global_part (B, 1, 512) the first layer's global half -> (B, N)
        [, the last hidden layer (B, N, hidden_dim)]."""
        b, n, _ = point_features.shape
        x = self.point_in(point_features) + global_part
        x = torch.relu_(self.norm_in(x.reshape(b * n, -1)))
        last = self.hidden(x)
        weights = self.offset + torch.sigmoid(self.out(last).reshape(b, n).float())  # float32 under mixed precision
        return (weights, last.reshape(b, n, -1)) if hidden else weights


class UniformWeighting(nn.Module):
    """All weights 1 (classic, non-learned fits).

    Accepts and ignores the dimensions the estimator passes to learned weightings.
    forward: point_features (B, N, C) (only its shape is used), global_feature ignored -> (B, N).
    """

    def __init__(self, point_dim: int | None = None, global_dim: int | None = None):
        super().__init__()

    def forward(self, point_features: torch.Tensor, global_feature: torch.Tensor | None = None) -> torch.Tensor:
        return point_features.new_ones(point_features.shape[:-1])
