"""Hydra sweeper of ``python -m ablate -m``: ``+table=NAME``'s jobs are those of a table, read
from its file; other sweeps are the cartesian product of the command line's values, as Hydra's
basic sweeper makes them; both exit 1 if a run did not finish.

A table file (``conf/table/NAME.yaml``) lists columns, each defined by the overrides of its run,
and the seeds. The sweep runs every column at every seed (a classic column, which has no
seed, once), crossed with any sweep given on the command line (``backbone.width=0.25,1``).
Jobs that are one run (the same identity) are launched once. The launcher is Hydra's
(``hydra/launcher``), so a table sweep runs in series, in parallel or on a cluster alike.
Built on Hydra's public plugin interface (``hydra.plugins.sweeper.Sweeper``).
"""

from __future__ import annotations

import itertools
import logging
import math
from pathlib import Path
from typing import Any, NamedTuple, Sequence

from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.override_parser.types import Override
from hydra.core.plugins import Plugins
from hydra.core.utils import JobReturn
from hydra.errors import CompactHydraException, ConfigCompositionException, HydraException
from hydra.plugins.sweeper import Sweeper
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig, OmegaConf

log = logging.getLogger(__name__)


def raise_unless_finished(results: list[Sequence[JobReturn]], what: str) -> None:
    """A sweep that did not finish every run must not look finished: exit status 1, naming them.

    results: the launcher's returns, batch by batch; main returns NaN for a failed or refused run.
    Reading a return value re-raises a job's exception.
    """
    jobs = [result for batch in results for result in batch]
    unfinished = [_run_folder(r) for r in jobs if isinstance(r.return_value, float) and math.isnan(r.return_value)]
    if unfinished:
        raise CompactHydraException(
            f"{len(unfinished)} of {len(jobs)} {what} did not finish ({', '.join(unfinished)}); "
            "their errors are above and in their run folders; run the same command again to finish them")


def _run_folder(result: JobReturn) -> str:
    """The run folder of a job (its output dir), not the working directory it ran in."""
    folder = OmegaConf.select(result.hydra_cfg, "hydra.runtime.output_dir") if result.hydra_cfg is not None else None
    return str(folder or result.working_dir)


def check_launcher(config: DictConfig) -> None:
    """The settings of ablate's launchers (conf/hydra/launcher/) that their plugins would meet
    with a traceback, or half ignore, refused in one line naming the key."""
    import shutil

    from ablate.core.config import ConfigError, integer, number

    launcher = config.hydra.launcher
    target = str(launcher.get("_target_", ""))
    try:
        if target.endswith(".JoblibLauncher"):
            jobs = integer(config, "hydra.launcher.n_jobs", hint=" (runs at once: 1 to 1024, or -1: one per CPU)")
            if not (1 <= jobs <= 1024 or jobs == -1):  # joblib's -2 (all CPUs but one) and below are not offered
                raise ConfigError(f"hydra.launcher.n_jobs={jobs}: expected 1 to 1024 runs at once (or -1: one per CPU)")
            # Each run in a process of its own, which the sweep stops on a signal (ablate.cli.stopping).
            for key, allowed in (("backend", (None, "loky")), ("prefer", ("processes",))):
                if launcher.get(key) not in allowed:
                    raise ConfigError(f"hydra.launcher.{key}={launcher.get(key)!r}: expected "
                                      f"{' or '.join('null' if a is None else a for a in allowed)} (each run in a process "
                                      "of its own, which the sweep stops on a signal)")
        if target.endswith((".LocalLauncher", ".SlurmLauncher")):
            for key in ("timeout_min", "nodes", "tasks_per_node"):
                integer(config, f"hydra.launcher.{key}", 1)
            for key, least in (("cpus_per_task", 1), ("gpus_per_node", 0)):
                if launcher.get(key) is not None:
                    integer(config, f"hydra.launcher.{key}", least, hint=" or null")
            if launcher.get("mem_gb") is not None:
                number(config, "hydra.launcher.mem_gb", 1e-3, hint=" or null")
            tasks, devices = launcher.tasks_per_node, OmegaConf.select(config, "trainer.devices")
            if tasks > 1 and devices != tasks:  # each task would be one more process of the same run
                raise ConfigError(f"hydra.launcher.tasks_per_node={tasks}: that many processes of each run are only "
                                  f"a multi-device run's (+trainer.strategy=ddp trainer.devices={tasks}); give 1")
        if target.endswith(".SlurmLauncher") and shutil.which("sbatch") is None:
            raise ConfigError("hydra/launcher=slurm: no SLURM on this machine (sbatch not found); run the sweep on the "
                              "cluster, or here through the same code path with hydra/launcher=local")
    except ConfigError as err:
        raise ConfigCompositionException(str(err)) from None


