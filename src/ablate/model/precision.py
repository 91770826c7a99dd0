"""Mixed precision (``+trainer.precision=bf16-mixed``; ``precision=bf16`` in ``ablate predict`` and
``ablate evaluate``): under autocast the networks' layers run in bfloat16 or float16, but geometry
does not. Rotations and their application, the point update's neighbour search and offsets,
weights, the fit and the loss run in float32 (the jet solve in float64, geometry/jet.py), because
an 8-bit mantissa moves a patch point by ~0.4% of the patch radius and ties the top-k weights."""

from __future__ import annotations

import contextlib
import logging

import torch
from omegaconf import DictConfig

from ablate.core.config import one_of

log = logging.getLogger("ablate.model.precision")

# Inference precisions, "32" (float32, the default) or "bf16" (the networks under bfloat16 autocast),
# and Lightning's name of each: a Trainer at "bf16-mixed" enters the same autocast around each step.
INFERENCE_PRECISIONS = {"32": "32-true", "bf16": "bf16-mixed"}


def full_precision(like: torch.Tensor) -> torch.autocast:
    """A context with autocast off on ``like``'s device (a no-op where autocast is not on)."""
    return torch.autocast(like.device.type, enabled=False)


def inference_precision(cfg: DictConfig) -> str:
    """``cfg.precision`` as one of INFERENCE_PRECISIONS (Hydra reads ``precision=32`` as the
    integer 32), or a ConfigError naming the key."""
    return one_of("precision", str(cfg.get("precision", "32")), tuple(INFERENCE_PRECISIONS))


def networks_in(precision: str) -> contextlib.AbstractContextManager:
    """The context a CPU inference runs in at ``precision``: bfloat16 autocast for "bf16"; for
    "32" none at all, so the default computes bit for bit what it did before the setting existed.
    Autocast is per thread: enter it in the thread that runs the estimator, around the estimator
    only (patches and frames are geometry)."""
    return torch.autocast("cpu", dtype=torch.bfloat16) if precision == "bf16" else contextlib.nullcontext()


def native_bf16() -> bool:
    """Whether this CPU multiplies bfloat16 in hardware (AVX512-BF16, or AMX's tiles), by torch's
    own check. Elsewhere oneDNN and torch emulate bfloat16 with float32 instructions and conversions."""
    return torch.cpu._is_avx512_bf16_supported() or torch.cpu._is_amx_tile_supported()


# bench/bench_precision.py on the AMD VM (AVX2, no AVX512-BF16 or AMX), 2026-12-22: the shipped model's
# predict on the official 100k armadillo, bf16 against float32 (README, Speed).
EMULATED_BF16 = "7.0x slower than float32, its normals 0.016° (median) and 2.8° (99th percentile) from float32's"


def warn_where_emulated(key: str) -> None:
    """One warning line when ``key`` puts the networks in bfloat16 on a CPU without bfloat16 units.
    A warning, not a refusal: the computation is well defined and has its own identity, so a
    config (or a recorded bf16 run) means the same on every machine, and the bf16 path stays
    testable on CPUs without the units."""
    if not native_bf16():
        log.warning("%s: this CPU has no bfloat16 units (AVX512-BF16 or AMX), so torch emulates them: measured %s "
                    "(the shipped model on 100k points; README, Speed); float32 is the default", key, EMULATED_BF16)
