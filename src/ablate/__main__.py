"""`python -m ablate [+experiment=NAME] [key=value ...]`: run one experiment into its
run folder; `python -m ablate -m +table=NAME` sweeps a table's runs (see README)."""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from ablate.config import CONF_DIR, register_resolvers
from ablate.console import quiet_console

register_resolvers()
log = logging.getLogger("ablate")


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> float:
    """Runs one experiment; returns its Average RMSE (degrees), what a Hydra sweeper such as
    Optuna minimises (NaN for a failed job of a multirun)."""
    from lightning.pytorch.utilities import rank_zero_only

    from ablate import runs
    from ablate.experiment import run_experiment  # heavy imports after Hydra parsed the command line

    quiet_console()
    hydra_cfg = HydraConfig.get()
    table = hydra_cfg.runtime.choices.get("table")
    if table is not None and (hydra_cfg.mode != RunMode.MULTIRUN or "TableSweeper" not in str(hydra_cfg.sweeper.get("_target_"))):
        # Without -m, or under another sweeper given on the command line, +table=NAME would
        # quietly run the default experiment once (or sweep without the table's columns).
        print(f"error: +table={table} is a sweep of the table's columns: run it with -m and ablate's sweeper "
              "(hydra/sweeper=table, the default)", file=sys.stderr)
        sys.exit(2)
    devices = OmegaConf.select(cfg, "trainer.devices")
    strategy = str(OmegaConf.select(cfg, "trainer.strategy", default="auto"))
    one_device = str(devices) == "1" or (devices == "auto" and not strategy.startswith("ddp"))
    if hydra_cfg.mode == RunMode.MULTIRUN and not one_device and "SLURM_NTASKS" not in os.environ:
        # Lightning starts the other processes of a multi-device run by running this command line
        # again, which under -m would start the whole sweep again in each of them.
        print(f"error: trainer.devices={devices} in a sweep (-m): run a multi-device run on its own (without -m), "
              "or sweep through the SLURM launcher (hydra/launcher=slurm), where SLURM starts one task per device",
              file=sys.stderr)
        sys.exit(2)
    run_dir = Path(hydra_cfg.runtime.output_dir)
    # What Hydra writes to .hydra/ itself (hydra.output_subdir is null): written by the runner
    # only once the folder is known to be this run's, so a refused run changes nothing in it.
    launch_files = {
        "config.yaml": OmegaConf.to_yaml(cfg),
        "overrides.yaml": OmegaConf.to_yaml(hydra_cfg.overrides.task),
        "hydra.yaml": OmegaConf.to_yaml(OmegaConf.create({"hydra": hydra_cfg})),
    }
    try:
        summary = run_experiment(cfg, run_dir, dict(hydra_cfg.runtime.choices), launch_files)
    except Exception as error:  # noqa: BLE001 - the run folder holds the traceback (error.txt)
        if hydra_cfg.mode == RunMode.MULTIRUN:
            # One failed job must not stop the sweep: it is recorded and reported.
            log.error("run %s failed: %s", run_dir, error)
            return float("nan")
        print(f"error: {error}", file=sys.stderr)
        sys.exit(2)
    if rank_zero_only.rank != 0:
        return float("nan")  # another process of a multi-device run: rank 0 reports its result
    summary = summary or runs.read_summary(run_dir)  # None: it was complete already
    return float(summary.average["rmse"])


def cli() -> None:
    """The ``ablate`` console script: ``ablate predict ...`` (ablate.predict), ``ablate evaluate ...``
    (ablate.evaluate), else one run or a sweep."""
    if len(sys.argv) > 1 and sys.argv[1] in ("predict", "evaluate"):
        import importlib

        command = importlib.import_module(f"ablate.{sys.argv[1]}")
        sys.argv = [f"{sys.argv[0]} {sys.argv[1]}", *sys.argv[2:]]
        command.main()
    else:
        main()


if __name__ == "__main__":
    main()
