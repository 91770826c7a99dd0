"""The numbers in a table's cells, from a TableSpec (``spec``) and the collected results.

Each column takes, per seed of the table, the runs whose recorded choices and settings equal
its selector (``spec.Selector``). A cell (column, split) is, per seed, the mean of the metric
over that split's shapes; the Average row is, per seed, the mean of the table's split values.
Across seeds a cell shows ``mean ± std`` (sample std, ddof=1); with one seed just the mean.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy.stats import wilcoxon

from ablate.core.statistics import Comparison, Term, base_mesh, contrast, pooled_seed_std, seeds_needed
from ablate.runs.identity import ADDED_LATER

from ablate.runs.catalogue import METRICS, SPLITS, canonical
from .selectors import AVERAGE, Column, Selector, TableSpec

IMPROVEMENT = "improv."
PAPER_PREFIX = "paper: "
MISSING = "—"
NOT_APPLICABLE = "–"
DECIMALS = 2
# An exact two-sided signed-rank test on fewer than 6 pairs cannot reach p < 0.05 (its
# smallest p with 5 pairs is 0.0625), so below that the test says nothing: report n/a.
MIN_PAIRS = 6
# Lower is better for the angle error, higher for the share of good points.
LOWER_IS_BETTER = {"rmse": True, "pgp5_percent": False, "pgp10_percent": False}
METRIC_TITLES = {"rmse": "RMSE (degrees)", "pgp5_percent": "PGP5 (%)", "pgp10_percent": "PGP10 (%)"}
USED_COLUMNS = ["column", "run_dir", "seed", "git_commit", "cpu"]
# The gains (degrees) whose seeds-needed the significance rows give.
NEEDED_FOR = (0.1, 0.2)
SIGNIFICANCE_COLUMNS = ["column", "baseline", "seeds", "baseline_seeds", "gain_deg", "ci_low", "ci_high", "seed_std",
                        "baseline_seed_std", "p_seed", "p_permutation", "significant", "detectable_deg",
                        *(f"seeds_for_{gain}deg" for gain in NEEDED_FOR), "clouds", "meshes", "p_shapes"]


@dataclass
class MetricTable:
    """One metric of one table: display text, bold mask and the numbers behind them."""

    metric: str
    text: pd.DataFrame  # rows (split codes, Average, improv.) x (our labels, then the paper's), strings
    bold: pd.DataFrame  # same shape as text
    numbers: pd.DataFrame  # long: row, column, source, mean, std, n_seeds


@dataclass
class TableResult:
    """A built table: one MetricTable per metric, the significance tests and what is missing."""

    spec: TableSpec
    metrics: dict[str, MetricTable]
    significance: pd.DataFrame
    per_seed_average: dict[str, pd.Series]  # column label -> seed -> Average RMSE (the figure)
    # One row per (column, run) whose rows a cell took: column, run_dir, seed, git_commit; the
    # table's own provenance (its seeds, runs, commits) and the marks on its columns come from it.
    used: pd.DataFrame
    rows: dict[str, pd.DataFrame]  # column label -> the per-shape rows of the runs its cells took
    learned: dict[str, bool]  # column label -> whether it is a learned (seeded) column
    missing: list[str] = field(default_factory=list)

    def cells(self) -> tuple[int, int]:
        """(filled, total) of our RMSE cells in the split and Average rows."""
        text = self.metrics["rmse"].text.loc[list(rows_of(self.spec)), [c.label for c in self.spec.columns]]
        return int((text != MISSING).to_numpy().sum()), text.size


def rows_of(spec: TableSpec) -> tuple[str, ...]:
    """The table's split rows, then the Average."""
    return (*spec.rows, AVERAGE)


# column, seed -> the selector of that column's run at that seed (spec.TableConfig.selector).
SelectorOf = Callable[[Column, int], Selector]


