"""The normal estimator: backbone -> weights -> update -> selection -> fit -> input frame."""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from typing import Callable

import torch
from hydra.utils import instantiate
from torch import nn

from ablate.core.config import COMPONENT_GROUPS
from ablate.model.precision import full_precision
from ablate.model.update import NoUpdate, take_rows
from ablate.model.weighting import UniformWeighting


@dataclass
class EstimatorOutput:
    """One forward pass over a batch of patches.

    normal: (B, 3) unit centre normal in the input patch frame.
    point_normals: (B, K, 3) unit normals of the K fitted points, input frame.
    weights: (B, M) the weight of every point the backbone keeps (patch_points).
    selected_weights: (B, K) the weights of the fitted points.
    selected_index: (B, K) indices of the fitted points in the patch, or None (all M, in order).
    fitted_points: (B, K, 3) the fitted points (after update and selection), QSTN frame.
    patch_points: (B, M, 3) every point the backbone keeps, before the update, QSTN frame: all N of
        the patch, or the first (nearest) M of a cascaded backbone (backbone.scales); weights,
        selection and update see only these.
    updated_points: (B, M, 3) those points after the update, QSTN frame; None when the
        estimator ran with fitted_only (only the fitted points were moved).
    transforms: name -> (B, d, d) the backbone's learned transforms, for the loss's
        orthogonality terms: "point" the QSTN rotation, "feature" the feature STN's matrix.
    extra_normals: name -> (B, M, 3) further normals a fit returns, input frame: an iterative
        fit's "iterations" (unit, one per iteration), a regression's "raw" (its head's output
        before normalisation, M = 1); empty for the jet and PCA fits.
    """

    normal: torch.Tensor
    point_normals: torch.Tensor
    weights: torch.Tensor
    selected_weights: torch.Tensor
    selected_index: torch.Tensor | None
    fitted_points: torch.Tensor
    transforms: dict[str, torch.Tensor]
    patch_points: torch.Tensor
    updated_points: torch.Tensor | None
    extra_normals: dict[str, torch.Tensor] = field(default_factory=dict)




def _build(part: nn.Module | Callable[..., nn.Module], **dims) -> nn.Module:
    """A module as given, or built from a factory (Hydra ``_partial_``) with the backbone's dims."""
    return part if isinstance(part, nn.Module) else part(**dims)


# What a fit may ask for besides its points and weights, by naming it as a forward parameter:
# "point_features" (B, K, Cp) the backbone's features of the fitted points, "global_feature"
# (B, Cg) the patch's. A fit returns (normal, point_normals) or (normal, point_normals,
# extra_normals), all in the frame of its points; the estimator turns them to the input frame.
FIT_INPUTS = ("point_features", "global_feature")


def _forward_signature(part) -> inspect.Signature | None:
    """The forward signature of a module, or of the module class a factory builds (a class or a
    functools.partial of one, as Hydra's ``_partial_`` gives); None for another callable."""
    cls = type(part) if isinstance(part, nn.Module) else getattr(part, "func", part)
    return inspect.signature(cls.forward) if isinstance(cls, type) else None


def _reads_head(update) -> bool:
    """Whether an update reads the weight head's last hidden layer: its forward names its second
    input ``head_features`` (AdaFit's offsets) where other updates read the backbone's point features."""
    signature = _forward_signature(update)
    return signature is not None and "head_features" in signature.parameters


