"""The PCPNet protocol's evaluation: unoriented angle errors, per-shape RMSE / PGP,
per-split means and the Average row (PCPNet's evaluate.py; the paper's Sec. V-A)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

PGP_THRESHOLDS = (5.0, 10.0)
METRICS = ("rmse", "pgp5", "pgp10")
# The columns of a per-shape results frame (and of a run's metrics.csv).
SHAPE_COLUMNS = ("split", "shape", *METRICS, "n_points")


def angle_errors(predicted: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Unoriented angle between normals, in degrees.

    predicted, truth: (M, 3), not necessarily unit length. Returns (M,).
    A zero-length prediction counts as 90° (it says nothing about the normal).
    """
    p = np.asarray(predicted, dtype=np.float64)
    t = np.asarray(truth, dtype=np.float64)
    norms = np.linalg.norm(p, axis=-1) * np.linalg.norm(t, axis=-1)
    cos = np.abs((p * t).sum(-1)) / np.where(norms > 0, norms, 1.0)
    cos = np.where(norms > 0, cos, 0.0)
    return np.degrees(np.arccos(np.clip(cos, 0.0, 1.0)))


def shape_metrics(errors: np.ndarray) -> dict[str, float]:
    """RMSE (degrees) and the fraction of points under 5° and 10° (PGP5, PGP10)."""
    e = np.asarray(errors, dtype=np.float64)
    if e.size == 0:
        raise ValueError("cannot evaluate a shape with no evaluation points")
    return {
        "rmse": float(np.sqrt(np.mean(e**2))),
        "pgp5": float(np.mean(e < PGP_THRESHOLDS[0])),
        "pgp10": float(np.mean(e < PGP_THRESHOLDS[1])),
        "n_points": int(e.size),
    }


def evaluate_shapes(
    predicted: Mapping[str, np.ndarray],
    truth: Mapping[str, np.ndarray],
    splits: Mapping[str, Sequence[str]],
) -> pd.DataFrame:
    """One row per (split, shape): columns split, shape, rmse, pgp5, pgp10, n_points.

    predicted, truth: shape name -> (M, 3) normals at that shape's evaluation points.
    """
    # Imported here: what reads this module's names alone (ablate.runs.schema, and through it a
    # classic predict's output check) loads no pandas.
    import pandas as pd

    rows = []
    for split, names in splits.items():
        for name in names:
            if name not in predicted:
                raise KeyError(f"no prediction for test shape {name!r} (split {split})")
            p, t = predicted[name], truth[name]
            if p.shape != t.shape:
                raise ValueError(f"shape {name!r}: predicted {p.shape} but ground truth {t.shape}")
            rows.append({"split": split, "shape": name, **shape_metrics(angle_errors(p, t))})
    return pd.DataFrame(rows, columns=list(SHAPE_COLUMNS))


def summarize(per_shape: pd.DataFrame) -> dict[str, dict[str, float]]:
    """Per split: the mean over its shapes; plus 'Average': the mean of the split values."""
    by_split = per_shape.groupby("split", sort=False)[list(METRICS)].mean()
    summary = {split: {m: float(row[m]) for m in METRICS} for split, row in by_split.iterrows()}
    summary["Average"] = {m: float(by_split[m].mean()) for m in METRICS}
    return summary
