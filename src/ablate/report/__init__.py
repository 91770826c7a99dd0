"""Build the tables of ``conf/table/*.yaml`` from run folders: collect, tabulate, render.

:func:`build_report` is what ``ablate report`` runs; the pieces live in
``collect`` (run folders -> DataFrames), ``spec`` (table files -> TableSpecs and column
selectors), ``tables`` (cell numbers), ``render`` (Markdown / LaTeX / CSV files) and
``figures`` (a plot per table).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ablate.core.config import ConfigError
from ablate.core.written import write_files

from .claims import CLAIMS_CSV, CLAIMS_MD, CLAIMS_YAML, claims_markdown, evaluate_claims, read_claims
from ablate.runs.catalogue import choose_benchmark, filter_benchmark, load_runs, ordered, read_results_csv, single_variant
from .figures import figure_files
from .render import NOTES, failed_lines, provenance, readme_text, table_files
from .selectors import TableConfig, override_key
from .tables import TableResult, build_table

__all__ = ["Report", "build_report"]


@dataclass
class Report:
    """What a report run produced, for the command-line summary."""

    tables: list[TableResult]
    failed: list[str]
    malformed: int  # runs whose results failed the integrity checks (left out of every table)
    runs: int  # run folders (or results.csv runs) found, complete or not
    note: str | None
    files: list[Path]

    def summary(self) -> str:
        """A few lines: the files, cells filled per table, what is missing, what failed."""
        lines = [self.note] if self.note else []
        for result in self.tables:
            filled, total = result.cells()
            lines.append(f"{result.spec.name}: {filled}/{total} RMSE cells filled")
            lines += [f"  missing {line}" for line in result.missing]
        lines += [f"failed/incomplete run {line}" for line in self.failed]
        lines.append(f"wrote {len(self.files)} files to {self.files[0].parent}")
        return "\n".join(lines)


def read_sources(runs_dirs: Sequence[Path], from_csv: Path | None) -> tuple[pd.DataFrame, pd.DataFrame, str]:
    """(results, status, description) of run folders, a results.csv, or both (a run in both: its folder).

    Several run roots (runs trained in different places) are read as one; a run folder at the same
    place under two of them is refused, since the report names runs by that place."""
    frames, statuses, described = [], [], []
    _refuse_overlap(runs_dirs)
    where: dict[str, Path] = {}
    for runs_dir in runs_dirs:
        results, status = load_runs(Path(runs_dir))
        for run_dir in status["run_dir"]:
            if run_dir in where:
                raise ValueError(f"--runs: {run_dir} is under both {where[run_dir]} and {runs_dir}; give each "
                                 "--runs a folder of its own runs, or report the two separately")
            where[run_dir] = runs_dir
        frames.append(results), statuses.append(status)
        described.append(f"run folders under {runs_dir} ({_counted(results)})")
    if from_csv is not None:
        results, status = read_results_csv(Path(from_csv))
        if frames:
            results, status = results[~results["run_dir"].isin(where)], status[~status["run_dir"].isin(where)]
        frames.append(results), statuses.append(status)
        described.append(f"{from_csv} ({_counted(results)}; failed runs are not recorded in it)")
    status = pd.concat([s for s in statuses if len(s)], ignore_index=True) if any(len(s) for s in statuses) else statuses[0]
    return ordered([f for f in frames if len(f)]), status, " and ".join(described)


def _refuse_overlap(runs_dirs: Sequence[Path]) -> None:
    """Two --runs that are one folder, or one inside the other, would read the same runs twice."""
    resolved = [Path(d).resolve() for d in runs_dirs]
    for i, outer in enumerate(resolved):
        for j, inner in enumerate(resolved):
            if i != j and inner.is_relative_to(outer) and (inner != outer or i < j):
                raise ValueError(f"--runs {runs_dirs[j]} is {'the same folder as' if inner == outer else 'inside'} "
                                 f"--runs {runs_dirs[i]}: its runs would be read twice; give folders that do not overlap")


def _counted(results: pd.DataFrame) -> str:
    """'28 complete runs, commits 21cb92f' of a results frame."""
    commits = sorted({str(c)[:7] for c in results.drop_duplicates("run_dir")["git_commit"].dropna()})
    return f"{results['run_dir'].nunique()} complete runs" + (f", commits {', '.join(commits)}" if commits else "")


def _refuse_clashes(specs, overrides) -> None:
    """An override that a column also sets would put another run under the column's label."""
    given = {override_key(o) for o in overrides}
    for spec in specs:
        for column in spec.columns:
            clash = given & {override_key(o) for o in column.overrides}
            if clash:
                raise ConfigError(f"--override {', '.join(sorted(clash))}: set by column {column.label!r} of "
                                  f"table/{spec.name}.yaml; report that table without it")