class NormalEstimator(nn.Module):
    """Patch (B, N, 3), in the local PCA frame with the query at the origin -> EstimatorOutput.

    backbone: a PointNetBackbone, or None for classic fits (then weighting must be
    uniform, update none and the fit must ask for no features). weighting, update and fit may
    be factories taking (point_dim, global_dim), (feature_dim) and (point_dim, global_dim).
    An update reads the backbone's point features (feature_dim = point_dim), or, where its
    forward names ``head_features``, the weighting's last hidden layer (feature_dim = the
    weighting's hidden_dim; the weighting's forward then returns it when called with
    ``hidden=True``): AdaFit's offsets branch from the weight head, which sees the global feature.
    Such an update is given built or as a class or functools.partial, so that what it reads is
    known before it is built.
    """

    def __init__(self, backbone: nn.Module | None, weighting, selection: nn.Module, update, fit: nn.Module):
        super().__init__()
        self.backbone = backbone
        self._update_reads_head = False
        if backbone is None:
            self.weighting = _build(weighting)
            self.update = _build(update)
            if not isinstance(self.weighting, UniformWeighting) or not isinstance(self.update, NoUpdate):
                raise ValueError(
                    "without a backbone there are no features: weighting must be uniform and update none, "
                    f"got {type(self.weighting).__name__} and {type(self.update).__name__}"
                )
            self.fit = _build(fit)
        else:
            self.weighting = _build(weighting, point_dim=backbone.point_dim, global_dim=backbone.global_dim)
            self._update_reads_head = _reads_head(update)
            if self._update_reads_head and not hasattr(self.weighting, "hidden_dim"):
                raise ValueError(f"the update reads the weight head's hidden layer, which "
                                 f"{type(self.weighting).__name__} has not: use weighting=deepfit")
            feature_dim = self.weighting.hidden_dim if self._update_reads_head else backbone.point_dim
            self.update = _build(update, feature_dim=feature_dim)
            self.fit = _build(fit, point_dim=backbone.point_dim, global_dim=backbone.global_dim)
        if "head_features" in inspect.signature(self.update.forward).parameters and not self._update_reads_head:
            raise ValueError(f"{type(self.update).__name__} reads the weight head's hidden layer: give it built, "
                             "or as a class or functools.partial, not through another factory")
        self.selection = selection
        self._fit_inputs = [name for name in FIT_INPUTS if name in inspect.signature(self.fit.forward).parameters]
        if backbone is None and self._fit_inputs:
            raise ValueError(f"without a backbone there are no features: {type(self.fit).__name__} asks for "
                             f"{', '.join(self._fit_inputs)}")
        # An update of the contract before ``rows`` (a user's own module) is asked for every point.
        self._update_takes_rows = "rows" in inspect.signature(self.update.forward).parameters

    @property
    def trainable(self) -> bool:
        """Whether the estimator has parameters to learn (classic estimators do not)."""
        return any(p.requires_grad for p in self.parameters())

    def forward(self, points: torch.Tensor, fitted_only: bool = False) -> EstimatorOutput:
        """fitted_only: move only the fitted (top-k) points through the update, for inference,
        where nothing else of the update is used. Their positions, and so every normal, are
        bit-identical to moving every point; the update's neighbour search costs k/N as much.
        updated_points is then None."""
        transforms: dict[str, torch.Tensor] = {}
        if self.backbone is None:
            rotation, features, global_feature = None, points, None  # uniform weights only use the shape
        else:
            out = self.backbone(points)
            points, rotation, transforms = out.points, out.rotation, out.transforms
            features, global_feature = out.point_features, out.global_feature
        if self._update_reads_head:
            weights, update_features = self.weighting(features, global_feature, hidden=True)
        else:
            weights, update_features = self.weighting(features, global_feature), features
        index = self.selection(weights)
        patch_points, updated_points = points, None
        if fitted_only and index is not None and self._update_takes_rows:
            selected_points = self.update(points, update_features, rows=index)
        else:
            updated_points = self.update(points, update_features)
            selected_points = take_rows(updated_points, index)
        selected_weights = take_rows(weights, index)
        offered = {"point_features": lambda: take_rows(features, index), "global_feature": lambda: global_feature}
        with full_precision(selected_points):  # geometry stays float32 under mixed precision (model/precision.py)
            normal, point_normals, *extra = self.fit(selected_points, selected_weights,
                                                     **{name: offered[name]() for name in self._fit_inputs})
            extra_normals = extra[0] if extra else {}
            if rotation is not None:
                # Points were rotated as p @ R, so a normal n in that frame is n @ Rᵀ in the input frame.
                back = rotation.transpose(1, 2)
                normal = (normal.unsqueeze(1) @ back).squeeze(1)
                point_normals = point_normals @ back
                extra_normals = {name: value @ back for name, value in extra_normals.items()}
        return EstimatorOutput(
            normal=normal,
            point_normals=point_normals,
            weights=weights,
            selected_weights=selected_weights,
            selected_index=index,
            fitted_points=selected_points,
            transforms=transforms,
            patch_points=patch_points,
            updated_points=updated_points,
            extra_normals=extra_normals,
        )


def build_estimator(cfg) -> NormalEstimator:
    """The estimator a composed config describes (its backbone/weighting/selection/update/fit groups)."""
    # Item access: ``cfg.update`` would be the mapping's update() method, not the group.
    return NormalEstimator(**{part: instantiate(cfg[part]) for part in COMPONENT_GROUPS})
