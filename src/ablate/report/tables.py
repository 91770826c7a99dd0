"""Table specifications (as data) and the numbers in their cells.

A table is a list of columns; each column is a label plus a selector (column name -> value) on
the collected results. A cell (column, split) is, per seed, the mean of the metric over that
split's shapes; the Average row is, per seed, the mean of the six split values. Across seeds a
cell shows ``mean ± std`` (sample std, ddof=1); with one seed just the mean.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy.stats import wilcoxon

from . import reference
from .collect import METRICS, SPLITS

AVERAGE = "Average"
IMPROVEMENT = "improv."
ROWS = (*SPLITS, AVERAGE)
MISSING = "—"
NOT_APPLICABLE = "–"
DECIMALS = 2
ALPHA = 0.05
# An exact two-sided signed-rank test on fewer than 6 pairs cannot reach p < 0.05 (its
# smallest p with 5 pairs is 0.0625), so below that the test says nothing: report n/a.
MIN_PAIRS = 6
# Lower is better for the angle error, higher for the share of good points.
LOWER_IS_BETTER = {"rmse": True, "pgp5": False, "pgp10": False}
METRIC_TITLES = {"rmse": "RMSE (degrees)", "pgp5": "PGP5 (%)", "pgp10": "PGP10 (%)"}
# PGP is stored as a fraction; the tables show percent.
METRIC_SCALE = {"rmse": 1.0, "pgp5": 100.0, "pgp10": 100.0}
SIGNIFICANCE_COLUMNS = ["column", "baseline", "shapes", "gain_deg", "seed_std",
                        "baseline_seed_std", "seeds", "baseline_seeds", "p_value", "significant"]


@dataclass(frozen=True)
class Column:
    """One column of a table: its label, which runs it takes, and what it is compared with."""

    label: str
    select: dict
    baseline: str | None = None  # label of the column of the same r this one is tested against
    seeded: bool = True  # classic estimators are deterministic: one run serves every seed


@dataclass(frozen=True)
class TableSpec:
    """A table: name (file stem), caption, columns, and whether it has an "improv." row."""

    name: str
    title: str
    columns: tuple[Column, ...]
    improvement_row: bool = False


def _ours(r: int, k: int, experiment: str = "full") -> dict:
    return {"experiment": experiment, "points_per_patch": r, "k": k}


def _classic(method: str, neighbors: int) -> dict:
    return {"method": method, "neighbors": neighbors}


def _baseline(r: int) -> dict:
    # The baseline runs no selection, so its k (= r by default) is not part of the selector.
    return {"experiment": "baseline", "points_per_patch": r}


_SIZES = (("small", 18), ("med", 112), ("large", 450))

TABLE1 = TableSpec(
    "table1", "Table 1: comparison with classic estimators",
    (Column("Ours 256", _ours(256, 50)), Column("Ours 512", _ours(512, 100)),
     *(Column(f"PCA {size}", _classic("pca", n), seeded=False) for size, n in _SIZES),
     *(Column(f"Jet {size}", _classic("jet", n), seeded=False) for size, n in _SIZES)),
)


def _topk_columns(r: int, ks: tuple[int, ...]) -> tuple[Column, ...]:
    base = f"r={r} k={r}"
    return (*(Column(f"r={r} k={k}", _ours(r, k, "topk"), base) for k in ks),
            Column(base, _baseline(r)))


TABLE2 = TableSpec(
    "table2", "Table 2: top-k selection (k = r: no selection)",
    (*_topk_columns(256, (30, 50, 100, 150)), *_topk_columns(512, (50, 100, 150))),
)


def _ablation_columns(r: int, k: int) -> tuple[Column, ...]:
    base = f"{r} baseline"
    return (Column(base, _baseline(r)),
            Column(f"{r} +update", {"experiment": "update", "points_per_patch": r}, base),
            Column(f"{r} +top-k", _ours(r, k, "topk"), base),
            Column(f"{r} +update+top-k", _ours(r, k, "full"), base))


TABLE3 = TableSpec(
    "table3", "Table 3: ablation (top-k with k=50 for r=256, k=100 for r=512)",
    (*_ablation_columns(256, 50), *_ablation_columns(512, 100)),
    improvement_row=True,
)

TABLES = (TABLE1, TABLE2, TABLE3)


@dataclass
class MetricTable:
    """One metric of one table: display text, bold mask and the numbers behind them."""

    metric: str
    text: pd.DataFrame  # rows x (our labels, then reference labels), strings
    bold: pd.DataFrame  # same shape as text
    numbers: pd.DataFrame  # long: row, column, source, mean, std, n_seeds


@dataclass
class TableResult:
    """A built table: one MetricTable per metric, the significance tests and what is missing."""

    spec: TableSpec
    metrics: dict[str, MetricTable]
    significance: pd.DataFrame
    missing: list[str] = field(default_factory=list)

    def cells(self) -> tuple[int, int]:
        """(filled, total) of our RMSE cells in the split and Average rows."""
        text = self.metrics["rmse"].text.loc[list(ROWS), [c.label for c in self.spec.columns]]
        return int((text != MISSING).to_numpy().sum()), text.size


def select_rows(results: pd.DataFrame, column: Column) -> tuple[pd.DataFrame, list[str]]:
    """Per-shape rows of the runs a column takes, and the run folders it had to leave out.

    Several complete runs can match one (column, seed), e.g. a re-run at another commit.
    Averaging them would count that seed twice, so the latest finished run is kept and the
    others are returned so that the report names them.
    """
    keep = pd.Series(True, index=results.index)
    for key, value in column.select.items():
        keep &= results[key] == value
    rows = results[keep]
    runs = rows[["seed", "run_dir", "finished"]].drop_duplicates("run_dir")
    runs = runs.sort_values(["seed", "finished", "run_dir"], na_position="first")
    chosen = runs.drop_duplicates("seed", keep="last")["run_dir"]
    ignored = sorted(set(runs["run_dir"]) - set(chosen))
    return rows[rows["run_dir"].isin(chosen)], ignored


def per_seed(rows: pd.DataFrame, metric: str) -> pd.DataFrame:
    """seeds x ROWS: split means over shapes, and their Average (NaN unless all six exist)."""
    means = rows.groupby(["seed", "split"])[metric].mean().unstack("split")
    means = means.reindex(columns=list(SPLITS)).astype(float) * METRIC_SCALE[metric]
    means[AVERAGE] = means.mean(axis=1, skipna=False)
    return means


def aggregate(seeds: pd.DataFrame) -> pd.DataFrame:
    """ROWS x (mean, std, n_seeds) over the seeds of one column."""
    return pd.DataFrame({"mean": seeds.mean(), "std": seeds.std(ddof=1),
                         "n_seeds": seeds.notna().sum()}).reindex(list(ROWS))


def format_cell(mean: float, std: float, n_seeds: int) -> str:
    """'5.33' for one seed, '5.00 ± 1.41' for several, the missing mark for none."""
    if n_seeds == 0 or math.isnan(mean):
        return MISSING
    if n_seeds == 1:
        return f"{mean:.{DECIMALS}f}"
    return f"{mean:.{DECIMALS}f} ± {std:.{DECIMALS}f}"


def improvement(value: float, base: float, lower_is_better: bool) -> float:
    """Relative improvement of ``value`` over ``base`` in percent (positive = better)."""
    if base == 0 or math.isnan(base):
        return math.nan
    gain = base - value if lower_is_better else value - base
    return 100.0 * gain / base


def _format_improvement(value: float) -> str:
    return MISSING if math.isnan(value) else f"{value:.{DECIMALS}f}%"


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


def _reference(spec: TableSpec) -> pd.DataFrame:
    """ROWS x reference labels of the paper's RMSE for this table."""
    columns = reference.RMSE.get(spec.name, {})
    return pd.DataFrame({reference.PREFIX + label: values for label, values in columns.items()},
                        index=list(ROWS))