def matching(results: pd.DataFrame, selector: Selector) -> pd.Series:
    """Which rows belong to runs whose recorded choices and settings equal the selector's.

    A setting added after runs were recorded (runs.identity.ADDED_LATER) is left out of an
    identity at its earlier value, so a selector without it asks for that value: a run that
    recorded another value (``weighting.init: joint``) is not that column's run.
    """
    keep = pd.Series(True, index=results.index)
    for key, value in (*selector.choices.items(), *selector.settings.items()):
        if key not in results.columns:
            return pd.Series(False, index=results.index)
        keep &= results[key] == value
    for key, before in ADDED_LATER.items():
        if key not in selector.settings and key in results.columns:
            keep &= results[key].isna() | results[key].isin(["", canonical(before)])
    return keep


def select_rows(results: pd.DataFrame, spec: TableSpec, column: Column, selector_of: SelectorOf
                ) -> tuple[pd.DataFrame, list[str], bool]:
    """(per-shape rows of the runs a column takes, lines about runs it left out, whether it is learned).

    A learned column takes, for each seed of the table, the runs of that seed matching its
    selector at that seed; a classic column (no seed) one run for all. Several complete runs
    can match one (column, seed), e.g. copies of one run in two run folders: averaging them
    would count that seed twice, so the latest finished run is kept and the others are named.
    Runs of one (column, seed) whose per-shape numbers differ contradict each other (one run,
    two results: other code, or an edited record): none of them is used, and both are named.
    """
    first = selector_of(column, spec.seeds[0])
    if first.learned:
        keep = pd.Series(False, index=results.index)
        for seed in spec.seeds:
            keep |= matching(results, selector_of(column, seed)) & (results["seed"] == seed)
    else:
        keep = matching(results, first)
    rows = results[keep]
    runs = rows[["seed", "run_dir", "finished"]].drop_duplicates("run_dir")
    runs = runs.sort_values(["seed", "finished", "run_dir"], na_position="first")
    groups = runs.groupby("seed", sort=False)["run_dir"] if first.learned else [(None, runs["run_dir"])]
    chosen, notes = [], []
    for seed, folders in groups:
        folders = list(folders)
        if not folders:
            continue
        if len({_numbers(rows[rows["run_dir"] == folder]) for folder in folders}) > 1:
            at = f" at seed {seed}" if first.learned else ""
            notes.append(f"contradiction{at}: {', '.join(folders)} are one run with different per-shape metrics; "
                         "none is used (run it again with force=true and delete the others)")
            continue
        chosen.append(folders[-1])
        if len(folders) > 1:
            notes.append("several runs per seed, kept the latest, ignored " + ", ".join(folders[:-1]))
    return rows[rows["run_dir"].isin(chosen)], notes, first.learned


def _numbers(run: pd.DataFrame) -> tuple:
    """A run's per-shape metrics, in a fixed order: what two copies of one run must share."""
    return tuple(run.sort_values(["split", "shape"])[["split", "shape", *METRICS]].itertuples(index=False, name=None))


def per_seed(rows: pd.DataFrame, metric: str, splits: tuple[str, ...]) -> pd.DataFrame:
    """seeds x (splits, Average): split means over shapes, and their Average (NaN unless all exist)."""
    # dropna=False: an external result has no seed (one run serves every seed, as a classic one).
    means = rows.groupby(["seed", "split"], dropna=False)[metric].mean().unstack("split")
    means = means.reindex(columns=list(splits)).astype(float)
    means[AVERAGE] = means.mean(axis=1, skipna=False)
    return means


def aggregate(seeds: pd.DataFrame) -> pd.DataFrame:
    """rows x (mean, std, n_seeds) over the seeds of one column."""
    return pd.DataFrame({"mean": seeds.mean(), "std": seeds.std(ddof=1),
                         "n_seeds": seeds.notna().sum()}).reindex(list(seeds.columns))


# Marks a cell over fewer seeds than its table's: it is not yet the number the table promises.
PARTIAL = "*"


