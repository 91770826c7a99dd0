"""Mixed precision (``+trainer.precision=bf16-mixed``): under autocast the networks' layers run
in bfloat16 or float16, but geometry does not. Rotations and their application, the point
update's neighbour search and offsets, weights, the fit and the loss run in float32 (the jet
solve in float64, geometry/jet.py), because an 8-bit mantissa moves a patch point by ~0.4% of
the patch radius and ties the top-k weights."""

from __future__ import annotations

import torch


def full_precision(like: torch.Tensor) -> torch.autocast:
    """A context with autocast off on ``like``'s device (a no-op where autocast is not on)."""
    return torch.autocast(like.device.type, enabled=False)
