"""The PCPNet protocol's evaluation: unoriented angle errors, per-shape RMSE / PGP,
per-split means and the Average row (PCPNet's evaluate.py; the paper's Sec. V-A)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

PGP_THRESHOLDS = (5.0, 10.0)
# RMSE in degrees; PGP, the share of points whose error is under 5° / 10°, in percent, as the
# paper's tables give it: one unit in every file, frame and table, and the name says which.
METRICS = ("rmse", "pgp5_percent", "pgp10_percent")
# Each metric as tables and prose name it.
METRIC_NAMES = {"rmse": "RMSE", "pgp5_percent": "PGP5", "pgp10_percent": "PGP10"}
# Files written before PGP was named for its unit hold it as a fraction under these names.
PGP_FRACTIONS = {"pgp5": "pgp5_percent", "pgp10": "pgp10_percent"}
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
    """RMSE (degrees) and the percentage of points under 5° and 10° (PGP5, PGP10)."""
    e = np.asarray(errors, dtype=np.float64)
    if e.size == 0:
        raise ValueError("cannot evaluate a shape with no evaluation points")
    return {
        "rmse": float(np.sqrt(np.mean(e**2))),
        "pgp5_percent": float(100.0 * np.mean(e < PGP_THRESHOLDS[0])),
        "pgp10_percent": float(100.0 * np.mean(e < PGP_THRESHOLDS[1])),
        "n_points": int(e.size),
    }


def evaluate_shapes(
    predicted: Mapping[str, np.ndarray],
    truth: Mapping[str, np.ndarray],
    splits: Mapping[str, Sequence[str]],
) -> pd.DataFrame:
    """One row per (split, shape): columns split, shape, rmse, pgp5_percent, pgp10_percent, n_points.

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


def percent_from_fractions(metrics: Mapping[str, float]) -> dict[str, float]:
    """Metrics as a file written before PGP was named for its unit holds them ({rmse, pgp5,
    pgp10}, PGP a fraction), under today's names and in percent; today's pass unchanged."""
    return {PGP_FRACTIONS.get(k, k): (100.0 * v if k in PGP_FRACTIONS and type(v) in (int, float) else v)
            for k, v in metrics.items()}


def percent_columns(frame: pd.DataFrame) -> pd.DataFrame:
    """A per-shape frame read from a file written before PGP was named for its unit (columns
    pgp5, pgp10: fractions written to 6 decimals), with today's columns in percent; rounded to
    the 4 decimals those fractions carry, so that 0.568 reads as 56.8, not 56.79999999999999."""
    import pandas as pd

    legacy = {old: new for old, new in PGP_FRACTIONS.items() if old in frame.columns and new not in frame.columns}
    if not legacy:
        return frame
    frame = frame.rename(columns=legacy)
    for column in legacy.values():
        numeric = pd.to_numeric(frame[column], errors="coerce")
        # A cell that is no number stays as it was, for the file's checks to name.
        frame[column] = frame[column].where(numeric.isna(), (100.0 * numeric).round(4))
    return frame
