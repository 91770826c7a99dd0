"""Local frames: vectors of a patch's rotated frame back in world axes."""

from __future__ import annotations

import torch


def to_world(local: torch.Tensor, rotation: torch.Tensor) -> torch.Tensor:
    """Undo the patch rotation: ``local @ rotation^T``.

    local: (Q, 3) or (Q, K, 3) vectors in the local frame; rotation: (Q, 3, 3).
    Returns the same shape in world axes (not translated or rescaled: for directions).
    """
    rt = rotation.transpose(-1, -2)
    if local.dim() == 2:
        return (local.unsqueeze(1) @ rt).squeeze(1)
    return local @ rt
