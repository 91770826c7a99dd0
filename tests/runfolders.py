"""Synthetic run folders for the report tests, written as the runner's contract says.

Every split holds two shapes whose RMSE sits symmetrically around the run's level, so the
split mean is exactly the level while per-shape values still differ (the Wilcoxon test needs
non-tied differences).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import pandas as pd

from ablate.core.metrics import summarize
from ablate.runs.identity import flat_settings, identity_hash, identity_inputs
from ablate.runs.catalogue import SPLITS
from ablate.runs import RunFolder
from support import compose_run

SHAPES = ("a", "b")


def write_run(root: Path, rel: str, overrides: list[str], seed: int, level: float,
              pgp: float = 50.0, status: str = "complete", error: str | None = None,
              data: str = "meshes", budget: str = "cpu", spread: float = 0.1,
              splits: tuple[str, ...] = SPLITS, git_commit: str | None = "c0ffee") -> Path:
    """Write one run folder of `python -m ablate OVERRIDES data=DATA budget=BUDGET seed=SEED`,
    recording its choices and settings as the runner does; every split's mean RMSE is
    ``level``, every PGP is ``pgp`` (percent); ``git_commit`` as the runner records it (None: outside git,
    "...+dirty": uncommitted changes)."""
    run = root / rel
    run.mkdir(parents=True)
    cfg, choices = compose_run([f"data={'meshes' if data == 'other' else data}", f"budget={budget}",
                                *overrides, f"seed={seed}"])
    inputs = identity_inputs(cfg)
    summary = {
        "status": status, "error": error, "experiment": cfg.name,
        "config_hash": identity_hash(inputs), "identity": inputs, "git_commit": git_commit, "seed": seed,
        "started": "2025-01-01T00:00:00", "finished": "2025-01-01T01:00:00", "machine": {},
        "budget": budget, "data": {"name": data, "root": "/data", "builder_version": "1",
                                   "seed": 0},
        "choices": {k: v for k, v in choices.items() if not k.startswith("hydra")},
        "settings": flat_settings(inputs), "splits": {}, "average": {},
    }
    if status == "complete":
        rows = [{"split": split, "shape": f"{shape}_{split}",
                 "rmse": level + sign * spread * (i + 1), "pgp5_percent": pgp, "pgp10_percent": pgp,
                 "n_points": 100}
                for i, split in enumerate(splits)
                for shape, sign in zip(SHAPES, (1, -1))]
        summary["metrics"] = RunFolder(run).write_metrics(pd.DataFrame(rows))
        values = summarize(pd.DataFrame(rows))  # the runner's numbers of the same rows
        summary["average"] = values.pop("Average")
        summary["splits"] = values
    (run / "summary.json").write_text(json.dumps(summary))
    return run


def write_runs_tree(tmp_path: Path) -> Path:
    """A small runs/ tree under ``tmp_path``.

    - Ours 256 (full r=256 k=50): seeds 0, 1 at 14 and 16 -> "15.00 ± 1.41", PGP 60 %.
    - 256 baseline: seeds 0, 1 at 17 -> "17.00 ± 0.00"; spread 0.2 so gains differ per shape.
    - r=256 top-k k=50: seed 0 only at 16.
    - PCA small: seed 0 only at 19, PGP 30 %.
    - Ours 512: a failed run; a killed run (no summary) and a malformed summary.
    """
    root = tmp_path / "runs"
    base = "meshes/cpu"
    for seed, level in ((0, 14.0), (1, 16.0)):
        write_run(root, f"{base}/full/r256-k50-s{seed}", ["+experiment=full", "k=50"], seed, level, pgp=60.0)
        write_run(root, f"{base}/baseline/r256-s{seed}", ["+experiment=baseline"], seed, 17.0, spread=0.2)
    write_run(root, f"{base}/topk/r256-k50-s0", ["+experiment=topk", "k=50"], 0, 16.0)
    write_run(root, f"{base}/pca/n18-s0", ["+experiment=pca", "neighbors=18"], 0, 19.0, pgp=30.0)
    write_run(root, f"{base}/full/r512-k100-s0", ["+experiment=full", "points_per_patch=512", "k=100"], 0, 0.0,
              status="failed", error="CUDA out of memory")
    (root / f"{base}/update/r256-s0/.hydra").mkdir(parents=True)
    broken = root / f"{base}/update/r512-s0"
    broken.mkdir(parents=True)
    (broken / "summary.json").write_text("{not json")
    return root


@pytest.fixture
def runs(tmp_path: Path) -> Path:
    """A small runs/ tree (:func:`write_runs_tree`), a fresh one for each test (the ``runs``
    fixture of tests/report and tests/runs, whose conftest files import it)."""
    return write_runs_tree(tmp_path)
