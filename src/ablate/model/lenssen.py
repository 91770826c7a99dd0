"""Lenssen et al. 2020, "Deep Iterative Surface Normal Estimation", as released
(nnaisense/deep-iterative-surface-normal-estimation): a graph network re-weights each point's
k-neighbourhood from the current normals, and a weighted PCA plane gives the next normals.

The release runs on a whole cloud, each point a node of one k-NN graph. Here the graph is that of
the patch: each patch point is a node with its k nearest patch points, the release's fits run on
the nodes, and the fit returns the normal of the query (patch point 0). The query's own
neighbourhood is its cloud neighbourhood; those of points towards the patch's rim are cut off by
it, and reach the query through the neighbours' normals, one hop per fit (reports/notes.md,
"Lenssen et al. as released": every difference from the release).
"""

from __future__ import annotations

import torch
from torch import nn

from ablate.core.config import ConfigError
from ablate.geometry.frames import quaternion_matrix
from ablate.geometry.graph import edge_offsets, knn_graph, point_pair_features, reach, rms_edge_length
from ablate.geometry.pca import pca_normals, sym3eig_sign


def _mlp(inputs: int, hidden: int, outputs: int) -> nn.Sequential:
    """Linear-ReLU-Linear (indices 0 and 2 hold the weights, as in the release's state dicts)."""
    return nn.Sequential(nn.Linear(inputs, hidden), nn.ReLU(), nn.Linear(hidden, outputs))


def _on_edges(node: torch.Tensor, k: int) -> torch.Tensor:
    """A node's vector (M, C) on each of its k edges: (M, k, C)."""
    return node.unsqueeze(1).expand(-1, k, -1)


class GraphReweighting(nn.Module):
    """The release's GNNFixedK: three rounds of an edge MLP and a node MLP on the mean over the
    node's edges, then a kernel on the offsets rotated by a quaternion the last node MLP
    predicts, and a softmax over each neighbourhood. Layer names and sizes are the release's,
    so its state dicts load unchanged.

    forward: offsets (M, K, 3) of each node's K edges, scaled (0.2 / the RMS 16-NN distance);
    weights (M, K) the previous fit's; pair (M, K, 4) point_pair_features from the current
    normals; normals (M, 3) the nodes' current normals -> weights (M, K), each row summing to 1.
    """

    def __init__(self):
        super().__init__()
        self.layer1 = _mlp(8, 32, 16)     # edge: offset (3), weight (1), point-pair features (4)
        self.layerg = _mlp(19, 32, 8)     # node: mean of layer1 (16), its normal (3)
        self.layer2 = _mlp(24, 32, 16)    # edge (16), node (8)
        self.layerg2 = _mlp(16, 32, 8)
        self.layer3 = _mlp(24, 32, 16)
        self.layerg3 = _mlp(16, 32, 12)   # node: a quaternion (4), a feature (8)
        self.layer4 = _mlp(27, 64, 1)     # edge (16), node (8), rotated offset (3)

    def forward(self, offsets: torch.Tensor, weights: torch.Tensor, pair: torch.Tensor,
                normals: torch.Tensor) -> torch.Tensor:
        k = offsets.shape[1]
        x = self.layer1(torch.cat([offsets, weights.unsqueeze(-1), pair], -1))
        node = self.layerg(torch.cat([x.mean(1), normals], -1))
        x = self.layer2(torch.cat([x, _on_edges(node, k)], -1))
        node = self.layerg2(x.mean(1))
        x = self.layer3(torch.cat([x, _on_edges(node, k)], -1))
        node = self.layerg3(x.mean(1))
        quaternion = node[:, :4] / (node[:, :4].norm(dim=-1, keepdim=True) + 1e-8)
        rotated = offsets @ quaternion_matrix(quaternion).transpose(1, 2)  # R d for every edge d
        return self.layer4(torch.cat([x, _on_edges(node[:, 4:], k), rotated], -1)).squeeze(-1).softmax(-1)


