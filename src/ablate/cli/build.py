"""``ablate build data=meshes data.mesh_dir=DIR data.root=OUT``: build (or check) the benchmark
folder of a data config and say where it is."""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from ablate.cli import guarded
from ablate.core.config import CONF_DIR

CONFIG = "build"  # conf/build.yaml


@hydra.main(config_path=str(CONF_DIR), config_name=CONFIG, version_base="1.3")
def task(cfg: DictConfig) -> None:
    from ablate.data.benchmark import ensure_benchmark

    def body() -> None:
        root = ensure_benchmark(cfg.data)
        print(f"benchmark {cfg.data.name}: {root.resolve()}")

    code = guarded(body)
    if code:
        sys.exit(code)


def main(argv: list[str]) -> int:
    task()
    return 0