def claims_files(built: list[TableResult], path: Path) -> dict[str, bytes]:
    """claims.md and claims.csv from the claims file at ``path`` (none there: no files)."""
    if not path.is_file():
        return {}
    frame = evaluate_claims(read_claims(path), built, path)
    return {CLAIMS_MD: claims_markdown(frame).encode(), CLAIMS_CSV: frame.to_csv(index=False).encode()}


def _refuse_clobbering(out: Path, results: pd.DataFrame) -> None:
    """A report folder is written again only by a report of the same runs or more: one that would
    drop runs from its results.csv (another project's two toy runs over the committed tables) is
    refused, as is a folder whose results.csv cannot be read."""
    previous = out / "results.csv"
    if not previous.is_file() or len(previous.read_bytes().splitlines()) <= 1:  # none, or a report of no runs
        return
    try:
        before = set(read_results_csv(previous)[1]["run_dir"])
    except (ValueError, pd.errors.ParserError) as err:
        raise ValueError(f"--out {out}: holds a results.csv that cannot be read ({str(err).splitlines()[0]}); give "
                         "--out a new folder, or --overwrite to write over it") from None
    lost = before - set(results["run_dir"])
    if lost:
        raise ValueError(f"--out {out}: holds a report of {len(before)} runs that this one would replace, losing "
                         f"{len(lost)} of them (e.g. {sorted(lost)[0]}); give --out a new folder, add the old runs "
                         f"(--from-csv {previous}), or --overwrite to write over it on purpose")


def build_report(runs_dir: Path | Sequence[Path] | None, out: Path, data: str | None = None, budget: str | None = None,
                 from_csv: Path | None = None, tables: list[str] | None = None,
                 config_dirs: list[Path] = (), overrides: list[str] = (), note: str | None = None,
                 claims: Path | None = None, overwrite: bool = False) -> Report:
    """Read the runs (and/or a results.csv), build the tables and write all report files.

    runs_dir: a folder of run folders, or several (read as one);
    tables: names of table files (default: all of conf/table/ and the config dirs' table/);
    config_dirs: added to Hydra's search path (a user's own tables and components);
    overrides: applied to every column's config (as they were to the sweep's command line);
    note: a line for the provenance (e.g. where the runs come from);
    claims: a claims file (default: ``claims.yaml`` in ``out``, if there): claims.md and claims.csv;
    overwrite: write over a report in ``out`` built from runs this one lacks, and over files there
    that ablate did not write or that were edited since (both refused otherwise, nothing written).
    """
    if runs_dir is None and from_csv is None:
        runs_dir = Path("runs")
    runs_dirs = [runs_dir] if isinstance(runs_dir, (str, Path)) else list(runs_dir or ())
    results, status, source = read_sources(runs_dirs, from_csv)
    data, budget, chosen = choose_benchmark(status, data, budget)
    results = filter_benchmark(results, data, budget)
    status = filter_benchmark(status, data, budget, keep_unknown=True)
    results, status, variant = single_variant(results, status)
    note = "; ".join(n for n in (note, chosen, variant) if n) or None
    config = TableConfig(config_dirs)
    if data is None or budget is None:  # no run to report: every column stays empty
        data, budget = data or "procedural", budget or "cpu"

    def selectors(spec):
        def selector_of(column, seed):
            try:
                return config.selector(column, data, budget, seed, overrides)
            except ConfigError as err:
                raise ConfigError(f"table/{spec.name}.yaml: column {column.label!r}: {err}") from None
        return selector_of

    with config.session():
        specs = [config.table(name) for name in (tables or config.names())]
        _refuse_clashes(specs, overrides)
        built = [build_table(spec, results, selectors(spec)) for spec in specs]
    if overrides:
        note = "; ".join(n for n in (note, f"every column composed with {' '.join(overrides)}") if n)
    out = Path(out)
    if not overwrite:
        _refuse_clobbering(out, results)
    prov = provenance(results, status, source, note)
    files = {name: data for result in built for name, data in (*table_files(result, prov).items(),
                                                               *figure_files(result).items())}
    files["results.csv"] = results.to_csv(index=False).encode()
    files.update(claims_files(built, Path(claims) if claims else out / CLAIMS_YAML))
    files["README.md"] = readme_text(built, prov, notes=(out / NOTES).exists(), claims=CLAIMS_MD in files).encode()
    # Only the files of earlier reports are replaced: a hand-written README.md or table5.md is kept.
    paths = write_files(out, files, overwrite, way_out="give --out a new folder")
    return Report(built, failed_lines(status), int((status["status"] == "malformed").sum()), len(status), note, paths)
