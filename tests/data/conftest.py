"""Shared fixtures of the data tests: a tiny procedural benchmark built once per session."""

from __future__ import annotations

import pytest

from ablate.data.benchmark import build_benchmark
from ablate.data.shapes import PROCEDURAL

TINY = {
    "train": ["box", "torus"],
    "test": ["octahedron", "ellipsoid"],
    "analytic": ["sphere_analytic"],
    "validation": ["octahedron"],
    "n_points": 2000,
    "n_eval": 50,
    "seed": 7,
}


def build_tiny(root):
    shapes = {n: PROCEDURAL[n]() for n in TINY["train"] + TINY["test"]}
    return build_benchmark(root, shapes, progress=False, **TINY)


@pytest.fixture(scope="session")
def tiny_params() -> dict:
    """Build parameters of the tiny benchmark (a copy)."""
    return {k: list(v) if isinstance(v, list) else v for k, v in TINY.items()}


@pytest.fixture(scope="session")
def tiny_builder():
    """build_tiny(root): build the tiny benchmark into root; returns root."""
    return build_tiny


@pytest.fixture(scope="session")
def tiny_benchmark(tmp_path_factory):
    """Root of a tiny built benchmark (2 train, 2 test + 1 analytic shapes, 2,000 points)."""
    return build_tiny(tmp_path_factory.mktemp("tiny_benchmark"))