def _integer(key: str, value, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        raise ConfigError(f"fit.{key}={value!r}: expected an integer >= {least}")
    return value


class LenssenFit(nn.Module):
    """The release's Algorithm 1 on the patch's k-NN graph (module docstring).

    Fit 0 is each node's unweighted PCA normal over its k + 1 points (itself and its k nearest),
    with weights 1/k; each later fit re-weights with GraphReweighting (``stepWeights``, the
    release's attribute: its stored files, keyed ``stepWeights.layer1.0.weight``, …, load into
    this module as they are), drops weights out with p = ``dropout`` in training, and takes each
    node's weighted PCA normal. Normals and weights are detached between fits, so each fit's loss
    trains the network alone. Normals carry torch_sym3eig's sign (sym3eig_sign), as the network's
    inputs did in the release. Edge offsets are scaled by ``offset_scale`` over the RMS length
    of the patch's ``scale_neighbors``-NN edges (self-loops counted). Training uses k_train and
    fits_train, evaluation k_test and fits_test.

    Only what reaches the query's last normal is computed: fit t on the nodes within
    fits − t hops of the query (geometry/graph.py reach), and in training with a gradient only
    on the query, whose normal is all the loss reads; the query's normals are those of computing
    every node (tests/model/test_lenssen.py).

    forward: points (B, N, 3), the query first; weights (B, N) not read (the release starts from
    unweighted PCA; with backbone none they are uniform) -> (normal (B, 3) the query's last,
    point_normals (B, N, 3) that normal broadcast, {"iterations": (B, fits, 3) the query's normal
    after each learned fit}).
    """

    def __init__(self, k_train: int = 48, k_test: int = 64, fits_train: int = 8, fits_test: int = 4,
                 dropout: float = 0.25, scale_neighbors: int = 16, offset_scale: float = 0.2):
        super().__init__()
        self.k_train, self.k_test = _integer("k_train", k_train, 2), _integer("k_test", k_test, 2)
        self.fits_train, self.fits_test = _integer("fits_train", fits_train, 1), _integer("fits_test", fits_test, 1)
        self.scale_neighbors = _integer("scale_neighbors", scale_neighbors, 1)
        if isinstance(dropout, bool) or not isinstance(dropout, (int, float)) or not 0 <= dropout < 1:
            raise ConfigError(f"fit.dropout={dropout!r}: expected a probability in [0, 1)")
        if isinstance(offset_scale, bool) or not isinstance(offset_scale, (int, float)) or offset_scale <= 0:
            raise ConfigError(f"fit.offset_scale={offset_scale!r}: expected a number > 0")
        self.offset_scale = float(offset_scale)
        self.stepWeights = GraphReweighting()  # noqa: N815 -- the release's name, its files' key prefix
        self.dropout = nn.Dropout(dropout)

    def forward(self, points: torch.Tensor,
                weights: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
        k, fits = (self.k_train, self.fits_train) if self.training else (self.k_test, self.fits_test)
        b, n, _ = points.shape
        graph = knn_graph(points, max(k, self.scale_neighbors))
        scale = self.offset_scale / rms_edge_length(edge_offsets(points, graph[..., :self.scale_neighbors + 1]))
        index = graph[..., :k + 1]
        flat = (index + n * torch.arange(b, device=points.device).view(-1, 1, 1)).flatten(0, 1)  # (B·N, K)
        offsets = edge_offsets(points, index).flatten(0, 1)  # (B·N, K, 3): one row per node
        node_scale = scale.repeat_interleave(n).unsqueeze(1)  # (B·N, 1)
        needed = [mask.flatten() for mask in reach(index, fits)]  # needed[t]: the nodes of fit t
        normals = offsets.new_zeros(b * n, 3)
        normals[needed[0]] = sym3eig_sign(pca_normals(offsets[needed[0]]))
        weights = offsets.new_full(offsets.shape[:2], 1.0 / k)
        query, is_query = [], torch.zeros_like(needed[0]).view(b, n)
        is_query[:, 0] = True
        is_query = is_query.flatten()
        for t in range(1, fits + 1):
            others = needed[t] & ~is_query  # none at the last fit, which only the query's normal leaves
            with torch.set_grad_enabled(torch.is_grad_enabled() and not self.training):
                other_normals, other_weights = self._fit(others, offsets, node_scale, flat, normals, weights)
            normal, weight = self._fit(is_query, offsets, node_scale, flat, normals, weights)
            query.append(normal)
            normals, weights = normals.detach().clone(), weights.detach().clone()  # fit t's, from fit t - 1's
            normals[others], weights[others] = other_normals, other_weights
            normals[is_query], weights[is_query] = normal.detach(), weight.detach()
        return query[-1], query[-1].unsqueeze(1).expand(-1, n, -1), {"iterations": torch.stack(query, 1)}

    def _fit(self, rows: torch.Tensor, offsets: torch.Tensor, node_scale: torch.Tensor, flat: torch.Tensor,
             normals: torch.Tensor, weights: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """One fit of the nodes rows (B·N,) bool from the previous fit's normals (B·N, 3) and
        weights (B·N, K), read detached -> their normals (R, 3) and weights (R, K)."""
        offsets, node_scale, normals, weights = offsets[rows], node_scale[rows], normals.detach(), weights.detach()
        pair = point_pair_features(offsets, normals[rows].unsqueeze(1), normals[flat[rows]], node_scale)
        new = self.dropout(self.stepWeights(offsets * node_scale.unsqueeze(-1), weights[rows], pair, normals[rows]))
        return sym3eig_sign(pca_normals(offsets, new)), new
