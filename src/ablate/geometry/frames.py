"""Local frames: vectors of a patch's rotated frame back in world axes; rotations of quaternions."""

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


def quaternion_matrix(quaternion: torch.Tensor) -> torch.Tensor:
    """The rotation matrices (..., 3, 3) of unit quaternions (..., 4) (w, x, y, z), acting as
    ``matrix @ v`` (the layout of Lenssen et al.'s QuatToMat kernel)."""
    w, x, y, z = quaternion.unbind(-1)
    rows = (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y))
    return torch.stack(rows, -1).view(*quaternion.shape[:-1], 3, 3)
