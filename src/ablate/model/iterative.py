"""Iteratively re-weighted PCA plane fitting (Lenssen et al. 2020, "Deep Iterative Surface Normal
Estimation"): a small network re-predicts the points' weights from the current plane's residuals,
and a weighted PCA plane gives the next normal.

Lenssen et al. re-weight with a graph network over every point's neighbourhood, where each point
has a current normal of its own. A patch here has one plane, that of its centre, so the residuals
of point j are what is defined for it: its distance to the current plane and the angle between
the current normal and its local normal, the PCA normal of j and its nearest points in the patch.
"""

from __future__ import annotations

import torch
from torch import nn

from ablate.core.config import ConfigError
from ablate.geometry.pca import pca_normals
from ablate.model.backbone import scaled
from ablate.model.update import neighbour_indices


def local_normals(points: torch.Tensor, m: int) -> torch.Tensor:
    """Unit PCA normals (B, K, 3) of each point of points (B, K, 3) with its m nearest others
    (m clamped to K - 1); unoriented, no gradient (an input the re-weighting reads)."""
    with torch.no_grad():
        index = neighbour_indices(points, m)  # (B, K, m)
        batch = torch.arange(points.shape[0], device=points.device).view(-1, 1, 1)
        groups = torch.cat([points.unsqueeze(2), points[batch, index]], dim=2)  # (B, K, m + 1, 3)
        return pca_normals(groups.flatten(0, 1)).view(points.shape)


def _mlp(channels: list[int]) -> nn.Sequential:
    """Linear + ReLU layers, the last without ReLU (no BatchNorm: one network is applied at
    every iteration, whose inputs differ in distribution, as Lenssen et al.'s)."""
    layers: list[nn.Module] = []
    for a, b in zip(channels[:-1], channels[1:]):
        layers += [nn.Linear(a, b), nn.ReLU()]
    return nn.Sequential(*layers[:-1])


class IterativePCAFitter(nn.Module):
    """n_1 = PCA(p, w_0) with the estimator's weights w_0; for t = 2..iterations,
    w_t = offset + sigmoid(h(f_j, |d_j|, |cos θ_j|, w_{t-1,j} / mean w_{t-1})) and n_t = PCA(p, w_t),
    with d_j = (p_j − c)·n_{t−1} the distance of point j to the plane of iteration t − 1 (c its
    weighted centroid), θ_j the angle between n_{t−1} and point j's local normal (local_normals,
    ``local_neighbors`` others) and f_j the backbone's feature of point j. The weights enter as a
    ratio to their mean, the only thing PCA reads of them. h is one network for every iteration
    (Lenssen et al.'s): per point (Cp + 3)-h-h, max-pooled over the patch, then the point's and
    the pooled part 2h-h-1, h = 64 scaled by ``width``. Lenssen et al.'s weights are a softmax
    over the neighbourhood, which can put all weight on two points and leave no plane; DeepFit's
    form keeps every weight above ``offset``. Gradients flow through every iteration.
    With iterations = 1 it is PCAFitter.
    ``global_dim`` is accepted and ignored (the estimator passes both dims to a fit).
    forward: points (B, K, 3), weights (B, K), point_features (B, K, Cp) -> (normal (B, 3),
    point_normals (B, K, 3) the normal broadcast, {"iterations": (B, iterations, 3) n_1..n_T}).
    """

    def __init__(self, point_dim: int, global_dim: int, iterations: int = 3, width: float = 1.0,
                 local_neighbors: int = 16, offset: float = 0.01):
        super().__init__()
        if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
            raise ConfigError(f"fit.iterations={iterations!r}: expected an integer >= 1 (plane fits; 1 is weighted PCA)")
        if isinstance(local_neighbors, bool) or not isinstance(local_neighbors, int) or local_neighbors < 2:
            raise ConfigError(f"fit.local_neighbors={local_neighbors!r}: expected an integer >= 2 "
                              "(the other points of each point's local plane)")
        self.iterations, self.local_neighbors, self.offset = iterations, local_neighbors, offset
        h = scaled(64, width)
        self.point = _mlp([point_dim + 3, h, h])
        self.weight = _mlp([2 * h, h, 1])

    def forward(self, points: torch.Tensor, weights: torch.Tensor,
                point_features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
        normal = pca_normals(points, weights)
        normals = [normal]
        if self.iterations > 1:
            local = local_normals(points, self.local_neighbors)
            features = point_features.float()  # the fit runs with autocast off; features may be bfloat16
        for _ in range(self.iterations - 1):
            share = weights / weights.sum(-1, keepdim=True)
            centroid = (share.unsqueeze(-1) * points).sum(1, keepdim=True)
            distance = ((points - centroid) * normal.unsqueeze(1)).sum(-1).abs()
            cosine = (local * normal.unsqueeze(1)).sum(-1).abs()
            x = self.point(torch.cat([features, torch.stack([distance, cosine, share * points.shape[1]], -1)], -1))
            logits = self.weight(torch.cat([x, x.amax(1, keepdim=True).expand_as(x)], -1)).squeeze(-1)
            weights = self.offset + torch.sigmoid(logits)
            normal = pca_normals(points, weights)
            normals.append(normal)
        return normal, normal.unsqueeze(1).expand_as(points), {"iterations": torch.stack(normals, 1)}
