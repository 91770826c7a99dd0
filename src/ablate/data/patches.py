"""Local patches: the r nearest neighbours of query points, centred, scaled and PCA-rotated.

Convention (shared with the model and the evaluation)::

    points = ((cloud[neighbor_idx] - center[:, None]) / scale[:, None, None]) @ rotation

center is the query point, scale the largest distance of the r neighbours from it (so patches
have unit size), rotation the right-handed PCA frame of the patch (columns = axes, z = smallest
variance; PCA about the patch mean). The neighbours include the query point itself, first.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from scipy.spatial import cKDTree

from ablate.geometry.pca import pca_frame


_PARALLEL_QUERIES = 512


@dataclass
class Patches:
    """A batch of Q patches of r points.

    points: (Q, r, 3) float32 neighbours in the local frame; rotation: (Q, 3, 3) float32;
    center: (Q, 3) float32 query points; scale: (Q,) float32; neighbor_idx: (Q, r) int64
    indices into the cloud, neighbor_idx[:, 0] being the query point.
    """

    points: torch.Tensor
    rotation: torch.Tensor
    center: torch.Tensor
    scale: torch.Tensor
    neighbor_idx: torch.Tensor


class PatchExtractor:
    """Extracts patches of one cloud; the KD-tree is built once and reused."""

    def __init__(self, points: np.ndarray):
        """points: (N, 3) the cloud."""
        self.points = np.ascontiguousarray(points, dtype=np.float64)
        self.tree = cKDTree(self.points)
        # Each point's position in the tree's leaf order: queries issued in that order visit the
        # same nodes one after another (about 20% faster for a whole cloud).
        self.leaf_rank = np.empty(len(self.points), dtype=np.int64)
        self.leaf_rank[self.tree.indices] = np.arange(len(self.points))

    def extract(self, query_idx: np.ndarray, r: int) -> Patches:
        """Patches of the ``r`` nearest neighbours of the points ``query_idx`` (Q,)."""
        n = len(self.points)
        if not 1 <= r <= n:
            raise ValueError(f"patch size r={r} must be between 1 and the cloud's N={n} points")
        query_idx = np.asarray(query_idx, dtype=np.int64).reshape(-1)
        center = self.points[query_idx]
        dist, idx = self._knn(query_idx, r)
        idx = _query_first(idx, query_idx)
        # Distances come sorted: the last one is the patch radius.
        scale = dist[:, -1]
        scale = np.where(scale > 0, scale, 1.0)  # a patch of coincident points stays at the origin
        offsets = self.points[idx] - center[:, None]  # (Q, r, 3)
        unit = torch.from_numpy(offsets / scale[:, None, None])
        rotation = pca_frame(unit)  # float64, PCA about the patch mean
        local = unit @ rotation
        return Patches(
            points=local.float(),
            rotation=rotation.float(),
            center=torch.from_numpy(center).float(),
            scale=torch.from_numpy(scale).float(),
            neighbor_idx=torch.from_numpy(idx),
        )

    def _knn(self, query_idx: np.ndarray, r: int) -> tuple[np.ndarray, np.ndarray]:
        """Distances and indices (Q, r) of the r nearest neighbours of each query point."""
        if len(query_idx) < _PARALLEL_QUERIES:
            # Threads and reordering pay off only for many queries; for a few they cost more.
            dist, idx = self.tree.query(self.points[query_idx], k=r, workers=1)
        else:
            order = np.argsort(self.leaf_rank[query_idx], kind="stable")
            d, i = self.tree.query(self.points[query_idx[order]], k=r, workers=-1)
            dist, idx = np.empty_like(d), np.empty_like(i)
            dist[order], idx[order] = d, i
        q = len(query_idx)
        return dist.reshape(q, r), idx.reshape(q, r).astype(np.int64)


def _query_first(idx: np.ndarray, query_idx: np.ndarray) -> np.ndarray:
    """Put each query point in column 0 of its neighbour row (Q, r).

    The KD-tree orders points at distance 0 arbitrarily, so a duplicate of the query may come
    first: swap the query into place, or (if duplicates crowd it out of the row) let it replace
    the first entry, which is then also at distance 0.
    """
    rows = np.arange(len(idx))
    hit = idx == query_idx[:, None]
    pos = np.where(hit.any(axis=1), hit.argmax(axis=1), 0)
    idx[rows, pos] = idx[rows, 0]
    idx[rows, 0] = query_idx
    return idx


def to_world(local: torch.Tensor, rotation: torch.Tensor) -> torch.Tensor:
    """Undo the patch rotation: ``local @ rotation^T``.

    local: (Q, 3) or (Q, K, 3) vectors in the local frame; rotation: (Q, 3, 3).
    Returns the same shape in world axes (not translated or rescaled: for directions).
    """
    rt = rotation.transpose(-1, -2)
    if local.dim() == 2:
        return (local.unsqueeze(1) @ rt).squeeze(1)
    return local @ rt
