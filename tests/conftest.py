"""Fixtures for the end-to-end tests: configs composed from conf/ and small benchmarks."""

from __future__ import annotations

from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from ablate.config import register_resolvers

REPO = Path(__file__).resolve().parents[1]


def compose_config(overrides: list[str]):
    """The composed config of `python -m ablate OVERRIDES`."""
    register_resolvers()
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        return compose("config", overrides=overrides)


def build_procedural(*overrides: str) -> Path:
    from ablate.data.benchmark import ensure_benchmark

    return ensure_benchmark(compose_config(["data.progress=false", *overrides]).data)


@pytest.fixture(scope="session")
def procedural_root(tmp_path_factory) -> Path:
    """The built-in default benchmark at its default size, built once per session."""
    return build_procedural(f"data.root={tmp_path_factory.mktemp('procedural')}")


@pytest.fixture(scope="session")
def small_data(tmp_path_factory) -> list[str]:
    """Overrides selecting a smaller procedural benchmark (4,000 points, 100 .pidx), built once."""
    overrides = [f"data.root={tmp_path_factory.mktemp('small')}", "data.n_points=4000", "data.n_eval=100"]
    build_procedural(*overrides)
    return overrides
