"""DeepFitWeighting's evaluation path: a few patches at a time, every bit that of the whole batch."""

from __future__ import annotations

import pytest
import torch

import ablate.model.weighting as weighting
from ablate.model.weighting import DeepFitWeighting


@pytest.mark.parametrize("n", [256, 512])
@pytest.mark.parametrize("width, point_dim, global_dim", [(1.0, 64, 1024), (0.25, 16, 256)])
def test_evaluation_in_blocks_gives_the_bits_of_the_whole_batch(width, point_dim, global_dim, n, monkeypatch):
    """At the network's shapes (r = 256 and 512, widths 1 and 0.25) the head made two patches at a
    time gives each weight the bits of the one pass over the batch (the path with gradients)."""
    torch.manual_seed(0)
    head = DeepFitWeighting(point_dim, global_dim, width=width)
    for norm in [head.norm_in, *head.hidden.norms]:  # statistics other than the initial 0 and 1
        norm.running_mean.normal_(0, 0.1), norm.running_var.uniform_(0.5, 2), norm.weight.data.uniform_(-1, 1)
    head.eval()
    features, global_feature = torch.randn(7, n, point_dim).relu(), torch.randn(7, global_dim)
    whole = head(features, global_feature).detach()
    monkeypatch.setattr(weighting, "HEAD_BLOCK_BYTES", 2 * n * head.norm_in.num_features * 4)
    with torch.no_grad():
        blocked = head(features, global_feature)
    assert torch.equal(blocked, whole)
