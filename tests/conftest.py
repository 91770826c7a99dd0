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


@pytest.fixture(scope="session")
def tiny_data(tmp_path_factory) -> list[str]:
    """Overrides selecting a tiny procedural benchmark (2 training shapes, 1 test shape and the
    analytic sphere; 3,000 points, 50 .pidx), built once: for tests that run many processes."""
    overrides = [f"data.root={tmp_path_factory.mktemp('tiny')}", "data.n_points=3000", "data.n_eval=50",
                 "data.train=[box,torus]", "data.test=[octahedron]", "data.analytic=[sphere_analytic]",
                 "data.validation=[octahedron]"]
    build_procedural(*overrides)
    return overrides
