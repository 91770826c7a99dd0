"""Helpers shared by the test folders (on sys.path via pytest's `pythonpath`)."""

from __future__ import annotations

from pathlib import Path

from hydra import compose, initialize_config_dir

from ablate.config import register_resolvers

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"  # the read-only material beside the checkout (paper, data)


def compose_config(overrides: list[str]):
    """The composed config of `python -m ablate OVERRIDES`."""
    register_resolvers()
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        return compose("config", overrides=overrides)


def build_procedural(*overrides: str) -> Path:
    """Build (once) the procedural benchmark the data overrides describe; returns its root."""
    from ablate.data.benchmark import ensure_benchmark

    return ensure_benchmark(compose_config(["data.progress=false", *overrides]).data)
