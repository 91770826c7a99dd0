"""`python -m ablate [+experiment=NAME] [key=value ...]`: run one experiment into its
run folder; `python -m ablate -m +table=NAME` sweeps a table's runs (see README)."""

from __future__ import annotations

import logging
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from ablate.config import register_resolvers

register_resolvers()
log = logging.getLogger("ablate")


@hydra.main(config_path="../../conf", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    from ablate.experiment import run_experiment  # heavy imports after Hydra parsed the command line

    # The `lightning` package gives its logger a console handler of its own, and the logger also
    # propagates to Hydra's handlers (console and the run's log file): each line would show twice.
    lightning_log = logging.getLogger("lightning")
    for handler in list(lightning_log.handlers):
        lightning_log.removeHandler(handler)
    hydra_cfg = HydraConfig.get()
    run_dir = Path(hydra_cfg.runtime.output_dir)
    # What Hydra writes to .hydra/ itself (hydra.output_subdir is null): written by the runner
    # only once the folder is known to be this run's, so a refused run changes nothing in it.
    launch_files = {
        "config.yaml": OmegaConf.to_yaml(cfg),
        "overrides.yaml": OmegaConf.to_yaml(hydra_cfg.overrides.task),
        "hydra.yaml": OmegaConf.to_yaml(OmegaConf.create({"hydra": hydra_cfg})),
    }
    try:
        run_experiment(cfg, run_dir, dict(hydra_cfg.runtime.choices), launch_files)
    except Exception as error:  # noqa: BLE001 - the run folder holds the traceback (error.txt)
        if hydra_cfg.mode == RunMode.MULTIRUN:
            # One failed job must not stop the sweep: it is recorded and reported.
            log.error("run %s failed: %s", run_dir, error)
            return
        print(f"error: {error}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