def format_cell(mean: float, std: float, n_seeds: int, expected: int = 1) -> str:
    """'5.33' for one seed, '5.00 ± 1.41' for several, the missing mark for none; a cell with
    fewer than ``expected`` seeds gets the PARTIAL mark ('5.33*')."""
    if n_seeds == 0 or math.isnan(mean):
        return MISSING
    mark = PARTIAL if n_seeds < expected else ""
    if n_seeds == 1:
        return f"{mean:.{DECIMALS}f}{mark}"
    return f"{mean:.{DECIMALS}f} ± {std:.{DECIMALS}f}{mark}"


def improvement(value: float, base: float, lower_is_better: bool) -> float:
    """Relative improvement of ``value`` over ``base`` in percent (positive = better)."""
    if base == 0 or math.isnan(base):
        return math.nan
    gain = base - value if lower_is_better else value - base
    return 100.0 * gain / base


def _format_improvement(value: float | None) -> str:
    return MISSING if value is None or math.isnan(value) else f"{value:.{DECIMALS}f}%"


def best_mask(means: pd.DataFrame, lower_is_better: bool) -> pd.DataFrame:
    """Per row, True on the best of our columns (ties as displayed are all bold)."""
    shown = means.round(DECIMALS)
    best = shown.min(axis=1) if lower_is_better else shown.max(axis=1)
    return shown.eq(best, axis=0)


def _improvement_row(spec: TableSpec, averages: dict, lower: bool) -> dict[str, str]:
    """Our "improv." cells: each column's Average against its baseline's."""
    return {column.label: NOT_APPLICABLE if column.baseline is None else _format_improvement(
                improvement(averages[column.label], averages[column.baseline], lower))
            for column in spec.columns}


def _paper(spec: TableSpec) -> pd.DataFrame:
    """(table rows) x "paper: LABEL" of the paper's RMSE, for the columns that have its numbers."""

    index = [*SPLITS, AVERAGE]
    frame = pd.DataFrame({PAPER_PREFIX + c.label: c.paper for c in (*spec.columns, *spec.references)
                          if c.paper is not None}, index=index)
    return frame.reindex(list(rows_of(spec)))


def _paper_improvement(spec: TableSpec) -> dict[str, str]:
    return {PAPER_PREFIX + c.label: (NOT_APPLICABLE if c.paper_improvement is None
                                     else _format_improvement(c.paper_improvement))
            for c in (*spec.columns, *spec.references) if c.paper is not None}


def _long(stats: dict[str, pd.DataFrame], source: str) -> pd.DataFrame:
    """Stack per-column stats into the long frame written to CSV."""
    if not stats:
        return pd.DataFrame(columns=["row", "column", "source", "mean", "std", "n_seeds"])
    frames = [s.rename_axis("row").reset_index().assign(column=label, source=source)
              for label, s in stats.items()]
    return pd.concat(frames, ignore_index=True)[["row", "column", "source", "mean", "std",
                                                 "n_seeds"]]


def build_metric(spec: TableSpec, column_rows: dict[str, pd.DataFrame], metric: str,
                 learned: dict[str, bool]) -> MetricTable:
    """Text, bold mask and numbers of one metric of a table (RMSE also gets the paper's)."""
    rows = list(rows_of(spec))
    stats = {label: aggregate(per_seed(frame, metric, spec.rows)) for label, frame in column_rows.items()}
    means = pd.DataFrame({label: s["mean"] for label, s in stats.items()})
    expected = {label: spec.expected_seeds if learned[label] else 1 for label in stats}
    text = pd.DataFrame({label: [format_cell(*s.loc[r, ["mean", "std", "n_seeds"]], expected[label])
                                 for r in rows] for label, s in stats.items()}, index=rows)
    bold = best_mask(means, LOWER_IS_BETTER[metric])
    numbers = [_long(stats, "ours")]
    if spec.improvement_row:
        text.loc[IMPROVEMENT] = pd.Series(_improvement_row(
            spec, means.loc[AVERAGE].to_dict(), LOWER_IS_BETTER[metric]))
    paper = _paper(spec)
    if metric == "rmse" and not paper.empty:
        ref_text = paper.map(lambda v: f"{v:.{DECIMALS}f}")
        if spec.improvement_row:
            ref_text.loc[IMPROVEMENT] = pd.Series(_paper_improvement(spec))
        text = text.join(ref_text)
        numbers.append(_long({c: pd.DataFrame({"mean": paper[c], "std": np.nan, "n_seeds": 1})
                              for c in paper}, "paper"))
    bold = bold.reindex(index=text.index, columns=text.columns, fill_value=False)
    return MetricTable(metric, text, bold.astype(bool), pd.concat(numbers, ignore_index=True))