def expand(overrides: list[Override]) -> list[list[str]]:
    """The override lists of the cartesian product of the swept values (``a=1,2 b=x,y``: 4 lists),
    in the command line's order; a key given twice keeps its last value."""
    values: dict[str, list[str]] = {}
    for override in overrides:
        key = override.get_key_element()
        if override.is_sweep_override():
            if not override.is_discrete_sweep():
                raise ConfigCompositionException(
                    f"{key}: ablate's sweeper sweeps lists and ranges (key=a,b or key=range(1,4)), not intervals; "
                    "a search over an interval needs a search sweeper (an hparams_search option, e.g. hparams_search=topk_optuna)")
            values[key] = [f"{key}={value}" for value in override.sweep_string_iterator()]
        else:
            values[key] = [f"{key}={override.get_value_element_as_str()}"]
    return [list(job) for job in itertools.product(*values.values())]


class TableSweeper(Sweeper):
    """The sweeper of ``python -m ablate -m`` (conf/config.yaml): with ``+table=NAME`` its jobs are
    the columns x seeds of the composed config's ``table``; without, the cartesian product of the
    command line's values. Either way the exit status is 1 if a run did not finish."""

    def __init__(self, max_batch_size: int | None = None, params: dict[str, str] | None = None,
                 known_results: str | None = None):
        super().__init__()
        self.max_batch_size = max_batch_size
        self.known_results = known_results
        self.params = params or {}
        self.config: DictConfig | None = None
        self.hydra_context: HydraContext | None = None
        self.launcher = None

    def setup(self, *, hydra_context: HydraContext, task_function: TaskFunction, config: DictConfig) -> None:
        self.config, self.hydra_context = config, hydra_context
        check_launcher(config)
        self.launcher = Plugins.instance().instantiate_launcher(
            hydra_context=hydra_context, task_function=task_function, config=config)

    def sweep(self, arguments: list[str]) -> Any:
        assert self.config is not None and self.launcher is not None and self.hydra_context is not None
        parser = OverridesParser.create(config_loader=self.hydra_context.config_loader)
        combinations = expand(parser.parse_overrides([*(f"{k}={v}" for k, v in self.params.items()), *arguments]))
        table = OmegaConf.select(self.config, "hydra.runtime.choices.table")
        if table is None:
            jobs, what = combinations, "runs of the sweep"
            for job in jobs:  # composition errors before anything runs, as Hydra's basic sweeper does
                self.hydra_context.config_loader.load_sweep_config(self.config, job)
        else:
            spec = self.table_spec(table)
            if spec.seed_rule is not None:
                return self.sweep_by_rule(spec, combinations)
            jobs, what = self.table_jobs(spec, combinations), "runs of the table"
        self.save_sweep_config()
        returns = self.launch(jobs)
        raise_unless_finished(returns, what)
        return returns

    def save_sweep_config(self) -> None:
        sweep_dir = Path(self.config.hydra.sweep.dir)
        sweep_dir.mkdir(parents=True, exist_ok=True)
        OmegaConf.save(self.config, sweep_dir / "multirun.yaml")

    def launch(self, jobs: list[list[str]], first: int = 0) -> list[Sequence[JobReturn]]:
        size = self.max_batch_size or len(jobs) or 1
        return [self.launcher.launch(jobs[start:start + size], initial_job_idx=first + start)
                for start in range(0, len(jobs), size)]

    def table_spec(self, name: str):
        # Imported here: Hydra imports every plugin at start-up, keep that light.
        from ablate.core.config import ConfigError
        from ablate.report.table_file import table_spec

        try:  # checked as the report checks it, before anything runs
            return table_spec(name, self.config)
        except ConfigError as err:
            raise ConfigCompositionException(str(err)) from None

    def table_runs(self, spec, combinations: list[list[str]], seeds_of=None) -> list[TableRun]:
        """Every (column, seed) of the table: ``seeds_of(column label)`` of each column (default the
        table's seeds), a classic column once."""
        from ablate.core.config import ConfigError
        from ablate.runs.identity import run_id

        runs = []
        for combination in combinations:
            for column in spec.columns:
                if column.external is not None:
                    log.info("column %r: results of another method, evaluated with ablate evaluate normals_dir=... "
                             "label=%s; nothing to run", column.label, column.external)
                    continue
                _refuse_clashes(combination, column)
                for seed in (spec.seeds if seeds_of is None else seeds_of(column.label)):
                    job = [*combination, *column.overrides, f"seed={seed}"]
                    try:
                        cfg = self.hydra_context.config_loader.load_sweep_config(self.config, job)
                        identity = run_id(cfg)
                    except (HydraException, ConfigError) as err:
                        raise ConfigCompositionException(f"table column {column.label!r} ({' '.join(column.overrides)}): {err}") from None
                    runs.append(TableRun(column.label, seed, job, identity, bool(cfg.learned), cfg))
                    if not cfg.learned:
                        break  # a classic estimator has no seed: one run serves every seed
        return runs

    def table_jobs(self, spec, combinations: list[list[str]]) -> list[list[str]]:
        """The override lists of every job, one per distinct run, in column order."""
        return _distinct(self.table_runs(spec, combinations))

    def sweep_by_rule(self, spec, combinations: list[list[str]]) -> list[Sequence[JobReturn]]:
        """A table whose seeds are a rule (ablate.report.table_file.SeedRule), per combination of the command line's
        sweeps: every learned column at the rule's minimum, then rounds that add one seed to the
        columns whose comparisons are not settled (ablate.report.seed_rule), until none needs one.
        A run whose record is in ``known_results`` (a report's results.csv) is read from it, not
        trained again: on another machine it would be another draw under the same settings."""
        from ablate.report.seed_rule import decide
        from ablate.report.tables import significance

        self.save_sweep_config()
        rule, returns, launched = spec.seed_rule, [], 0
        known = _known_results(self.known_results)
        log.info("table %s: %s", spec.name, rule.describe())
        rows_of: dict[str, object] = {}  # identity -> the run's per-shape rows, of every run read so far
        for combination in combinations:
            counts = {column.label: rule.minimum for column in spec.columns if column.external is None}
            for round_ in itertools.count(1):
                runs = self.table_runs(spec, [combination], lambda label: range(counts[label]))
                for run in runs:
                    if run.identity not in rows_of and (recorded := _recorded(known, run)) is not None:
                        rows_of[run.identity] = recorded
                new = [run for run in runs if run.identity not in rows_of]
                jobs = _distinct(new)
                batch = self.launch(jobs, launched)
                launched += len(jobs)
                returns += batch
                raise_unless_finished(batch, "runs of the table")
                for identity, result in zip(dict.fromkeys(run.identity for run in new), (r for b in batch for r in b)):
                    rows_of[identity] = _folder_rows(Path(_run_folder(result)))
                rows, learned = _column_rows(runs, rows_of)
                decisions = decide(spec, significance(spec, rows, learned), counts, learned)
                more = {label: d for label, d in decisions.items() if d.more}
                for label, decision in decisions.items():
                    log.info("table %s, round %d: %s: %d seeds; %s", spec.name, round_, label, decision.seeds,
                             f"another seed ({decision.reason})" if decision.more else decision.reason)
                if not more:
                    break
                counts.update({label: d.target for label, d in more.items()})
        return returns


