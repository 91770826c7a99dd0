"""Learned (and classic) normal estimators: backbone, weighting, selection, update, fit, loss."""

from ablate.model.backbone import BackboneOutput, PointNetBackbone
from ablate.model.estimator import EstimatorOutput, NormalEstimator, build_estimator
from ablate.model.fit import JetFitter, PCAFitter
from ablate.model.losses import DeepFitLoss
from ablate.model.selection import NoSelection, TopKSelection
from ablate.model.update import NoUpdate, PointwiseUpdate
from ablate.model.weighting import DeepFitWeighting, UniformWeighting

__all__ = [
    "BackboneOutput",
    "DeepFitLoss",
    "DeepFitWeighting",
    "EstimatorOutput",
    "JetFitter",
    "NoSelection",
    "NoUpdate",
    "NormalEstimator",
    "PCAFitter",
    "PointNetBackbone",
    "PointwiseUpdate",
    "TopKSelection",
    "UniformWeighting",
    "build_estimator",
]
