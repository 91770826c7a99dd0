"""``ablate [+experiment=NAME] [key=value ...]``: run one experiment into its run folder;
``ablate -m +table=NAME`` sweeps a table's runs (README: Running experiments)."""

from __future__ import annotations

import gc
import logging
import os
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from ablate.cli import guarded, stopping
from ablate.core.config import CONF_DIR

CONFIG = "config"  # conf/config.yaml

log = logging.getLogger("ablate")


def refuse_unsweepable(cfg: DictConfig, hydra_cfg) -> None:
    """A table outside ablate's sweep, or a multi-device run inside a sweep: one line, exit 2."""
    table = hydra_cfg.runtime.choices.get("table")
    if table is not None and (hydra_cfg.mode != RunMode.MULTIRUN or "TableSweeper" not in str(hydra_cfg.sweeper.get("_target_"))):
        # Without -m, or under another sweeper given on the command line, +table=NAME would
        # quietly run the default experiment once (or sweep without the table's columns).
        print(f"error: +table={table} is a sweep of the table's columns: run it with -m and ablate's sweeper "
              "(hparams_search=none, the default)", file=sys.stderr)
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


@hydra.main(config_path=str(CONF_DIR), config_name=CONFIG, version_base="1.3")
def task(cfg: DictConfig) -> float:
    """Runs one experiment; returns its Average RMSE (degrees), what a Hydra sweeper such as
    Optuna minimises (NaN for a failed job of a multirun)."""
    from lightning.pytorch.utilities import rank_zero_only

    from ablate.core.console import quiet_console
    from ablate.pipeline.train import run_experiment  # heavy imports after Hydra parsed the command line
    from ablate.runs.schema import read_summary

    quiet_console()
    hydra_cfg = HydraConfig.get()
    refuse_unsweepable(cfg, hydra_cfg)
    run_dir = Path(hydra_cfg.runtime.output_dir)
    # What Hydra writes to .hydra/ itself (hydra.output_subdir is null): written by the runner
    # only once the folder is known to be this run's, so a refused run changes nothing in it.
    launch_files = {
        "config.yaml": OmegaConf.to_yaml(cfg),
        "overrides.yaml": OmegaConf.to_yaml(hydra_cfg.overrides.task),
        "hydra.yaml": OmegaConf.to_yaml(OmegaConf.create({"hydra": hydra_cfg})),
    }
    if hydra_cfg.mode == RunMode.MULTIRUN:
        def run():
            return run_experiment(cfg, run_dir, dict(hydra_cfg.runtime.choices), launch_files)

        try:
            # A parallel sweep's worker: a signal ends the worker once its run is recorded.
            summary = stopping.run_in_worker(run) if stopping.become_sweep_worker() else run()
        except Exception as error:  # noqa: BLE001 - the run folder holds the traceback (error.txt)
            # One failed job must not stop the sweep: it is recorded and reported.
            log.error("run %s failed: %s", run_dir, error)
            return float("nan")
        finally:
            # Lightning's trainer, module and datamodule refer to each other, so a finished job's
            # data is freed only by Python's cycle collector, which counts objects, not bytes: left
            # to itself it let a sweep of budget=smoke mesh runs grow by 1 GB a job.
            gc.collect()
    else:
        summaries = []
        # Any error is one line: the run folder holds the traceback (error.txt).
        code = guarded(lambda: summaries.append(run_experiment(cfg, run_dir, dict(hydra_cfg.runtime.choices), launch_files)),
                       interrupted=f"interrupted: {run_dir} is recorded as interrupted; run the same command to resume",
                       every_error=True)
        if code:
            sys.exit(code)
        summary = summaries[0]
    if rank_zero_only.rank != 0:
        return float("nan")  # another process of a multi-device run: rank 0 reports its result
    summary = summary or read_summary(run_dir)  # None: it was complete already
    # What a sweeper minimises: a learned run's validation RMSE, so that a search never sees the
    # test splits; a classic run (no training, no validation) returns its test Average.
    if summary.validation is None and summary.identity.get("learned"):
        log.warning("%s was recorded without its validation RMSE (before ablate kept it): a sweeper gets its "
                    "test Average; force=true retrains it", run_dir)
    return float((summary.validation or summary.average)["rmse"])


def main(argv: list[str]) -> int:
    if {"-m", "--multirun"} & set(argv):
        stopping.stop_workers_with_the_sweep()
    task()
    return 0
