"""A figure per table: each measured column's Average RMSE, mean over seeds with the seeds' spread,
on a y axis broken above the best values when others lie far above them (:func:`axis_break`), and
under it every split's RMSE per column as a heat map; and, for a table whose columns declare
``series`` and ``x``, a second one of each series' gain over its columns' baselines against x
(``NAME_gain``). The paper's reference-only columns (``references``) have no run and are left out;
a measured column's paper Average is a cross beside it."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib import colormaps
from matplotlib.colors import ListedColormap, LogNorm
from matplotlib.ticker import FormatStrFormatter, NullLocator

from ablate.core.splits import SPLIT_LABELS
from ablate.core.drawing import encode

from .tables import DECIMALS, TableResult, rows_of

GAIN_SUFFIX = "_gain"
GAIN_LABEL = "gain in Average RMSE over the baseline (°)"
NO_RUNS = "(no runs yet)"
# The y axis breaks at a gap between the values that holds at least BREAK_SHARE of their range
# and BREAK_RATIO times the range of the values below it, where they span more than BREAK_RANGE
# degrees (on a shorter axis, tenths of a degree show unbroken); see axis_break.
BREAK_SHARE = 0.15
BREAK_RATIO = 2.0
BREAK_RANGE = 3.0
OURS, SEED, PAPER = "#2f5f8f", "#8fb3d9", "black"
# The heat map's colour: degrees above the row's best column, on a log scale from HEAT_FLOOR up,
# so that tenths and tens of degrees both show; YlOrRd without its darkest reds (they hide text).
HEAT_FLOOR = 0.05
HEAT_COLOURS = ListedColormap(colormaps["YlOrRd"](np.linspace(0.0, 0.7, 256))).with_extremes(bad="0.92")
HEAT_TICKS = (0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 50)


def axis_break(values: Sequence[float]) -> tuple[float, float] | None:
    """(top of the values below, bottom of those above) of the first gap, from the lowest value
    up, with at least two values below it, that is at least BREAK_SHARE of the values' range and
    BREAK_RATIO times the range below it; None when no gap is, or the values span at most
    BREAK_RANGE (the axis stays whole)."""
    v = np.sort(np.asarray([x for x in values if math.isfinite(x)], dtype=float))
    if len(v) < 3 or v[-1] - v[0] <= BREAK_RANGE:
        return None
    for i in range(1, len(v) - 1):
        gap = v[i + 1] - v[i]
        if gap > 0 and gap >= BREAK_SHARE * (v[-1] - v[0]) and gap >= BREAK_RATIO * (v[i] - v[0]):
            return float(v[i]), float(v[i + 1])
    return None


class ColumnMarks(NamedTuple):
    """What the figure draws for one column: its Average over seeds, their std, each seed's, the paper's."""

    mean: float
    std: float
    seeds: np.ndarray
    paper: float

    def values(self) -> list[float]:
        """Every y this column puts on the axis (but the paper's)."""
        if math.isnan(self.mean):
            return []
        return [self.mean - self.std, self.mean + self.std, *self.seeds]


def column_marks(result: TableResult) -> list[ColumnMarks]:
    """One ColumnMarks per measured column of the table, in its order (NaN mean: no run)."""
    marks = []
    for column in result.spec.columns:
        seeds = result.per_seed_average[column.label].dropna()
        marks.append(ColumnMarks(seeds.mean() if len(seeds) else math.nan, seeds.std(ddof=1) if len(seeds) > 1 else 0.0,
                                 seeds.to_numpy(), column.paper[-1] if column.paper else math.nan))
    return marks


def _bands(marks: list[ColumnMarks]) -> list[tuple[float, float]]:
    """The y range of each panel, top first: one, or two where axis_break breaks the means and papers."""
    drawn = [y for m in marks for y in (*m.values(), m.paper) if math.isfinite(y)] or [0.0, 1.0]
    cut = axis_break([y for m in marks for y in (m.mean, m.paper)])
    if cut is None:
        return [_padded(min(drawn), max(drawn))]
    # The lower panel holds the columns (and paper crosses) below the gap, with their whole spread.
    below = [y for m in marks for y in (m.values() if m.mean <= cut[0] else []) + ([m.paper] if m.paper <= cut[0] else [])]
    low = _padded(min(drawn), max(below))
    high = _padded(min(y for y in drawn if y > max(below)), max(drawn))
    # Disjoint, and far enough above the lower values that their markers do not reach into it.
    return [(max(high[0], low[1], max(below) + 0.06 * (max(drawn) - max(below))), high[1]), low]


def _padded(low: float, high: float) -> tuple[float, float]:
    pad = max(0.08 * (high - low), 0.02)
    return low - pad, high + pad


def _value_text(mark: ColumnMarks) -> str:
    return f"{mark.mean:.2f}" + (f" ± {mark.std:.2f}" if len(mark.seeds) > 1 else "")


def figure_files(result: TableResult) -> dict[str, bytes]:
    """{file name: bytes} of <name>.png and <name>.pdf (figure_of), and of the gain figure
    (:func:`gain_figure_files`) when the table's columns declare x."""
    fig = figure_of(result)
    name = result.spec.name
    return {f"{name}.png": encode(fig, "png", close=False), f"{name}.pdf": encode(fig, "pdf"),
            **gain_figure_files(result)}


def figure_of(result: TableResult):
    """The table's figure: a point per measured column at its Average RMSE over seeds with the seed
    std (ddof=1) as error bar, each seed a dot, the paper's Average (where it has one) a cross;
    where the y axis breaks (:func:`axis_break`) the upper panel's means carry their value. Under
    it, the RMSE of every split (readable names) and the Average per column as a heat map."""
    spec = result.spec
    labels = [c.label for c in spec.columns]
    marks = column_marks(result)
    bands = _bands(marks)
    rows = list(rows_of(spec))
    x = np.arange(len(labels))
    fig = plt.figure(figsize=(max(5.0, 0.72 * len(labels) + 2.8), 3.6 + 0.9 * (len(bands) - 1) + 0.28 * len(rows) + 1.2),
                     layout="constrained")
    grid = fig.add_gridspec(len(bands) + 1, 1, height_ratios=[*([1.0, 2.0] if len(bands) == 2 else [2.6]), 0.3 * len(rows)])
    axes = [fig.add_subplot(grid[0])]
    axes += [fig.add_subplot(grid[i], sharex=axes[0]) for i in range(1, len(bands) + 1)]
    average_axes, heat = axes[:-1], axes[-1]
    for band, ax in zip(bands, average_axes):
        _draw_averages(ax, x, marks)
        ax.set_ylim(*band)
        ax.grid(axis="y", alpha=0.3)
        ax.tick_params(labelbottom=False)
    if len(bands) == 2:
        _break_marks(*average_axes)
        high = average_axes[0]
        for i, mark in enumerate(marks):
            if mark.mean >= bands[0][0]:
                high.annotate(_value_text(mark), (x[i], mark.mean), xytext=(14, 0), textcoords="offset points",
                              va="center", fontsize=7, color=OURS)
    for i, mark in enumerate(marks):
        if math.isnan(mark.mean):
            average_axes[-1].annotate("no run", (x[i], 0.04), xycoords=("data", "axes fraction"), ha="center",
                                      fontsize=8, color="gray")
    average_axes[-1].set_ylabel("Average RMSE (degrees)")
    if len(bands) == 2:
        average_axes[0].set_ylabel("(axis broken)", fontsize=7)
    average_axes[0].legend(fontsize=7, loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=3, frameon=False,
                           borderaxespad=0.2)
    _draw_heat(heat, result, labels, rows)
    heat.set_xlim(-0.5, len(labels) - 0.5)
    heat.set_xticks(x, labels, rotation=30, ha="right")
    fig.suptitle(spec.title, fontsize=9)
    return fig


def _draw_averages(ax, x: np.ndarray, marks: list[ColumnMarks]) -> None:
    """The means with their seed std, each seed and the paper's Averages, on one panel."""
    means, stds = [m.mean for m in marks], [m.std for m in marks]
    # Points, not bars: the differences that matter are tenths of a degree on ~10 degrees.
    ax.errorbar(x, means, yerr=stds, fmt="o", ms=6, capsize=4, color=OURS, label="ours: mean ± seed std")
    for i, mark in enumerate(marks):
        ax.plot(np.full(len(mark.seeds), x[i] + 0.12), mark.seeds, ".", ms=4, color=SEED,
                label="ours: one seed" if i == 0 else None)
    paper = [m.paper for m in marks]
    if not all(math.isnan(v) for v in paper):
        ax.plot(x - 0.12, paper, "x", ms=6, color=PAPER, label="paper (reported)")


def _break_marks(high, low) -> None:
    """The two panels of a broken axis as one: no spine between them, slanted cuts at its ends."""
    high.spines.bottom.set_visible(False)
    low.spines.top.set_visible(False)
    high.tick_params(bottom=False)
    cut = dict(marker=[(-1, -0.5), (1, 0.5)], markersize=10, linestyle="none", color="k", mec="k", mew=1,
               clip_on=False)
    high.plot([0, 1], [0, 0], transform=high.transAxes, **cut)
    low.plot([0, 1], [1, 1], transform=low.transAxes, **cut)


def _draw_heat(ax, result: TableResult, labels: list[str], rows: list[str]) -> None:
    """Our RMSE per (split or Average, column): the number as the tables print it, coloured by how
    far above the row's best it is (the best bold, as in the tables)."""
    numbers = result.metrics["rmse"].numbers
    ours = numbers[numbers["source"] == "ours"].pivot_table(index="row", columns="column", values="mean",
                                                              aggfunc="first", dropna=False)
    table = ours.reindex(index=rows, columns=labels).astype(float).round(DECIMALS)  # as the tables print
    above = table.sub(table.min(axis=1), axis=0).to_numpy()
    top = float(np.nanmax(above, initial=0.0))
    norm = LogNorm(HEAT_FLOOR, max(top, 10 * HEAT_FLOOR), clip=True)
    shown = ax.imshow(np.where(np.isnan(above), np.nan, np.maximum(above, HEAT_FLOOR)), cmap=HEAT_COLOURS, norm=norm,
                      aspect="auto", extent=(-0.5, len(labels) - 0.5, len(rows) - 0.5, -0.5), interpolation="nearest")
    for r, c in np.ndindex(above.shape):
        value = table.iat[r, c]
        best = above[r, c] == 0
        dark = not math.isnan(value) and norm(max(above[r, c], HEAT_FLOOR)) > 0.7
        ax.text(c, r, "—" if math.isnan(value) else f"{value:.2f}", ha="center", va="center", fontsize=6.5,
                fontweight="bold" if best else "normal", color="white" if dark else "black")
    ax.axhline(len(rows) - 1.5, color="0.3", lw=0.8)  # the Average row below the splits
    ax.set_yticks(range(len(rows)), [SPLIT_LABELS.get(r, r) for r in rows], fontsize=7)
    ax.tick_params(axis="x", length=0)
    ax.set_title("RMSE (degrees) per split; colour: degrees above the row's best (bold), log scale", fontsize=8)
    bar = ax.figure.colorbar(shown, ax=ax, pad=0.01, fraction=0.03, label="above best (°)")
    bar.set_ticks([t for t in HEAT_TICKS if norm.vmin <= t <= norm.vmax])
    bar.ax.yaxis.set_major_formatter(FormatStrFormatter("%g"))
    bar.ax.yaxis.set_minor_locator(NullLocator())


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


def gain_figure_files(result: TableResult) -> dict[str, bytes]:
    """<name>_gain.png and .pdf: per series, its gain over the baseline (mean over seeds, seed std
    as error bar; hollow: fewer seeds than the table's) against x; none for a table without x."""
    spec = result.spec
    lines = gain_series(result)
    if not lines:
        return {}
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
            full = p.n >= spec.expected_seeds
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
    seeds = spec.seed_rule.describe() if spec.seed_rule else f"seeds {', '.join(map(str, spec.seeds))}"
    ax.set_title(f"{spec.title}\nabove 0: better than the baseline; mean ± seed std over {seeds}", fontsize=9)
    ax.grid(alpha=0.3)
    if partial:
        ax.plot([], [], "o", ms=7, color="0.3", mfc="white", mew=1.5, label=f"hollow: fewer than {spec.expected_seeds} seeds")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    return {f"{spec.name}{GAIN_SUFFIX}.png": encode(fig, "png", close=False),
            f"{spec.name}{GAIN_SUFFIX}.pdf": encode(fig, "pdf")}
