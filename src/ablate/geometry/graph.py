"""Fixed-k neighbourhood graphs inside point patches and the features of their edges.

A graph here is dense: ``index`` (B, N, K) lists, for each of a patch's N points, the K patch
points of its neighbourhood, the point itself first. An edge (i, j) runs from the point i to its
neighbour j, with offset p_j − p_i.
"""

from __future__ import annotations

import torch

# Two vectors whose norms multiply to less than this have no angle: its cosine counts as 0.
_NO_ANGLE = 1e-8


def knn_graph(points: torch.Tensor, k: int) -> torch.Tensor:
    """Indices (B, N, k + 1) int64 of each point of points (B, N, 3) and its k nearest other
    points in its patch, the point first, the others by ascending distance (so the first m + 1
    columns are the m-nearest graph, for any m <= k); no gradient. Needs k + 1 <= N."""
    if k + 1 > points.shape[1]:
        raise ValueError(f"a {k}-nearest graph needs at least {k + 1} points in a patch, got {points.shape[1]}")
    with torch.no_grad():
        distance = torch.cdist(points.double(), points.double())
        distance.diagonal(dim1=1, dim2=2).fill_(-1.0)  # the point itself first, even among duplicates
        return distance.topk(k + 1, dim=-1, largest=False, sorted=True).indices


def gather_neighbours(values: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """Each point's neighbours' values (B, N, K, C) from values (B, N, C) and index (B, N, K)."""
    batch = torch.arange(values.shape[0], device=values.device).view(-1, 1, 1)
    return values[batch, index]


def edge_offsets(points: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """Offsets p_j − p_i (B, N, K, 3) of every edge of the graph index (B, N, K) on points (B, N, 3)."""
    return gather_neighbours(points, index) - points.unsqueeze(2)


def rms_edge_length(offsets: torch.Tensor) -> torch.Tensor:
    """The root mean square length (B,) of the edges (B, N, K, 3) of each patch's graph, its
    self-loops (zero offsets) counted as Lenssen et al.'s 16-NN statistic counts them."""
    return offsets.square().sum(-1).mean((1, 2)).sqrt()


def _cosine(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """cos ∠(a, b) (...) of vectors (..., 3), 0 where |a||b| < 1e-8 (a self-loop's zero offset)."""
    norms = a.norm(dim=-1) * b.norm(dim=-1)
    defined = norms >= _NO_ANGLE
    return torch.where(defined, (a * b).sum(-1) / torch.where(defined, norms, 1.0), 0.0)


def point_pair_features(offsets: torch.Tensor, normal_i: torch.Tensor, normal_j: torch.Tensor,
                        scale: torch.Tensor) -> torch.Tensor:
    """Point-pair features (..., 4) of edges with offsets d = p_j − p_i (..., 3) and the normals
    n_i, n_j (..., 3) of their ends (signed, as given): cos ∠(n_i, d), cos ∠(n_j, d),
    cos ∠(n_i, n_j) and |d|·scale, scale broadcasting against (...). A cosine with a zero vector
    is 0."""
    return torch.stack([_cosine(normal_i, offsets), _cosine(normal_j, offsets), _cosine(normal_i, normal_j),
                        offsets.norm(dim=-1) * scale], dim=-1)


def reach(index: torch.Tensor, steps: int) -> list[torch.Tensor]:
    """The nodes within each number of hops of point 0 in the graph index (B, N, K): masks
    (B, N) bool, the t-th for steps − t hops, so the last is point 0 alone and each is the
    neighbourhoods of the next (what a step on the next's nodes reads, with a self-loop first
    in each row)."""
    b, n, k = index.shape
    mask = torch.zeros(b, n, dtype=torch.bool, device=index.device)
    mask[:, 0] = True
    masks = [mask]
    for _ in range(steps):
        count = torch.zeros(b, n, device=index.device)
        count.scatter_add_(1, index.flatten(1), masks[-1].unsqueeze(-1).expand(b, n, k).flatten(1).float())
        masks.append(count > 0)
    return masks[::-1]
