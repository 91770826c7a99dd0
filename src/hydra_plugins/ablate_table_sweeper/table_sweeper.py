"""Hydra sweeper of ``python -m ablate -m``: ``+table=NAME``'s jobs are those of a table, read
from its file; other sweeps are Hydra's basic ones; both exit 1 if a run did not finish.

A table file (``conf/table/NAME.yaml``) lists columns, each defined by the overrides of its run,
and the seeds. The sweep runs every column at every seed (a classic column, which has no
seed, once), crossed with any sweep given on the command line (``backbone.width=0.25,1``).
Jobs that are one run (the same identity) are launched once. The launcher is Hydra's
(``hydra/launcher``), so a table sweep runs in series, in parallel or on a cluster alike.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Any, Sequence

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.utils import JobReturn
from hydra.errors import CompactHydraException, ConfigCompositionException, HydraException
from omegaconf import OmegaConf

from ablate.config import ConfigError
from ablate.runs.identity import run_id

log = logging.getLogger(__name__)


def raise_unless_finished(results: list[Sequence[JobReturn]], what: str) -> None:
    """A sweep that did not finish every run must not look finished: exit status 1, naming them.

    results: the launcher's returns, batch by batch; main returns NaN for a failed or refused run.
    Reading a return value re-raises a job's exception, as BasicSweeper does.
    """
    jobs = [result for batch in results for result in batch]
    unfinished = [str(r.working_dir) for r in jobs if isinstance(r.return_value, float) and math.isnan(r.return_value)]
    if unfinished:
        raise CompactHydraException(
            f"{len(unfinished)} of {len(jobs)} {what} did not finish ({', '.join(unfinished)}); "
            "their errors are above and in their run folders; run the same command again to finish them")


class TableSweeper(BasicSweeper):
    """The sweeper of ``python -m ablate -m`` (conf/config.yaml): with ``+table=NAME`` its jobs are
    the columns x seeds of the composed config's ``table``; without, Hydra's basic sweep of the
    command line's values. Either way the exit status is 1 if a run did not finish."""

    def sweep(self, arguments: list[str]) -> Any:
        assert self.config is not None and self.launcher is not None and self.hydra_context is not None
        if OmegaConf.select(self.config, "hydra.runtime.choices.table") is None:
            returns = super().sweep(arguments)
            raise_unless_finished(returns, "runs of the sweep")
            return returns
        jobs = self.table_jobs(arguments)
        sweep_dir = Path(self.config.hydra.sweep.dir)
        sweep_dir.mkdir(parents=True, exist_ok=True)
        OmegaConf.save(self.config, sweep_dir / "multirun.yaml")
        size = self.max_batch_size or len(jobs)
        returns = [self.launcher.launch(jobs[start:start + size], initial_job_idx=start)
                   for start in range(0, len(jobs), size)]
        raise_unless_finished(returns, "runs of the table")
        return returns

    def table_jobs(self, arguments: list[str]) -> list[list[str]]:
        """The override lists of every job, one per distinct run, in column order."""
        from ablate.report.spec import table_spec  # Hydra imports every plugin at start-up: keep this light

        name = OmegaConf.select(self.config, "hydra.runtime.choices.table")
        try:  # checked as the report checks it, before anything runs
            spec = table_spec(name, self.config)
        except ConfigError as err:
            raise ConfigCompositionException(str(err)) from None
        parser = OverridesParser.create(config_loader=self.hydra_context.config_loader)
        given = parser.parse_overrides([*(f"{k}={v}" for k, v in (self.params or {}).items()), *arguments])
        jobs, seen = [], {}
        for combination in self.split_arguments(given, None)[0]:
            for column in spec.columns:
                if column.external is not None:
                    log.info("column %r: results of another method, evaluated with ablate evaluate normals_dir=... "
                             "label=%s; nothing to run", column.label, column.external)
                    continue
                overrides = [*combination, *column.overrides]
                _refuse_clashes(combination, column)
                for seed in spec.seeds:
                    job = [*overrides, f"seed={seed}"]
                    try:
                        cfg = self.hydra_context.config_loader.load_sweep_config(self.config, job)
                        identity = run_id(cfg)
                    except (HydraException, ConfigError) as err:
                        raise ConfigCompositionException(f"table column {column.label!r} ({' '.join(column.overrides)}): {err}") from None
                    if identity in seen:
                        log.info("column %r, seed %s: the same run as %s, launched once", column.label, seed, seen[identity])
                    else:
                        seen[identity] = f"column {column.label!r}, seed {seed}"
                        jobs.append(job)
                    if not cfg.learned:
                        break  # a classic estimator has no seed: one run serves every seed
        return jobs


def _refuse_clashes(arguments: list[str], column) -> None:
    """A key set both on the command line and by a column would be ambiguous: refuse it."""
    from ablate.report.spec import override_key

    typed = {override_key(a) for a in arguments}
    for override in column.overrides:
        key = override_key(override)
        if key in typed:
            raise ConfigCompositionException(f"{key} is set by the table's column {column.label!r}; remove it from the command line")
    if "seed" in typed:
        raise ConfigCompositionException("a table sweep runs the seeds in table.seeds; set table.seeds=[...] instead of seed")
