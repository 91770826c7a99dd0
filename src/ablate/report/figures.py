"""A figure per table: each column's Average RMSE, mean over seeds with the seeds' spread; and, for
a table whose columns declare ``series`` and ``x``, a second one of each series' gain over its
columns' baselines against x (``NAME_gain``)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.ticker import NullLocator

from ablate.figures import save

from .tables import TableResult

GAIN_SUFFIX = "_gain"
GAIN_LABEL = "gain in Average RMSE over the baseline (°)"
NO_RUNS = "(no runs yet)"


def write_figure(result: TableResult, out: Path) -> list[Path]:
    """<name>.png and <name>.pdf: each column's Average RMSE over seeds with the seed std (ddof=1)
    as error bar, each seed a dot, the paper's Average (where it has one) a cross; returns the paths,
    and those of the gain figure (:func:`write_gain_figure`) when the table's columns declare x."""
    spec = result.spec
    labels = [c.label for c in spec.columns]
    seeds = [result.per_seed_average[label].dropna() for label in labels]
    means = [s.mean() if len(s) else math.nan for s in seeds]
    stds = [s.std(ddof=1) if len(s) > 1 else 0.0 for s in seeds]
    x = np.arange(len(labels))
    fig, ax = plt.subplots(figsize=(max(4.0, 0.75 * len(labels) + 1.5), 3.6), layout="constrained")
    # Points, not bars: the differences that matter are tenths of a degree on ~10 degrees.
    ax.errorbar(x, means, yerr=stds, fmt="o", ms=6, capsize=4, color="#2f5f8f", label="ours: mean ± seed std")
    for i, values in enumerate(seeds):
        ax.plot(np.full(len(values), x[i] + 0.12), values.to_numpy(), ".", ms=4, color="#8fb3d9",
                label="ours: one seed" if i == 0 else None)
    paper = [c.paper[-1] if c.paper else math.nan for c in spec.columns]
    if not all(math.isnan(v) for v in paper):
        ax.plot(x - 0.12, paper, "x", ms=6, color="black", label="paper (reported)")
    for i, mean in enumerate(means):
        if math.isnan(mean):
            ax.annotate("no run", (x[i], 0.02), xycoords=("data", "axes fraction"), ha="center", fontsize=8, color="gray")
    ax.set_xlim(-0.6, len(labels) - 0.4)
    ax.set_xticks(x, labels, rotation=30, ha="right")
    ax.set_ylabel("Average RMSE (degrees)")
    ax.set_title(spec.title, fontsize=9)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    paths = [out / f"{spec.name}.png", out / f"{spec.name}.pdf"]
    save(fig, paths[0], close=False)
    save(fig, paths[1])
    return paths + write_gain_figure(result, out)


class GainPoint(NamedTuple):
    """One point of a gain line: a column's x and its gain over its baseline (degrees), over seeds."""

    x: float
    mean: float  # mean over the seeds both have of (baseline's Average RMSE - the column's)
    std: float  # sample std (ddof=1) of that per-seed gain; NaN with one seed
    n: int  # seeds both have


def seed_gains(base: pd.Series, ours: pd.Series) -> pd.Series:
    """seed -> baseline's Average RMSE minus ours, at the seeds where both have one (a seedless
    result, another method's, counts at every seed of the other)."""
    base, ours = (_at_seeds(a, b.index) for a, b in ((base, ours), (ours, base)))
    both = pd.concat([base, ours], axis=1, join="inner").dropna()
    return both.iloc[:, 0] - both.iloc[:, 1]


def _at_seeds(values: pd.Series, seeds: pd.Index) -> pd.Series:
    """A seedless result (one value at seed NaN) at each of ``seeds``; anything else as it is."""
    if len(values) == 1 and pd.isna(values.index[0]) and len(seeds):
        return pd.Series(values.iloc[0], index=seeds)
    return values


