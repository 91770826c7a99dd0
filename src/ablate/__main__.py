"""`python -m ablate [+experiment=NAME] [key=value ...]`: run one experiment into its
run folder; `python -m ablate -m +table=NAME` sweeps a table's runs (see README)."""

from __future__ import annotations

import logging
import sys
import traceback
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from ablate import runs
from ablate.config import register_resolvers

register_resolvers()
log = logging.getLogger("ablate")


@hydra.main(config_path="../../conf", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    from ablate.experiment import run_experiment  # heavy imports after Hydra parsed the command line

    hydra_cfg = HydraConfig.get()
    run_dir = Path(hydra_cfg.runtime.output_dir)
    try:
        run_experiment(cfg, run_dir)
    except Exception as error:  # noqa: BLE001 - every failure is recorded in the run folder
        record_failure(run_dir, error)
        if hydra_cfg.mode == RunMode.MULTIRUN:
            # One failed job must not stop the sweep: it is recorded and reported.
            log.error("run %s failed: %s", run_dir, error)
            return
        print(f"error: {error}", file=sys.stderr)
        sys.exit(2)


def record_failure(run_dir: Path, error: Exception) -> None:
    summary = runs.read_summary(run_dir) or {}
    summary.update(status="failed", error=f"{type(error).__name__}: {error}", finished=runs.now())
    runs.atomic_write_json(run_dir / runs.SUMMARY, summary)
    runs.atomic_write_text(run_dir / "error.txt", traceback.format_exc())


if __name__ == "__main__":
    main()
