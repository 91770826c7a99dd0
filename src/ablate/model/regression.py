"""Direct regression of the normal from the patch's global feature, no surface fit (PCPNet's idea).

PCPNet (Guerrero et al. 2018) regresses the normal from its PointNet's max-pooled feature with
three fully connected layers, 1024-512-256-3, BatchNorm + ReLU + dropout 0.3 after the first two
(pcpnet.py, class PCPNet). Here the same head reads ablate's backbone (the same global feature:
BatchNorm, no ReLU, then max) and takes the place of the fit: it ignores the points and weights.
"""

from __future__ import annotations

import torch
from torch import nn

from ablate.model.backbone import scaled


class RegressionFit(nn.Module):
    """n = normalise(MLP(G)), MLP Cg-512-256-3 (widths scaled by ``width``), BatchNorm + ReLU +
    dropout after each hidden layer, as PCPNet's head.

    The output is normalised here, where PCPNet leaves it raw for its loss and normalises it at
    test time: an estimator's normal is a unit vector (EstimatorOutput); the raw output goes out
    too, as extra_normals["raw"], for a loss on it as PCPNet's (loss=pcpnet_release). A plane
    has one normal, so point_normals is the normal broadcast to every fitted point (as PCAFitter's).
    ``point_dim`` is accepted and ignored (the estimator passes both dims to a fit).
    forward: points (B, K, 3) (only the shape is used), weights (B, K) ignored, global_feature
    (B, Cg) -> (normal (B, 3), point_normals (B, K, 3), {"raw": (B, 1, 3)}), in the frame of the
    points (the QSTN's).
    """

    def __init__(self, point_dim: int, global_dim: int, width: float = 1.0, dropout: float = 0.3):
        super().__init__()
        s = lambda c: scaled(c, width)  # noqa: E731
        layers: list[nn.Module] = []
        for a, b in ((global_dim, s(512)), (s(512), s(256))):
            # No bias before BatchNorm (see backbone.py).
            layers += [nn.Linear(a, b, bias=False), nn.BatchNorm1d(b), nn.ReLU(inplace=True), nn.Dropout(dropout)]
        self.head = nn.Sequential(*layers, nn.Linear(s(256), 3))

    def forward(self, points: torch.Tensor, weights: torch.Tensor,
                global_feature: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
        # float32: the estimator runs the fit with autocast off, and the features may be bfloat16.
        raw = self.head(global_feature.float())
        normal = nn.functional.normalize(raw, dim=-1)
        return normal, normal.unsqueeze(1).expand(-1, points.shape[1], -1), {"raw": raw.unsqueeze(1)}