def paired_test(base: pd.Series, other: pd.Series) -> tuple[int, float]:
    """(pairs, p) of a two-sided Wilcoxon signed-rank test over paired shapes, NaN with too few
    pairs: whether a difference is consistent over these shapes, not whether it would hold for
    another training run (ablate.core.statistics)."""
    pairs = pd.concat([base, other], axis=1, join="inner").dropna()
    differences = pairs.iloc[:, 0] - pairs.iloc[:, 1]
    if np.count_nonzero(differences) < MIN_PAIRS:
        return len(pairs), math.nan
    return len(pairs), float(wilcoxon(pairs.iloc[:, 0], pairs.iloc[:, 1]).pvalue)


def _clouds(rows: pd.DataFrame, metric: str, splits: tuple[str, ...]) -> pd.DataFrame:
    """seeds x clouds (split, shape) of one column's per-shape metric, in the table's splits."""
    # A classic column's one run has no seed (NaN), which a pivot would drop.
    rows = rows[rows["split"].isin(splits)].assign(seed=rows["seed"].fillna(-1))
    return rows.pivot_table(index="seed", columns=["split", "shape"], values=metric, dropna=False,
                            aggfunc="mean").astype(float)


def contrast_of(spec: TableSpec, column_rows: dict[str, pd.DataFrame], learned: dict[str, bool],
                coefficients: dict[str, float], metric: str, splits: tuple[str, ...] | None = None,
                pooled: float = math.nan) -> tuple[Comparison, int, int]:
    """(contrast, clouds, meshes) of sum_label c_label Average_label on ``metric`` over ``splits``
    (default the table's), on the clouds that every seed of every column scored
    (ablate.core.statistics). A column against its baseline is {baseline: 1, column: -1}."""
    splits = spec.rows if splits is None else splits
    values = {label: _clouds(column_rows[label], metric, splits) for label in coefficients}
    common = None
    for frame in values.values():
        scored = frame.columns[frame.notna().all().to_numpy()]
        common = scored if common is None else common.intersection(scored)
    if len(common) == 0:
        nan = math.nan
        return Comparison(nan, nan, nan, nan, nan, nan, tuple(len(v) for v in values.values())), 0, 0
    split_codes = pd.factorize(common.get_level_values("split"))[0]
    meshes = pd.factorize(common.get_level_values("shape").map(base_mesh))[0]
    terms = tuple(Term(values[label][common].to_numpy(), c, not learned[label]) for label, c in coefficients.items())
    return (contrast(terms, split_codes, meshes, LOWER_IS_BETTER[metric], pooled), len(common),
            int(meshes.max()) + 1)


def pooled_std(spec: TableSpec, column_rows: dict[str, pd.DataFrame], learned: dict[str, bool], metric: str,
               splits: tuple[str, ...] | None = None) -> float:
    """The seed std of the Average over ``splits`` (default the table's) pooled over the table's
    learned columns (ablate.core.statistics)."""
    return pooled_seed_std([per_seed(rows, metric, spec.rows if splits is None else splits)[AVERAGE].dropna().to_numpy()
                            for label, rows in column_rows.items() if learned[label]])