def _reference_improvement(spec: TableSpec) -> dict[str, str]:
    typed = reference.IMPROVEMENT.get(spec.name, {})
    return {reference.PREFIX + label: (f"{typed[label]:.{DECIMALS}f}%" if label in typed
                                       else NOT_APPLICABLE)
            for label in reference.RMSE.get(spec.name, {})}


def _long(stats: dict[str, pd.DataFrame], source: str) -> pd.DataFrame:
    """Stack per-column stats into the long frame written to CSV."""
    if not stats:
        return pd.DataFrame(columns=["row", "column", "source", "mean", "std", "n_seeds"])
    frames = [s.rename_axis("row").reset_index().assign(column=label, source=source)
              for label, s in stats.items()]
    return pd.concat(frames, ignore_index=True)[["row", "column", "source", "mean", "std",
                                                 "n_seeds"]]


def build_metric(spec: TableSpec, column_rows: dict[str, pd.DataFrame], metric: str
                 ) -> MetricTable:
    """Text, bold mask and numbers of one metric of a table (RMSE also gets the paper's)."""
    stats = {label: aggregate(per_seed(rows, metric)) for label, rows in column_rows.items()}
    means = pd.DataFrame({label: s["mean"] for label, s in stats.items()})
    text = pd.DataFrame({label: [format_cell(*s.loc[r, ["mean", "std", "n_seeds"]])
                                 for r in ROWS] for label, s in stats.items()}, index=list(ROWS))
    bold = best_mask(means, LOWER_IS_BETTER[metric])
    numbers = [_long(stats, "ours")]
    if spec.improvement_row:
        text.loc[IMPROVEMENT] = pd.Series(_improvement_row(
            spec, means.loc[AVERAGE].to_dict(), LOWER_IS_BETTER[metric]))
    if metric == "rmse":
        paper = _reference(spec)
        ref_text = paper.map(lambda v: f"{v:.{DECIMALS}f}")
        if spec.improvement_row:
            ref_text.loc[IMPROVEMENT] = pd.Series(_reference_improvement(spec))
        text = text.join(ref_text)
        numbers.append(_long({c: pd.DataFrame({"mean": paper[c], "std": np.nan, "n_seeds": 1})
                              for c in paper}, "paper"))
    bold = bold.reindex(index=text.index, columns=text.columns, fill_value=False)
    return MetricTable(metric, text, bold.astype(bool), pd.concat(numbers, ignore_index=True))


