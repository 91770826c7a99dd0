"""``ablate predict run=RUN_DIR input=FILE output=FILE`` (or ``method=pca|jet``): a normal for every
point of a cloud (ablate.pipeline.predict)."""

from __future__ import annotations

import logging
import sys
import time
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from ablate.cli import guarded
from ablate.core.config import CONF_DIR

CONFIG = "predict"  # conf/predict.yaml

log = logging.getLogger("ablate.pipeline.predict")


@hydra.main(config_path=str(CONF_DIR), config_name=CONFIG, version_base="1.3")
def task(cfg: DictConfig) -> None:
    from ablate.core.console import quiet_console
    from ablate.data.clouds import write_normals
    from ablate.pipeline.predict import predict

    quiet_console()
    start = time.perf_counter()

    def body() -> None:
        points, normals, source = predict(cfg)
        write_normals(Path(cfg.output), points, normals, overwrite=cfg.overwrite)
        log.info("%d normals from %s -> %s (%.1f s)", len(points), source, cfg.output, time.perf_counter() - start)

    output = OmegaConf.select(cfg, "output", throw_on_missing=False)
    code = guarded(body, interrupted=f"interrupted: {output} was not written")
    if code:
        sys.exit(code)


def main(argv: list[str]) -> int:
    task()
    return 0
