"""Classic PCA / Jet normals for a whole cloud, as the classic experiments (`+experiment=pca` /
`+experiment=jet`) compute them, without the run machinery."""

from __future__ import annotations

import numpy as np
import torch

from ablate.data.patches import PatchExtractor, to_world
from ablate.geometry.pca import CHUNK, degenerate, pca_normals
from ablate.model.estimator import NormalEstimator
from ablate.model.fit import JetFitter, PCAFitter
from ablate.model.selection import NoSelection
from ablate.model.update import NoUpdate
from ablate.model.weighting import UniformWeighting


def classic_estimator(method: str, order: int = 2) -> NormalEstimator:
    """The estimator of the classic experiments: no backbone, uniform weights, PCA or n-jet fit."""
    fits = {"pca": PCAFitter, "jet": lambda: JetFitter(order)}
    if method not in fits:
        raise ValueError(f"classic method must be 'pca' or 'jet', got {method!r}")
    return NormalEstimator(None, UniformWeighting(), NoSelection(), NoUpdate(), fits[method]())


@torch.no_grad()
def degenerate_points(points: np.ndarray, size: int) -> int:
    """How many points of a cloud (N, 3) have a neighbourhood of ``size`` points (the point and
    its nearest neighbours) that spans no plane: coincident or collinear points, whose normal no
    estimator can give (geometry.pca.degenerate)."""
    extractor = PatchExtractor(points)
    cloud = torch.from_numpy(extractor.points)
    return sum(int(degenerate(cloud[extractor.neighbors(extractor.spatial_order[start:start + CHUNK], size)[0]]).sum())
               for start in range(0, len(points), CHUNK))


@torch.no_grad()
def estimate_normals(points: np.ndarray, method: str = "jet", neighbors: int = 18, order: int = 2) -> np.ndarray:
    """Unoriented normals (N, 3) of every point of a cloud (N, 3).

    Each point's patch is the point and its `neighbors` nearest neighbours (CGAL's k), as in
    CGAL's jet_estimate_normals / pca_estimate_normals. The jet is fitted by the classic
    experiments' estimator in the patch's PCA frame, with the point at the origin. PCA needs no
    frame (the plane of a patch does not depend on it), so it is fitted to the neighbourhood as
    it lies: the normal of the experiments' PCA estimator, without computing the frame first.
    """
    extractor = PatchExtractor(points)
    cloud = torch.from_numpy(extractor.points)
    if method == "pca":
        def fit(idx: np.ndarray, dist: np.ndarray) -> torch.Tensor:
            return pca_normals(cloud[idx])  # about the patch mean, as CGAL's
    else:
        estimator = classic_estimator(method, order)

        def fit(idx: np.ndarray, dist: np.ndarray) -> torch.Tensor:
            patches = extractor.patches(idx, dist)
            return to_world(estimator(patches.points).normal, patches.rotation)

    normals = torch.empty_like(cloud)
    # Spatially consecutive points: their neighbourhoods overlap, so k-NN and gathers hit cache.
    for start in range(0, len(points), CHUNK):
        query = extractor.spatial_order[start : start + CHUNK]
        normals[query] = fit(*extractor.neighbors(query, neighbors + 1)).to(normals.dtype)
    return normals.numpy()
