"""DeepFit's training loss (paper Sec. IV-F) for unoriented normals."""

from __future__ import annotations

import torch
from torch import nn

from ablate.model.estimator import EstimatorOutput


def sin_angle(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """|a × b| for unit vectors (..., 3): the sine of their angle, blind to either sign."""
    return torch.linalg.cross(a, b, dim=-1).norm(dim=-1)


def orthogonality_error(matrix: torch.Tensor) -> torch.Tensor:
    """Mean squared entry of A Aᵀ − I over a batch (B, d, d) (DeepFit's MSE form)."""
    eye = torch.eye(matrix.shape[-1], dtype=matrix.dtype, device=matrix.device)
    return (matrix @ matrix.transpose(1, 2) - eye).square().mean()


class DeepFitLoss(nn.Module):
    """L = L_center + α1·L_neighbors + α2·L_reg.

    L_center = mean |N_gt × N̂|.
    L_neighbors = consistency·mean(w̃_j |N_gt × N_j|) − log_weight·mean(log w̃_j) over the fitted points.
    L_reg = Σ constant[name]·mean((A Aᵀ − I)²) over the estimator's transforms,
    constants ``point_transform`` for "point" and ``feature_transform`` for "feature".
    forward: output, normal_gt (B, 3) unit in the input frame, any sign
    -> dict(total, center, neighbors, reg) of scalar tensors.
    """

    def __init__(
        self,
        alpha1: float = 1.0,
        alpha2: float = 1.0,
        consistency: float = 0.25,
        log_weight: float = 0.05,
        point_transform: float = 0.1,
        feature_transform: float = 0.01,
    ):
        super().__init__()
        self.alpha1, self.alpha2 = alpha1, alpha2
        self.consistency, self.log_weight = consistency, log_weight
        self.transform_weight = {"point": point_transform, "feature": feature_transform}

    def forward(self, output: EstimatorOutput, normal_gt: torch.Tensor) -> dict[str, torch.Tensor]:
        gt = normal_gt.to(output.normal.dtype)
        center = sin_angle(gt, output.normal).mean()
        w = output.selected_weights
        neighbour_sin = sin_angle(gt.unsqueeze(1), output.point_normals)
        neighbors = self.consistency * (w * neighbour_sin).mean() - self.log_weight * w.log().mean()
        reg = center.new_zeros(())
        for name, matrix in output.transforms.items():
            reg = reg + self.transform_weight[name] * orthogonality_error(matrix)
        total = center + self.alpha1 * neighbors + self.alpha2 * reg
        return {"total": total, "center": center, "neighbors": neighbors, "reg": reg}