class TableRun(NamedTuple):
    """One (column, seed) of a table sweep: its job's overrides, identity and composed config (a
    NamedTuple: Hydra's plugin scan imports this module outside sys.modules, where a dataclass
    cannot resolve its annotations)."""

    label: str
    seed: int
    job: list[str]
    identity: str
    learned: bool
    cfg: DictConfig


def _distinct(runs: list[TableRun]) -> list[list[str]]:
    """The overrides of each distinct run (by identity), in order; the repeats logged."""
    jobs, seen = [], {}
    for run in runs:
        if run.identity in seen:
            log.info("column %r, seed %s: the same run as %s, launched once", run.label, run.seed, seen[run.identity])
        else:
            seen[run.identity] = f"column {run.label!r}, seed {run.seed}"
            jobs.append(run.job)
    return jobs


def _known_results(path):
    """The per-shape rows of a report's results.csv (None: no file given)."""
    if path is None:
        return None
    from ablate.runs.catalogue import read_results_csv

    if not Path(path).is_file():
        raise ConfigCompositionException(f"hydra.sweeper.known_results={path}: no such file; give a report's "
                                         "results.csv (e.g. reports/results.csv) or null")
    return read_results_csv(Path(path))[0]


def _recorded(known, run: TableRun):
    """The rows ``known`` holds for this run's recorded settings and seed (as the report selects
    them), or None."""
    if known is None:
        return None
    from ablate.report.selectors import config_selector
    from ablate.report.tables import matching

    selector = config_selector(run.cfg)
    keep = matching(known, selector)
    if run.learned:
        keep &= known["seed"] == run.seed
    rows = known[keep]
    if rows.empty:
        return None
    latest = rows.sort_values("finished")["run_dir"].iloc[-1]  # as the report keeps the latest of copies
    return rows[rows["run_dir"] == latest]


def _folder_rows(folder: Path):
    """A launched run's per-shape rows, read as the report reads them (integrity-checked; None if not intact)."""
    from ablate.runs.folder import read_state

    return read_state(folder).metrics


def _column_rows(runs: list[TableRun], rows_of: dict):
    """(column label -> per-shape rows with their seed, column label -> learned)."""
    import pandas as pd

    frames: dict[str, list] = {}
    learned: dict[str, bool] = {}
    for run in runs:
        learned[run.label] = run.learned
        rows = rows_of.get(run.identity)
        if rows is not None:
            frames.setdefault(run.label, []).append(rows.assign(seed=run.seed))
    return {label: pd.concat(frames[label], ignore_index=True) for label in frames}, learned


def _refuse_clashes(arguments: list[str], column) -> None:
    """A key set both on the command line and by a column would be ambiguous: refuse it."""
    from ablate.report.table_file import override_key

    typed = {override_key(a) for a in arguments}
    for override in column.overrides:
        key = override_key(override)
        if key in typed:
            raise ConfigCompositionException(f"{key} is set by the table's column {column.label!r}; remove it from the command line")
    if "seed" in typed:
        raise ConfigCompositionException("a table sweep runs the seeds in table.seeds; set table.seeds=[...] (or a seed "
                                         "rule, table.seeds={min: N, max: M}) instead of seed")
