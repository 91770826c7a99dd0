"""Classic PCA / Jet normals for a whole cloud, through the same patches and estimator as a
classic experiment (`+experiment=pca` / `+experiment=jet`), without the run machinery."""

from __future__ import annotations

import numpy as np
import torch

from ablate.data.patches import PatchExtractor, to_world
from ablate.model.estimator import NormalEstimator
from ablate.model.fit import JetFitter, PCAFitter
from ablate.model.selection import NoSelection
from ablate.model.update import NoUpdate
from ablate.model.weighting import UniformWeighting

# Patches per step: bounds the (chunk, k + 1, 3) temporaries, not a loop over single patches.
CHUNK = 16384


def classic_estimator(method: str, order: int = 2) -> NormalEstimator:
    """The estimator of the classic experiments: no backbone, uniform weights, PCA or n-jet fit."""
    fits = {"pca": PCAFitter, "jet": lambda: JetFitter(order)}
    if method not in fits:
        raise ValueError(f"classic method must be 'pca' or 'jet', got {method!r}")
    return NormalEstimator(None, UniformWeighting(), NoSelection(), NoUpdate(), fits[method]())


@torch.no_grad()
def estimate_normals(points: np.ndarray, method: str = "jet", neighbors: int = 18, order: int = 2) -> np.ndarray:
    """Unoriented normals (N, 3) of every point of a cloud (N, 3).

    Each point's patch is the point and its `neighbors` nearest neighbours (CGAL's k), in the
    patch's PCA frame with the point at the origin, as in CGAL's jet_estimate_normals /
    pca_estimate_normals.
    """
    extractor = PatchExtractor(points)
    estimator = classic_estimator(method, order)
    normals = []
    for start in range(0, len(points), CHUNK):
        patches = extractor.extract(np.arange(start, min(start + CHUNK, len(points))), neighbors + 1)
        normals.append(to_world(estimator(patches.points).normal, patches.rotation))
    return torch.cat(normals).numpy()
