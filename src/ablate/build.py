"""Build (or check) the benchmark folder of a data config.

    python -m ablate.build data=meshes data.mesh_dir=DIR data.root=OUT

Config errors print one line on stderr and exit with code 2.
"""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from ablate.data.benchmark import BenchmarkConfigError, ensure_benchmark
from ablate.data.meshes import MeshFormatError
from ablate.data.pcpnet import PCPNetFormatError


@hydra.main(config_path="../../conf", config_name="build", version_base="1.3")
def main(cfg: DictConfig) -> None:
    try:
        root = ensure_benchmark(cfg.data)
    except (BenchmarkConfigError, MeshFormatError, PCPNetFormatError) as err:
        print(f"ablate.build: {err}", file=sys.stderr)
        sys.exit(2)
    print(f"benchmark {cfg.data.name}: {root.resolve()}")


if __name__ == "__main__":
    main()
