"""Fixtures for the end-to-end tests: small procedural benchmarks built once per session."""

from __future__ import annotations

from pathlib import Path

import pytest

from support import build_procedural


@pytest.fixture(scope="session")
def procedural_root(tmp_path_factory) -> Path:
    """The built-in default benchmark at its default size."""
    return build_procedural(f"data.root={tmp_path_factory.mktemp('procedural')}")


@pytest.fixture(scope="session")
def small_data(tmp_path_factory) -> list[str]:
    """Overrides selecting a smaller procedural benchmark (4,000 points, 100 .pidx), built once."""
    overrides = [f"data.root={tmp_path_factory.mktemp('small')}", "data.n_points=4000", "data.n_eval=100"]
    build_procedural(*overrides)
    return overrides
