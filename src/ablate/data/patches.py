"""Local patches: the r nearest neighbours of query points, centred, scaled and PCA-rotated.

Convention (shared with the model and the evaluation)::

    points = ((cloud[neighbor_idx] - center[:, None]) / scale[:, None, None]) @ rotation

center is the query point, scale the largest distance of the r neighbours from it (so patches
have unit size), rotation the right-handed PCA frame of the patch (columns = axes, z = smallest
variance; PCA about the patch mean). The neighbours include the query point itself, first.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pykdtree.kdtree as pykdtree
import torch

from ablate.geometry.knn import morton_order, query_first
from ablate.geometry.pca import pca_frame


# Below this many queries, threads cost more than they save.
_PARALLEL_QUERIES = 512
# Up to this k, pykdtree answers k-NN queries faster than SciPy's cKDTree; beyond it its
# sorted-array neighbour list loses (bench/bench_geometry.py, 100k armadillo, 2 cores: every
# point at k = 19, 0.08 s against 0.11-0.13 s; 5,000 points at k = 512, 0.43 s against 0.15 s).
_SMALL_K = 64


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
    """Extracts patches of one cloud; its KD-trees are built once, on first use, and reused."""

    def __init__(self, points: np.ndarray):
        """points: (N, 3) the cloud."""
        self.points = np.ascontiguousarray(points, dtype=np.float64)
        # The point indices along a Morton curve: consecutive points are close in space, so a
        # chunk of this order is a compact region, and queries issued in it visit the same tree
        # nodes one after another. The trees hold the points in this order too, so that their
        # leaves are contiguous in memory (together 2x faster k-NN for a whole cloud).
        self.spatial_order = morton_order(self.points)
        self.spatial_rank = np.empty(len(self.points), dtype=np.int64)
        self.spatial_rank[self.spatial_order] = np.arange(len(self.points))
        self._sorted_points = self.points[self.spatial_order]

    @cached_property
    def _small_k_tree(self) -> pykdtree.KDTree:
        return pykdtree.KDTree(self._sorted_points)

    @cached_property
    def _tree(self):
        """SciPy's cKDTree, imported here: classic normals (small k) start 0.25 s sooner without it."""
        from scipy.spatial import cKDTree

        return cKDTree(self._sorted_points)

    def neighbors(self, query_idx: np.ndarray, r: int) -> tuple[np.ndarray, np.ndarray]:
        """Indices (Q, r) int64 of the ``r`` nearest neighbours of the points ``query_idx`` (Q,),
        each query point first, and their distances (Q, r), ascending."""
        n = len(self.points)
        if not 1 <= r <= n:
            raise ValueError(f"patch size r={r} must be between 1 and the cloud's N={n} points")
        query_idx = np.asarray(query_idx, dtype=np.int64).reshape(-1)
        dist, idx = self._knn(query_idx, r)
        return query_first(torch.from_numpy(idx), torch.from_numpy(query_idx)).numpy(), dist

    @cached_property
    def diagonal(self) -> float:
        """The length of the cloud's bounding-box diagonal (PCPNet's unit of patch radius)."""
        return float(np.linalg.norm(self.points.max(0) - self.points.min(0)))

    def within(self, query_idx: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
        """Every point within ``radius`` (distance <= radius) of each point ``query_idx`` (Q,), the
        query point included: their cloud indices (M,) int64, query by query in no set order
        within a query, and how many each query has (Q,) int64."""
        query_idx = np.asarray(query_idx, dtype=np.int64).reshape(-1)
        queries = self.points[query_idx]
        lists = self._tree.query_ball_point(queries, radius, workers=1 if len(queries) < _PARALLEL_QUERIES else -1)
        counts = np.fromiter((len(found) for found in lists), dtype=np.int64, count=len(lists))
        flat = np.fromiter((i for found in lists for i in found), dtype=np.int64, count=int(counts.sum()))
        return self.spatial_order[flat], counts

    def extract(self, query_idx: np.ndarray, r: int) -> Patches:
        """Patches of the ``r`` nearest neighbours of the points ``query_idx`` (Q,)."""
        idx, dist = self.neighbors(query_idx, r)
        return make_patches(torch.from_numpy(self.points), torch.from_numpy(idx), torch.from_numpy(dist))

    def _knn(self, query_idx: np.ndarray, r: int) -> tuple[np.ndarray, np.ndarray]:
        """Distances and cloud indices (Q, r) of the r nearest neighbours of each query point."""
        q = len(query_idx)
        ranks = self.spatial_rank[query_idx]
        in_order = bool((ranks[1:] >= ranks[:-1]).all())
        by_space = None if in_order else np.argsort(ranks, kind="stable")
        queries = self._sorted_points[ranks if in_order else ranks[by_space]]
        if r <= _SMALL_K:
            dist, i = self._small_k_tree.query(queries, k=r)
        else:
            dist, i = self._tree.query(queries, k=r, workers=1 if q < _PARALLEL_QUERIES else -1)
        dist, idx = dist.reshape(q, r), self.spatial_order[i.reshape(q, r).astype(np.int64, copy=False)]
        if in_order:
            return dist, idx
        unsorted_dist, unsorted_idx = np.empty_like(dist), np.empty_like(idx)
        unsorted_dist[by_space], unsorted_idx[by_space] = dist, idx
        return unsorted_dist, unsorted_idx


def make_patches(cloud: torch.Tensor, idx: torch.Tensor, dist: torch.Tensor) -> Patches:
    """Patches of a cloud (N, 3) float64 from neighbour lists idx (Q, r) int64, each query first,
    and their ascending distances (Q, r) float64, on the cloud's device."""
    return neighbourhood_patches(cloud[idx], idx, dist)


def neighbourhood_patches(neighbourhoods: torch.Tensor, idx: torch.Tensor, dist: torch.Tensor) -> Patches:
    """Patches of neighbourhoods (Q, r, 3) float64 (``cloud[idx]``, each query point first; rows
    may come from different clouds), their indices idx (Q, r) into their clouds and ascending
    distances (Q, r) float64. Each patch is computed alone: a batch of several clouds is made in
    one call, and gives in every bit what one call per cloud gives."""
    # Distances come sorted: the last one is the patch radius.
    return local_patches(neighbourhoods, idx, dist[:, -1])


def local_patches(neighbourhoods: torch.Tensor, idx: torch.Tensor, scale: torch.Tensor,
                  weights: torch.Tensor | None = None, pca: bool = True) -> Patches:
    """Patches of neighbourhoods (Q, r, 3) float64 (each query point first) and their indices
    idx (Q, r), the offsets from the query divided by scale (Q,) float64 (a zero scale counts as
    1), in the PCA frame of the rows weighted by weights (Q, r) (None: all rows alike; ball
    patches give their padding weight 0), or with pca False in the cloud's own axes (rotation I)."""
    center = neighbourhoods[:, 0]
    scale = torch.where(scale > 0, scale, 1.0)  # a patch of coincident points stays at the origin
    unit = (neighbourhoods - center[:, None]) / scale[:, None, None]  # (Q, r, 3)
    if pca:
        rotation = pca_frame(unit, weights)  # float64, PCA about the (weighted) patch mean
        local = unit @ rotation
    else:
        rotation = torch.eye(3, dtype=unit.dtype, device=unit.device).expand(len(unit), 3, 3)
        local = unit
    return Patches(points=local.float(), rotation=rotation.float(), center=center.float(), scale=scale.float(),
                   neighbor_idx=idx)
