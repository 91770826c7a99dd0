"""DeepFit's training loss (paper Sec. IV-F) for unoriented normals, in three variants.

``loss=deepfit`` (ablate's default) follows the paper's text in its terms with DeepFit's constants;
``loss=deepfit_release`` sets the constants and forms of DeepFit's released ``compute_loss``
(sitzikbs/DeepFit, train_n_est.py); ``loss=paper_text`` is the paper's formula as printed: factors
1 on both terms of L_neighbors and L_reg = |I − AAᵀ| as a (not squared) Frobenius norm.
They differ in these settings of this one class:

- ``center``: the factor of the centre-normal sin loss (release 0.5, the paper's text none);
- ``neighbor_target``: what each fitted point's jet normal is compared with -- ``center``, the
  query point's ground-truth normal, or ``own``, that point's own ground-truth normal (release);
- ``consistency`` and ``log_weight``: the factors of mean(w̃ |T × N_j|) and −mean(log w̃) in
  L_neighbors (DeepFit's 0.25 and 0.05; the paper's text: 1 and 1);
- ``transform_form``: ``product``, mean((A Aᵀ − I)²), the orthogonality the paper's text names,
  ``elementwise``, mean((A ∘ Aᵀ − I)²), the released term, or ``frobenius``, the mean over the
  batch of ‖A Aᵀ − I‖_F, the paper's |I − AAᵀ| as written; with the weights
  ``point_transform`` (the QSTN rotation) and ``feature_transform`` (the 64×64 feature STN).
  A rotation has A Aᵀ = I exactly, so in the product and Frobenius forms the QSTN term is zero
  and ``loss=deepfit`` and ``loss=paper_text`` give it weight 0 (the Frobenius norm's gradient
  does not vanish at zero: on the rotation's rounding error it would be noise of unit size);
  the elementwise form is not zero for a rotation;
- ``offset``: the factor of L_offset, the mean squared displacement of the update (AdaFit's
  0.1·MSE(offset, 0); 0, no term, in the three variants above).

``loss=sin``, ``loss=pcpnet`` and ``loss=lenssen`` are NormalLoss, for estimators whose centre normal
is all that is trained (``fit=regression``, ``fit=iterative``, ``fit=lenssen``): the sin loss,
PCPNet's unoriented squared distance or Lenssen et al.'s unoriented distance, on the normal (and, for an iterative fit, optionally on each iteration's), with the same
L_reg as DeepFitLoss.
"""

from __future__ import annotations

import torch
from torch import nn

from ablate.core.config import ConfigError, one_of
from ablate.model.estimator import EstimatorOutput
from ablate.model.precision import full_precision
from ablate.model.update import take_rows

NEIGHBOR_TARGETS = ("center", "own")
TRANSFORM_FORMS = ("product", "elementwise", "frobenius")


