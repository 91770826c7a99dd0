"""Classic PCA / Jet normals for a whole cloud, as the classic experiments (`+experiment=pca` /
`+experiment=jet`) compute them, without the run machinery."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch

from ablate.data.patches import PatchExtractor, neighbourhood_patches
from ablate.geometry.frames import to_world
from ablate.geometry.jet import check_order, fit_jet
from ablate.geometry.pca import CHUNK, degenerate, pca_normals
from ablate.model.estimator import NormalEstimator
from ablate.model.fit import JetFitter, PCAFitter
from ablate.model.selection import NoSelection
from ablate.model.update import NoUpdate
from ablate.model.weighting import UniformWeighting


CLASSIC_METHODS = ("pca", "jet")


def check_method(method: str) -> str:
    """``method`` if it is a classic method ('pca' or 'jet'), else ValueError."""
    if method not in CLASSIC_METHODS:
        raise ValueError(f"classic method must be 'pca' or 'jet', got {method!r}")
    return method


def classic_estimator(method: str, order: int = 2) -> NormalEstimator:
    """The estimator of the classic experiments: no backbone, uniform weights, PCA or n-jet fit."""
    fit = PCAFitter() if check_method(method) == "pca" else JetFitter(order)
    return NormalEstimator(None, UniformWeighting(), NoSelection(), NoUpdate(), fit)


class CloudNormals(NamedTuple):
    """Unoriented normals (N, 3) of every point of a cloud, and how many of its points have a
    neighbourhood that spans no plane (coincident or collinear points, geometry.pca.degenerate):
    their normals are arbitrary, and no estimator can give one."""

    normals: np.ndarray
    degenerate: int


@torch.no_grad()
def estimate_normals(points: np.ndarray, method: str = "jet", neighbors: int = 18, order: int = 2) -> CloudNormals:
    """The :class:`CloudNormals` of a cloud (N, 3).

    Each point's patch is the point and its `neighbors` nearest neighbours (CGAL's k), as in
    CGAL's jet_estimate_normals / pca_estimate_normals. The jet is the classic experiments'
    estimator's (uniform weights, no selection, no update), fitted in the patch's PCA frame with
    the point at the origin; called as its fit_jet, without the per-point normals only a loss
    uses: the same normals in every bit (tests/pipeline/test_classic.py), about 0.1 s sooner per 100k points.
    PCA needs no frame (the plane of a patch does not depend on it), so it is fitted to the
    neighbourhood as it lies: the normal of the experiments' PCA estimator, without computing
    the frame first.
    """
    extractor = PatchExtractor(points)
    cloud = torch.from_numpy(extractor.points)
    if check_method(method) == "pca":
        def fit(neighbourhoods: torch.Tensor, idx: np.ndarray, dist: np.ndarray) -> torch.Tensor:
            return pca_normals(neighbourhoods)  # about the patch mean, as CGAL's
    else:
        order = check_order(order)

        def fit(neighbourhoods: torch.Tensor, idx: np.ndarray, dist: np.ndarray) -> torch.Tensor:
            patches = neighbourhood_patches(neighbourhoods, torch.from_numpy(idx), torch.from_numpy(dist))
            return to_world(fit_jet(patches.points, None, order, point_normals=False).normal, patches.rotation)

    normals, spanning_no_plane = torch.empty_like(cloud), 0
    # Spatially consecutive points: their neighbourhoods overlap, so k-NN and gathers hit cache.
    for start in range(0, len(points), CHUNK):
        query = extractor.spatial_order[start : start + CHUNK]
        idx, dist = extractor.neighbors(query, neighbors + 1)
        neighbourhoods = cloud[idx]  # (C, k + 1, 3), gathered once for the fit and the degeneracy count
        normals[query] = fit(neighbourhoods, idx, dist).to(normals.dtype)
        spanning_no_plane += int(degenerate(neighbourhoods).sum())
    return CloudNormals(normals.numpy(), spanning_no_plane)