def significance(spec: TableSpec, column_rows: dict[str, pd.DataFrame], learned: dict[str, bool]) -> pd.DataFrame:
    """Each column against its baseline and its ``tested_against`` columns, a row each, on RMSE:
    the gain with its hierarchical-bootstrap interval, the seed-level test that decides
    "significant", what the table could detect at its seeds, and the per-shape consistency test.
    """
    spread = pooled_std(spec, column_rows, learned, "rmse")
    average = {label: aggregate(per_seed(rows, "rmse", spec.rows)).loc[AVERAGE]
               for label, rows in column_rows.items()}
    shapes = {label: rows[rows["split"].isin(spec.rows)].groupby(["split", "shape"])["rmse"].mean()
              for label, rows in column_rows.items()}
    records = []
    for column, other in ((c, other) for c in spec.columns for other in c.compared_with):
        result, clouds, meshes = contrast_of(spec, column_rows, learned, {other: 1.0, column.label: -1.0}, "rmse",
                                             pooled=spread)
        fixed = not (learned[other] and learned[column.label])
        records.append({
            "column": column.label, "baseline": other, "seeds": result.seeds[1], "baseline_seeds": result.seeds[0],
            "gain_deg": result.gain, "ci_low": result.low, "ci_high": result.high,
            "seed_std": average[column.label]["std"], "baseline_seed_std": average[other]["std"],
            "p_seed": result.p_seed, "p_permutation": result.p_permutation, "significant": result.significant,
            "detectable_deg": result.detectable,
            **{f"seeds_for_{gain}deg": seeds_needed(gain, spread, fixed) for gain in NEEDED_FOR},
            "clouds": clouds, "meshes": meshes, "p_shapes": paired_test(shapes[other], shapes[column.label])[1],
        })
    return pd.DataFrame(records, columns=SIGNIFICANCE_COLUMNS)


def missing_lines(spec: TableSpec, column_rows: dict[str, pd.DataFrame], learned: dict[str, bool],
                  notes: dict[str, list[str]]) -> list[str]:
    """What a reader needs to know about the empty or partial columns of a table."""
    lines = []
    for column in spec.columns:
        rows = column_rows[column.label]
        present = set(rows["seed"])
        absent = [s for s in spec.seeds[:spec.expected_seeds] if s not in present] if learned[column.label] else []
        if not present:
            lines.append(f"{column.label}: no complete run ({' '.join(column.overrides) or 'the default run'})")
        elif absent:
            lines.append(f"{column.label}: seed(s) {', '.join(map(str, absent))} missing")
        for run_dir, run in rows.groupby("run_dir"):
            splits = [s for s in spec.rows if s not in set(run["split"])]
            if splits:
                lines.append(f"{column.label}: run {run_dir} has no results for split(s) {', '.join(splits)}")
        lines += [f"{column.label}: {note}" for note in notes[column.label]]
    return lines


def used_runs(column_rows: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """One row per (column, run) of the runs the columns' cells take (``USED_COLUMNS``)."""
    # reindex: a frame from before a column existed (cpu) has it empty.
    frames = [rows.drop_duplicates("run_dir").assign(column=label).reindex(columns=USED_COLUMNS)
              for label, rows in column_rows.items()]
    return pd.concat(frames, ignore_index=True)


def build_table(spec: TableSpec, results: pd.DataFrame, selector_of: SelectorOf) -> TableResult:
    """All metrics, the significance tests and the missing list of one table."""
    selected = {c.label: select_rows(results, spec, c, selector_of) for c in spec.columns}
    column_rows = {label: rows for label, (rows, _, _) in selected.items()}
    notes = {label: left_out for label, (_, left_out, _) in selected.items()}
    learned = {label: flag for label, (_, _, flag) in selected.items()}
    return TableResult(
        spec,
        {metric: build_metric(spec, column_rows, metric, learned) for metric in METRICS},
        significance(spec, column_rows, learned),
        {label: per_seed(rows, "rmse", spec.rows)[AVERAGE] for label, rows in column_rows.items()},
        used_runs(column_rows),
        column_rows,
        learned,
        missing_lines(spec, column_rows, learned, notes),
    )
