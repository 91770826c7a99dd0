"""`python -m ablate [+experiment=NAME] [key=value ...]`: run one experiment into its
run folder; `python -m ablate -m +table=NAME` sweeps a table's runs (see README)."""

from __future__ import annotations

import logging
import sys
import warnings
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from ablate.config import CONF_DIR, register_resolvers

register_resolvers()
log = logging.getLogger("ablate")


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> float:
    """Runs one experiment; returns its Average RMSE (degrees), what a Hydra sweeper such as
    Optuna minimises (NaN for a failed job of a multirun)."""
    from ablate import runs
    from ablate.experiment import run_experiment  # heavy imports after Hydra parsed the command line

    quiet_console()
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
        summary = run_experiment(cfg, run_dir, dict(hydra_cfg.runtime.choices), launch_files)
    except Exception as error:  # noqa: BLE001 - the run folder holds the traceback (error.txt)
        if hydra_cfg.mode == RunMode.MULTIRUN:
            # One failed job must not stop the sweep: it is recorded and reported.
            log.error("run %s failed: %s", run_dir, error)
            return float("nan")
        print(f"error: {error}", file=sys.stderr)
        sys.exit(2)
    summary = summary or runs.read_summary(run_dir)  # None: it was complete already
    return float(summary["average"]["rmse"])


def quiet_console() -> None:
    """Each log line once, without Lightning's advertising tips or its dependencies' deprecation notes.

    The `lightning` package gives its logger a console handler of its own, and the logger also
    propagates to Hydra's handlers (console and the run's log file): each line would show twice.
    The deprecations are in Lightning's and torch's own calls (e.g. torch's LeafSpec, called by
    Lightning's _pytree), not in anything a user can change.
    """
    lightning_log = logging.getLogger("lightning")
    for handler in list(lightning_log.handlers):
        lightning_log.removeHandler(handler)
    for handler in logging.getLogger().handlers:
        handler.addFilter(lambda record: not str(record.msg).startswith("💡 Tip"))
    for category in (DeprecationWarning, FutureWarning):
        warnings.filterwarnings("ignore", category=category, module=r"(lightning|torch|lightning_utilities)\.")
    warnings.filterwarnings("ignore", message=r".*LeafSpec.* is deprecated")


if __name__ == "__main__":
    main()