def gain_series(result: TableResult) -> dict[str, list[GainPoint]]:
    """series -> its points in x order, one per column with x whose gain has at least one seed;
    every series the table declares is a key, in the columns' order (no point yet: an empty list)."""
    lines: dict[str, list[GainPoint]] = {}
    for column in result.spec.columns:
        if column.x is None:
            continue
        points = lines.setdefault(column.series, [])
        gains = seed_gains(result.per_seed_average[column.baseline], result.per_seed_average[column.label])
        if len(gains):
            points.append(GainPoint(column.x, float(gains.mean()),
                                    float(gains.std(ddof=1)) if len(gains) > 1 else math.nan, len(gains)))
    return {series: sorted(points, key=lambda p: p.x) for series, points in lines.items()}


def write_gain_figure(result: TableResult, out: Path) -> list[Path]:
    """<name>_gain.png and .pdf: per series, its gain over the baseline (mean over seeds, seed std
    as error bar; hollow: fewer seeds than the table's) against x; [] for a table without x."""
    spec = result.spec
    lines = gain_series(result)
    if not lines:
        return []
    xs = sorted({c.x for c in spec.columns if c.x is not None})
    fig, ax = plt.subplots(figsize=(6.4, 4.2), layout="constrained")
    ax.axhline(0.0, color="0.3", lw=0.8, ls="--", zorder=1)
    colours = plt.get_cmap("tab10").colors
    markers = "osD^vPX*"
    # Series side by side around each x (a few percent of it, on a log axis a fixed factor), so
    # that error bars at one x do not hide each other; the ticks stay at the x values.
    spread = 0.06 if spec.x_log else 0.02 * (xs[-1] - xs[0] or 1.0)
    partial = False
    for i, (series, points) in enumerate(lines.items()):
        colour, marker = colours[i % len(colours)], markers[i % len(markers)]
        step = (i - (len(lines) - 1) / 2) * spread
        at = [p.x * math.exp(step) if spec.x_log else p.x + step for p in points]
        label = series if points else f"{series} {NO_RUNS}"
        ax.plot(at, [p.mean for p in points], "-", color=colour, lw=1.4, zorder=2, label=None)
        ax.plot([], [], "-", marker=marker, color=colour, label=label)  # the legend's entry
        for where, p in zip(at, points):
            full = p.n >= len(spec.seeds)
            partial |= not full
            if p.n > 1:
                ax.errorbar(where, p.mean, yerr=p.std, fmt="none", ecolor=colour, elinewidth=1.2, capsize=4, zorder=3)
            ax.plot(where, p.mean, marker, ms=7, color=colour, mfc=colour if full else "white", mew=1.5, zorder=4)
    filled = {p.x for points in lines.values() for p in points}
    for x in xs:
        if x not in filled:  # an x no series has a point at yet: say so where the points would be
            ax.annotate(NO_RUNS.strip("()"), (x, 0.5), xycoords=("data", "axes fraction"), ha="center",
                        fontsize=8, color="gray")
    if spec.x_log:
        ax.set_xscale("log")
        ax.set_xlim(xs[0] / 1.6, xs[-1] * 1.6)
    else:
        pad = 0.1 * (xs[-1] - xs[0] or 1.0)
        ax.set_xlim(xs[0] - pad, xs[-1] + pad)
    ax.xaxis.set_minor_locator(NullLocator())
    ax.set_xticks(xs, [f"{x:g}{spec.x_suffix}" for x in xs])
    ax.set_xlabel(spec.x_label or "x")
    ax.set_ylabel(GAIN_LABEL)
    ax.set_title(f"{spec.title}\nabove 0: better than the baseline; mean ± seed std over seeds "
                 f"{', '.join(map(str, spec.seeds))}", fontsize=9)
    ax.grid(alpha=0.3)
    if partial:
        ax.plot([], [], "o", ms=7, color="0.3", mfc="white", mew=1.5, label=f"hollow: fewer than {len(spec.seeds)} seeds")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    paths = [out / f"{spec.name}{GAIN_SUFFIX}.png", out / f"{spec.name}{GAIN_SUFFIX}.pdf"]
    save(fig, paths[0], close=False)
    save(fig, paths[1])
    return paths
