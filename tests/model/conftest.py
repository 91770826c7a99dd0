"""Shared fixtures for the model tests: small synthetic patches."""

from __future__ import annotations

import pytest
import torch


def quadric_patches(batch: int, n: int, seed: int = 0, noise: float = 0.0) -> torch.Tensor:
    """Patches (batch, n, 3) on z = a x² + b y² (+ noise): the normal at the origin is +z."""
    g = torch.Generator().manual_seed(seed)
    xy = torch.rand(batch, n, 2, generator=g) * 2 - 1
    ab = torch.rand(batch, 1, 2, generator=g) - 0.5
    z = (ab * xy.square()).sum(-1) + noise * torch.randn(batch, n, generator=g)
    return torch.cat([xy, z.unsqueeze(-1)], dim=-1)


def random_rotation(seed: int = 0, batch: int = 1) -> torch.Tensor:
    """Random rotations (batch, 3, 3) with det +1."""
    g = torch.Generator().manual_seed(seed)
    q, _ = torch.linalg.qr(torch.randn(batch, 3, 3, generator=g))
    return q * torch.linalg.det(q).sign().view(-1, 1, 1)


@pytest.fixture(autouse=True)
def _seed_and_one_thread():
    """Seeded, and single-threaded: the tensors are small, and on a shared machine
    oversubscribed threads slow these tests down many times over."""
    threads = torch.get_num_threads()
    torch.manual_seed(0)
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(name="quadric_patches")
def _quadric_patches():
    return quadric_patches


@pytest.fixture(name="random_rotation")
def _random_rotation():
    return random_rotation
