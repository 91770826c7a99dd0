"""``ablate evaluate run=RUN_DIR data=pcpnet data.root=DIR`` (or ``normals_dir=DIR label=NAME``): a
trained run, or another method's results, on any benchmark (ablate.pipeline.evaluate)."""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from ablate.cli import guarded
from ablate.core.config import CONF_DIR

CONFIG = "evaluate"  # conf/evaluate.yaml


@hydra.main(config_path=str(CONF_DIR), config_name=CONFIG, version_base="1.3")
def task(cfg: DictConfig) -> None:
    from ablate.core.console import quiet_console
    from ablate.pipeline.evaluate import evaluate

    quiet_console()
    code = guarded(lambda: evaluate(cfg) and None)
    if code:
        sys.exit(code)


def main(argv: list[str]) -> int:
    task()
    return 0
