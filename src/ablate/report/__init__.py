"""Regenerate the paper's Tables 1-3 from run folders: collect, tabulate, render.

:func:`build_report` is what ``python -m ablate.report`` runs; the pieces live in
``collect`` (run folders -> DataFrames), ``tables`` (specs and cell numbers), ``reference``
(the paper's numbers) and ``render`` (Markdown / LaTeX / CSV files).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ablate.atomic import atomic_write_text

from .collect import RESULT_COLUMNS, choose_benchmark, filter_benchmark, load_runs, read_results_csv
from .render import failed_lines, provenance, write_readme, write_table
from .tables import TABLES, TableResult, build_table

__all__ = ["Report", "build_report"]


@dataclass
class Report:
    """What a report run produced, for the command-line summary."""

    tables: list[TableResult]
    failed: list[str]
    malformed: int  # runs whose results failed the integrity checks (left out of every table)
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


def _seeds(*frames: pd.DataFrame) -> list[int]:
    """Every seed any run folder used: the seeds each column is expected to have."""
    return sorted({int(s) for frame in frames for s in frame["seed"].dropna()})


def build_report(runs_dir: Path, out: Path, data: str | None = None, budget: str | None = None,
                 from_csv: Path | None = None) -> Report:
    """Read the runs (or a results.csv), build every table and write all report files."""
    if from_csv is not None:
        results, status = read_results_csv(Path(from_csv))
        source = f"{from_csv} (rebuilt from CSV: failed runs are not recorded in it)"
    else:
        results, status = load_runs(Path(runs_dir))
        source = f"run folders under {runs_dir}"
    data, budget, note = choose_benchmark(status, data, budget)
    results = filter_benchmark(results, data, budget)
    status = filter_benchmark(status, data, budget, keep_unknown=True)
    seeds = _seeds(results, status)
    tables = [build_table(spec, results, seeds) for spec in TABLES]

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    prov = provenance(results, status, source, note)
    files = [path for result in tables for path in write_table(result, prov, out)]
    results_csv = out / "results.csv"
    atomic_write_text(results_csv, results[list(RESULT_COLUMNS)].to_csv(index=False))
    files += [results_csv, write_readme(tables, prov, out)]
    return Report(tables, failed_lines(status), int((status["status"] == "malformed").sum()), note, files)