def paired_test(base: pd.Series, other: pd.Series) -> tuple[int, float]:
    """(pairs, p) of a two-sided Wilcoxon signed-rank test; p is NaN with too few pairs."""
    pairs = pd.concat([base, other], axis=1, join="inner").dropna()
    differences = pairs.iloc[:, 0] - pairs.iloc[:, 1]
    if np.count_nonzero(differences) < MIN_PAIRS:
        return len(pairs), math.nan
    return len(pairs), float(wilcoxon(pairs.iloc[:, 0], pairs.iloc[:, 1]).pvalue)


def significance(spec: TableSpec, column_rows: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Each column with a baseline against it: RMSE gain, seed spread and Wilcoxon p.

    The test pairs test shapes (split, shape) on their RMSE averaged over seeds; the seed
    std of both Averages sits beside it so a reader can see whether a gain exceeds seed noise.
    """
    shape_rmse = {label: rows.groupby(["split", "shape"])["rmse"].mean()
                  for label, rows in column_rows.items()}
    average = {label: aggregate(per_seed(rows, "rmse")).loc[AVERAGE]
               for label, rows in column_rows.items()}
    records = []
    for column in (c for c in spec.columns if c.baseline):
        n_pairs, p = paired_test(shape_rmse[column.baseline], shape_rmse[column.label])
        base, ours = average[column.baseline], average[column.label]
        records.append({
            "column": column.label, "baseline": column.baseline, "shapes": n_pairs,
            "gain_deg": base["mean"] - ours["mean"], "seed_std": ours["std"],
            "baseline_seed_std": base["std"], "seeds": int(ours["n_seeds"]),
            "baseline_seeds": int(base["n_seeds"]), "p_value": p,
            "significant": "n/a" if math.isnan(p) else ("yes" if p < ALPHA else "no"),
        })
    return pd.DataFrame(records, columns=SIGNIFICANCE_COLUMNS)


def missing_lines(spec: TableSpec, column_rows: dict[str, pd.DataFrame], seeds: list,
                  ignored: dict[str, list[str]]) -> list[str]:
    """What a reader needs to know about the empty or partial columns of a table."""
    lines = []
    for column in spec.columns:
        present = set(column_rows[column.label]["seed"])
        absent = [s for s in seeds if s not in present] if column.seeded else []
        if not present:
            lines.append(f"{column.label}: no complete run ({_selector(column)})")
        elif absent:
            lines.append(f"{column.label}: seed(s) {', '.join(map(str, absent))} missing")
        rows = column_rows[column.label]
        for run_dir, run in rows.groupby("run_dir"):
            splits = [s for s in SPLITS if s not in set(run["split"])]
            if splits:
                lines.append(f"{column.label}: run {run_dir} has no results for split(s) {', '.join(splits)}")
        if ignored[column.label]:
            lines.append(f"{column.label}: several runs per seed, kept the latest, ignored "
                         + ", ".join(ignored[column.label]))
    return lines


def _selector(column: Column) -> str:
    return ", ".join(f"{key}={value}" for key, value in column.select.items())


def build_table(spec: TableSpec, results: pd.DataFrame, seeds: list) -> TableResult:
    """All metrics, the significance tests and the missing list of one table."""
    selected = {c.label: select_rows(results, c) for c in spec.columns}
    column_rows = {label: rows for label, (rows, _) in selected.items()}
    ignored = {label: dropped for label, (_, dropped) in selected.items()}
    return TableResult(
        spec,
        {metric: build_metric(spec, column_rows, metric) for metric in METRICS},
        significance(spec, column_rows),
        missing_lines(spec, column_rows, seeds, ignored),
    )
