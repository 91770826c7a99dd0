"""Neighbour search in batched tensors: the r nearest neighbours of query points by exact
distances on the cloud's device, and a Morton order that keeps nearby points together."""

from __future__ import annotations

import numpy as np
import torch

# Distances held at once by nearest_neighbors: 2^25 float64 values, 256 MiB.
_DISTANCE_BLOCK = 2**25


def nearest_neighbors(cloud: torch.Tensor, query_idx: torch.Tensor, r: int) -> tuple[torch.Tensor, torch.Tensor]:
    """The r nearest neighbours of the points query_idx (Q,) of cloud (N, 3), by exact pairwise
    distances and top-k on the cloud's device (the KD-tree's answer, up to the order of ties):
    indices (Q, r) int64, each query point first, and distances (Q, r), ascending."""
    n = len(cloud)
    if not 1 <= r <= n:
        raise ValueError(f"patch size r={r} must be between 1 and the cloud's N={n} points")
    step = max(1, _DISTANCE_BLOCK // n)
    dists, idxs = [], []
    for start in range(0, len(query_idx), step):
        # Not the matrix-product form: its cancellation error would reorder near ties.
        d = torch.cdist(cloud[query_idx[start : start + step]], cloud, compute_mode="donot_use_mm_for_euclid_dist")
        dist, idx = d.topk(r, dim=1, largest=False, sorted=True)
        dists.append(dist)
        idxs.append(idx)
    return query_first(torch.cat(idxs), query_idx), torch.cat(dists)


def query_first(idx: torch.Tensor, query_idx: torch.Tensor) -> torch.Tensor:
    """Put each query point in column 0 of its neighbour row (Q, r).

    A k-NN search orders points at distance 0 arbitrarily, so a duplicate of the query may come
    first: swap the query into place, or (if duplicates crowd it out of the row) let it replace
    the first entry, which is then also at distance 0.
    """
    if bool((idx[:, 0] == query_idx).all()):
        return idx
    rows = torch.arange(len(idx), device=idx.device)
    hit = idx == query_idx[:, None]
    pos = torch.where(hit.any(dim=1), hit.int().argmax(dim=1), 0)
    idx = idx.clone()
    idx[rows, pos] = idx[rows, 0]
    idx[rows, 0] = query_idx
    return idx


def morton_order(points: np.ndarray) -> np.ndarray:
    """Indices (N,) that sort points (N, 3) along a Morton (Z-order) curve of their bounding cube,
    at 2^21 cells per side."""
    low = points.min(axis=0)
    extent = float((points.max(axis=0) - low).max())
    cells = ((points - low) * ((2**21 - 1) / extent if extent > 0 else 0.0)).astype(np.uint64)
    one, two = np.uint64(1), np.uint64(2)
    code = _spread_bits(cells[:, 0]) | _spread_bits(cells[:, 1]) << one | _spread_bits(cells[:, 2]) << two
    return np.argsort(code)  # not stable: ties are points in one cell, in no particular order


def _spread_bits(v: np.ndarray) -> np.ndarray:
    """The 21 low bits of each uint64 in v (N,), two zero bits inserted after each."""
    for shift, mask in ((32, 0x1F00000000FFFF), (16, 0x1F0000FF0000FF), (8, 0x100F00F00F00F00F),
                        (4, 0x10C30C30C30C30C3), (2, 0x1249249249249249)):
        v = (v | v << np.uint64(shift)) & np.uint64(mask)
    return v
