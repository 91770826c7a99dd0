"""A figure per table: each column's Average RMSE, mean over seeds with the seeds' spread."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from ablate.figures import save

from .tables import TableResult


def write_figure(result: TableResult, out: Path) -> list[Path]:
    """<name>.png and <name>.pdf: each column's Average RMSE over seeds with the seed std (ddof=1)
    as error bar, each seed a dot, the paper's Average (where it has one) a cross; returns the paths."""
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
    return paths