def sin_angle(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """|a × b| for unit vectors (..., 3): the sine of their angle, blind to either sign."""
    return torch.linalg.cross(a, b, dim=-1).norm(dim=-1)


def orthogonality_error(matrix: torch.Tensor, form: str = "product") -> torch.Tensor:
    """How far a batch (B, d, d) of matrices A is from orthogonal, a scalar: the mean squared
    entry of A Aᵀ − I (form "product") or of A ∘ Aᵀ − I ("elementwise", the released DeepFit
    term), or the mean over the batch of the Frobenius norm ‖A Aᵀ − I‖_F ("frobenius", the
    paper's |I − AAᵀ|; its gradient is 0 where A Aᵀ = I exactly, e.g. at the start)."""
    eye = torch.eye(matrix.shape[-1], dtype=matrix.dtype, device=matrix.device)
    transposed = matrix.transpose(1, 2)
    product = matrix * transposed if form == "elementwise" else matrix @ transposed
    if form == "frobenius":
        return torch.linalg.matrix_norm(product - eye).mean()
    return (product - eye).square().mean()


def transform_penalty(transforms: dict[str, torch.Tensor], weights: dict[str, float], form: str,
                      like: torch.Tensor) -> torch.Tensor:
    """L_reg = Σ weights[name]·orthogonality_error(A_name, form) over the estimator's transforms
    (a zero weight skips its term), a scalar of ``like``'s dtype and device."""
    reg = like.new_zeros(())
    for name, matrix in transforms.items():
        if weights[name]:
            reg = reg + weights[name] * orthogonality_error(matrix.float(), form)
    return reg


class DeepFitLoss(nn.Module):
    """L = center·L_center + α1·L_neighbors + α2·L_reg [+ offset·L_offset].

    L_center = mean |N_gt × N̂|.
    L_neighbors = consistency·mean(w̃_j |T_j × N_j|) − log_weight·mean(log w̃_j) over the fitted
    points j, with T_j the centre's ground-truth normal (neighbor_target "center") or point j's
    own (neighbor_target "own").
    L_reg = Σ weight[name]·orthogonality_error(A_name, transform_form) over the estimator's
    transforms: "point" (the QSTN rotation) weighted by point_transform, "feature" by
    feature_transform; a zero weight skips its term.
    L_offset = mean over every point the backbone keeps and its 3 coordinates of (p'_j − p_j)², the
    update's displacement (AdaFit's MSE(offset, 0), the query's zero offset counted as its
    release counts it); skipped, and not returned, where offset is 0.
    forward: output, normal_gt (B, 3) unit in the input frame, any sign, point_normals_gt
    (B, N, 3) the ground-truth normals of every patch point in the same frame (needed for
    neighbor_target "own"; a cascaded backbone keeps the first M of them) -> dict(total, center,
    neighbors, reg[, offset]) of scalar tensors.
    """

    def __init__(
        self,
        alpha1: float = 1.0,
        alpha2: float = 1.0,
        center: float = 1.0,
        consistency: float = 0.25,
        log_weight: float = 0.05,
        neighbor_target: str = "center",
        transform_form: str = "product",
        point_transform: float = 0.0,
        feature_transform: float = 0.01,
        offset: float = 0.0,
    ):
        super().__init__()
        one_of("loss.neighbor_target", neighbor_target, NEIGHBOR_TARGETS)
        self.offset = offset
        one_of("loss.transform_form", transform_form, TRANSFORM_FORMS)
        self.alpha1, self.alpha2, self.center = alpha1, alpha2, center
        self.consistency, self.log_weight = consistency, log_weight
        self.neighbor_target, self.transform_form = neighbor_target, transform_form
        self.transform_weight = {"point": point_transform, "feature": feature_transform}

    def forward(self, output: EstimatorOutput, normal_gt: torch.Tensor,
                point_normals_gt: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
        with full_precision(output.normal):  # the loss in the outputs' float32 under mixed precision
            gt = normal_gt.to(output.normal.dtype)
            center = sin_angle(gt, output.normal).mean()
            w = output.selected_weights
            neighbour_sin = sin_angle(self._neighbor_targets(output, gt, point_normals_gt), output.point_normals)
            neighbors = self.consistency * (w * neighbour_sin).mean() - self.log_weight * w.log().mean()
            reg = transform_penalty(output.transforms, self.transform_weight, self.transform_form, center)
            total = self.center * center + self.alpha1 * neighbors + self.alpha2 * reg
            losses = {"center": center, "neighbors": neighbors, "reg": reg}
            if self.offset:
                if output.updated_points is None:
                    raise ValueError("loss.offset reads every kept point's update: run the estimator "
                                     "without fitted_only")
                losses["offset"] = (output.updated_points.float() - output.patch_points.float()).square().mean()
                total = total + self.offset * losses["offset"]
        return {"total": total, **losses}

    def _neighbor_targets(self, output: EstimatorOutput, gt: torch.Tensor,
                          point_normals_gt: torch.Tensor | None) -> torch.Tensor:
        """The normal each fitted point's jet normal is compared with: (B, 1, 3) or (B, K, 3)."""
        if self.neighbor_target == "center":
            return gt.unsqueeze(1)
        if point_normals_gt is None:
            raise ValueError("loss.neighbor_target=own needs the patch points' ground-truth normals "
                             "(the batch's point_normals)")
        # The fitted points are the selected ones of those the backbone keeps, the patch's first M
        # (all of them where selected_index is None).
        kept = point_normals_gt[:, :output.patch_points.shape[1]]
        return take_rows(kept.to(gt.dtype), output.selected_index)


NORMAL_FORMS = ("sin", "unoriented", "distance")


def normal_error(normal: torch.Tensor, gt: torch.Tensor, form: str) -> torch.Tensor:
    """The error (...) of unit normals (..., 3) against unit ground truth (..., 3), blind to either
    sign: "sin" |N̂ × N_gt| (DeepFit's centre term), "unoriented" min(|N̂ − N_gt|², |N̂ + N_gt|²)
    (PCPNet's ms_euclidean; on unit vectors 2 − 2|cos|), "distance" min(|N̂ − N_gt|, |N̂ + N_gt|)
    (Lenssen et al.'s)."""
    if form == "sin":
        return sin_angle(normal, gt)
    if form == "distance":
        return torch.minimum((normal - gt).norm(dim=-1), (normal + gt).norm(dim=-1))
    return torch.minimum((normal - gt).square().sum(-1), (normal + gt).square().sum(-1))


class NormalLoss(nn.Module):
    """L = center·mean E(N̂) + iterations·Σ_{t<T} mean E(N̂_t) + L_reg: the loss of an estimator
    whose centre normal is trained alone (a regressed normal, an iterative fit), E normal_error
    in ``form``. With ``raw``, N̂ in the centre term is a regression's output before it is
    normalised (EstimatorOutput.extra_normals["raw"]), as PCPNet's loss reads its network's. The iterations term reads an iterative fit's earlier normals N̂_1..N̂_{T−1}
    (EstimatorOutput.extra_normals["iterations"], whose last is N̂): with center = iterations = 1,
    every iteration's normal weighs the same, as Lenssen et al. train. L_reg is DeepFitLoss's
    (transform_penalty), with the same settings and defaults. Weights and per-point normals are
    not read.
    forward: output, normal_gt (B, 3) unit in the input frame, any sign, point_normals_gt ignored
    -> dict(total, center, reg[, iterations]) of scalar tensors.
    """

    def __init__(self, form: str = "sin", center: float = 1.0, iterations: float = 0.0,
                 transform_form: str = "product", point_transform: float = 0.0, feature_transform: float = 0.01,
                 raw: bool = False):
        super().__init__()
        if not isinstance(raw, bool):
            raise ConfigError(f"loss.raw={raw!r}: expected true (the regression's output before normalisation, "
                              "PCPNet's) or false (the unit normal)")
        if raw and form != "unoriented":
            raise ConfigError(f"loss.raw=true with loss.form={form}: the raw output is PCPNet's, for its "
                              "squared distance: set loss.form=unoriented")
        self.raw = raw
        self.form = one_of("loss.form", form, NORMAL_FORMS)
        self.transform_form = one_of("loss.transform_form", transform_form, TRANSFORM_FORMS)
        self.center, self.iterations = center, iterations
        self.transform_weight = {"point": point_transform, "feature": feature_transform}

    def forward(self, output: EstimatorOutput, normal_gt: torch.Tensor,
                point_normals_gt: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
        with full_precision(output.normal):  # the loss in the outputs' float32 under mixed precision
            gt = normal_gt.to(output.normal.dtype)
            center = normal_error(self._centre_normal(output), gt, self.form).mean()
            reg = transform_penalty(output.transforms, self.transform_weight, self.transform_form, center)
            losses = {"center": center, "reg": reg}
            total = self.center * center + reg
            if self.iterations:
                if "iterations" not in output.extra_normals:
                    raise ConfigError(f"loss.iterations={self.iterations} reads each iteration's normal, "
                                      "which only an iterative fit gives: set fit=iterative or loss.iterations=0")
                earlier = output.extra_normals["iterations"][:, :-1]
                losses["iterations"] = normal_error(earlier, gt.unsqueeze(1), self.form).mean(0).sum()
                total = total + self.iterations * losses["iterations"]
        return {"total": total, **losses}

    def _centre_normal(self, output: EstimatorOutput) -> torch.Tensor:
        """(B, 3) the normal of the centre term: the unit normal, or with raw the raw output."""
        if not self.raw:
            return output.normal
        if "raw" not in output.extra_normals:
            raise ConfigError("loss.raw=true reads the raw output that only a regression gives: "
                              "set fit=regression or loss.raw=false")
        return output.extra_normals["raw"][:, 0].float()
