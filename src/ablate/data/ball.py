"""Ball patches, PCPNet's (paulguerrero/pcpnet, dataset.py): the points within a radius of the
query point, the radius a fraction of the cloud's bounding-box diagonal, at most r of them (a
random subset where the ball holds more), zero-padded to r rows.

Convention (the k-NN patches' of data/patches.py, with the radius as the scale, as PCPNet
divides by it)::

    points = ((cloud[idx] - center) / radius) @ rotation

idx (Q, r): the query point first, then the other points of its ball in random order, then the
query point again in every padding row, which so lies at the origin: the zeros PCPNet pads
with and feeds its network as they are. rotation: the identity (PCPNet's default, no PCA), or
with ``pca`` the PCA frame of the ball's points alone (the padding weighs 0), about their mean.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import torch

from ablate.core.config import ConfigError
from ablate.data.patches import PatchExtractor, Patches, local_patches


@dataclass(frozen=True)
class BallPatches:
    """radius: the ball's radius as a fraction of each cloud's bounding-box diagonal (PCPNet's
    single-scale model: 0.05); pca: rotate each patch into its PCA frame (PCPNet: off)."""

    radius: float = 0.05
    pca: bool = False

    @classmethod
    def from_config(cls, value: Mapping | None, key: str = "datamodule.ball") -> BallPatches | None:
        """The settings of ``value`` (a mapping with radius and pca), None for None (k-NN
        patches), a ConfigError naming ``key`` for anything else."""
        if value is None:
            return None
        expected = "null (k-NN patches) or {radius: FRACTION of the bounding-box diagonal, pca: true|false}"
        if not isinstance(value, Mapping) or set(value) - {"radius", "pca"}:
            raise ConfigError(f"{key}={value!r}: expected {expected}")
        radius, pca = value.get("radius", cls.radius), value.get("pca", cls.pca)
        if isinstance(radius, bool) or not isinstance(radius, (int, float)) or not radius > 0:
            raise ConfigError(f"{key}.radius={radius!r}: expected a number > 0 (a fraction of the bounding-box diagonal)")
        if not isinstance(pca, bool):
            raise ConfigError(f"{key}.pca={pca!r}: expected true (patches in their PCA frame) or false (PCPNet's: none)")
        return cls(float(radius), pca)

    def neighbours(self, extractor: PatchExtractor, query_idx: np.ndarray, r: int,
                   rng: np.random.Generator) -> tuple[np.ndarray, float]:
        """(idx (Q, r) int64 as the module docstring orders them, the absolute radius) of the balls
        about the points query_idx (Q,) of the extractor's cloud; rng draws the subsets."""
        query_idx = np.asarray(query_idx, dtype=np.int64).reshape(-1)
        radius = self.radius * extractor.diagonal
        found, counts = extractor.within(query_idx, radius)
        owner = np.repeat(np.arange(len(query_idx)), counts)
        others = found != query_idx[owner]  # the query point goes first, whatever the draw
        found, owner = found[others], owner[others]
        # A random order within each ball; its first r - 1 points are a uniform random subset.
        order = np.lexsort((rng.random(len(found)), owner))
        found, owner = found[order], owner[order]
        starts = np.searchsorted(owner, np.arange(len(query_idx)))
        rank = np.arange(len(found)) - starts[owner]
        kept = rank < r - 1
        idx = np.repeat(query_idx[:, None], r, axis=1)
        idx[owner[kept], 1 + rank[kept]] = found[kept]
        return idx, radius

    def patches(self, neighbourhoods: torch.Tensor, idx: torch.Tensor, radius: torch.Tensor) -> Patches:
        """Patches of neighbourhoods (Q, r, 3) float64 (``cloud[idx]``, idx (Q, r) from
        :meth:`neighbours`) with their radii (Q,) float64."""
        return local_patches(neighbourhoods, idx, radius, weights=padding_mask(idx).double(), pca=self.pca)


def padding_mask(idx: torch.Tensor) -> torch.Tensor:
    """(Q, r) bool, True on the rows of idx (Q, r) that are ball points (the query point's first
    row included), False on the padding (the query point repeated)."""
    mask = idx != idx[:, :1]
    mask[:, 0] = True
    return mask
